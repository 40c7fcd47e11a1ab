//! Probe of the contact planner's stance checks on a ladder (diagnostics).
use climb_model::nalgebra::Point3;
use climb_model::{LoadOptions, Model};
use climb_plan::contact::{Checker, ContactRules, Hold};

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let model =
        Model::from_urdf_file(root.join("urdf/khr3hv.urdf"), &LoadOptions::default()).unwrap();
    // Feet at z = 0.075 (x 0.42, 0.49); hands at rows above.
    let mut holds = vec![
        Hold {
            id: "lf".into(),
            p: Point3::new(0.42, -0.02, 0.075),
        },
        Hold {
            id: "rf".into(),
            p: Point3::new(0.49, -0.02, 0.075),
        },
    ];
    for k in 1..10 {
        let z = 0.075 + 0.07 * k as f64;
        holds.push(Hold {
            id: format!("l{k}"),
            p: Point3::new(0.42, -0.02, z),
        });
        holds.push(Hold {
            id: format!("r{k}"),
            p: Point3::new(0.49, -0.02, z),
        });
    }
    let rules = ContactRules::default();
    let c = Checker::new(&model, &holds, rules).unwrap();
    println!("reach {:?} offsets {:?}", c.reach_m, c.joint_offsets);
    for k in 1..10 {
        let s = [2 * k, 2 * k + 1, 0, 1];
        let pre = c.prefilter(&s);
        let t = std::time::Instant::now();
        let r = c.stance_pose(&s);
        let dt = t.elapsed().as_secs_f64() * 1000.0;
        match r {
            Ok((p, v)) => println!(
                "hands at +{:.0} mm: pre {pre} ok in {dt:.1} ms base {:?} torque {:.2} forces {:?}",
                70.0 * k as f64,
                p.base.translation.vector.as_slice(),
                v.torque_ratio,
                v.forces_n
                    .iter()
                    .map(|f| format!("({:.1},{:.1},{:.1})", f[0], f[1], f[2]))
                    .collect::<Vec<_>>()
            ),
            Err(e) => println!(
                "hands at +{:.0} mm: pre {pre} {} {} ({dt:.1} ms)",
                70.0 * k as f64,
                e.test,
                e.detail
            ),
        }
    }
}
