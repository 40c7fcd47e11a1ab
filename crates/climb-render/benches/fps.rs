//! Frames per second at 640 × 480 for the pegboard scene with the robot, on each backend
//! found (Vulkan, GL), for the full renderer and with its costly parts off; and the Kinect
//! depth camera. Each frame includes building the draw list from link poses, the shadow and
//! main passes (without MSAA over the reused background of the wall, see `Renderer::render`),
//! MSAA resolve and the readback into an `RgbaImage` (PNG encoding excluded,
//! reported separately). Prints medians of wall time, and the process's CPU time per frame
//! (all threads; the mean, PNG encoding of every tenth frame included), which competing
//! processes on a shared machine barely change.
//!
//! `cargo bench -p climb-render --bench fps` (frames per configuration: `FPS_FRAMES`, default 60).

use climb_model::{LoadOptions, Model};
use climb_render::{
    BackendPreference, Frame, KinectCamera, Overlays, Renderer, RendererOptions, RobotView,
};
use climb_scene::Scene;
use std::path::PathBuf;
use std::time::Instant;

/// CPU time of this process so far, all threads (the CPU rasterisers' workers included), s,
/// from `/proc/self/stat` (utime + stime, in clock ticks of 1/100 s on Linux); `None`
/// elsewhere. Unlike wall time it barely grows when other processes compete for the cores.
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = Scene::from_file(root.join("scenes/pegboard_rhsa.toml")).expect("pegboard scene");
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).expect("robot");
    let pose =
        climb_render::initial_pose(&climb_scene::World::from_scene(&scene), &model).expect("pose");
    let frames: usize = std::env::var("FPS_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let mut cam = scene.camera.clone();
    (cam.width_px, cam.height_px) = (640, 480);
    let camera = climb_render::scene_camera(&cam).expect("camera");
    let kinect = KinectCamera::from_scene(&scene.camera).expect("kinect");

    println!("pegboard + robot, 640 × 480, {frames} frames each, medians");
    for backend in [BackendPreference::Vulkan, BackendPreference::Gl] {
        // `video`: the video frame of `climb run` (climb-pipeline's `video::VIDEO_MSAA` and
        // `VIDEO_SHADOWS`): a 200-point CoG path (the snapshots' and video's thinning) and the
        // time stamp drawn onto the read-back image.
        for (label, msaa, shadows, video) in [
            ("MSAA 4x + shadows", 4, true, false),
            ("MSAA 4x, no shadows", 4, false, false),
            ("MSAA 2x + shadows", 2, true, false),
            ("no MSAA, shadows", 1, true, false),
            ("no MSAA, no shadows", 1, false, false),
            ("video: 1x, shadows, path", 1, true, true),
        ] {
            let mut r = match Renderer::new(&RendererOptions {
                backend,
                msaa_samples: msaa,
                shadows,
                ..Default::default()
            }) {
                Ok(r) => r,
                Err(e) => {
                    println!("{backend:?}: no adapter ({e})");
                    break;
                }
            };
            // One light for every frame, as the video fixes it, so that single-sampled frames
            // are drawn over one background.
            let wall_only = Frame::of_wall(
                camera.clone(),
                climb_render::scene_wall(&climb_scene::World::from_scene(&scene)),
            );
            let (centre, radius) = wall_only.shadow_bounds();
            r.set_shadow_bounds(Some((centre, radius + 0.3)));
            let mut times = Vec::with_capacity(frames);
            let mut text = climb_render::TextOverlay::new(480);
            let mut png_ms = Vec::new();
            let mut cpu_start = None;
            for k in 0..frames + 5 {
                // Move a shoulder a little every frame so each frame is built from new poses.
                let mut q = pose.q.clone();
                q[model.dof_index("r_shoulder_pitch").unwrap()] = 0.02 * k as f64;
                let t0 = Instant::now();
                let links = model.link_poses(&pose.world_from_root, &q).unwrap();
                let cog = model.center_of_mass_from_poses(&links).unwrap();
                // A 200-point path wandering 0.1 m around the CoG, as a climb's would.
                let path = if video {
                    (0..200)
                        .map(|j| {
                            let a = 0.05 * j as f64;
                            cog + nalgebra::Vector3::new(0.1 * a.cos(), 0.0, 0.1 * (0.7 * a).sin())
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                let frame = Frame {
                    camera: camera.clone(),
                    wall: Some(climb_render::scene_wall(&climb_scene::World::from_scene(
                        &scene,
                    ))),
                    robot: Some(RobotView {
                        model: &model,
                        world_from_link: &links,
                    }),
                    floor: true,
                    overlays: Overlays {
                        cog_m: Some(cog),
                        cog_path_m: path,
                        ..Default::default()
                    },
                };
                let mut img = r.render(&frame).unwrap();
                if video {
                    text.draw(&mut img, &climb_render::time_stamp(0.01 * k as f64));
                }
                let dt = t0.elapsed().as_secs_f64();
                if k == 4 {
                    cpu_start = process_cpu_s();
                }
                if k >= 5 {
                    times.push(dt);
                    if k % 10 == 0 {
                        let t1 = Instant::now();
                        std::hint::black_box(climb_render::encode_png(&img).unwrap());
                        png_ms.push(t1.elapsed().as_secs_f64() * 1e3);
                    }
                }
            }
            let cpu_ms = match (cpu_start, process_cpu_s()) {
                (Some(a), Some(b)) => format!("{:6.1}", (b - a) * 1e3 / frames as f64),
                _ => "   n/a".into(),
            };
            let m = median(times);
            println!(
                "{:<7} {:<22} {:7.2} ms/frame  {:6.1} frames/s  CPU {cpu_ms} ms/frame   (PNG encode {:.1} ms)   [{}]",
                format!("{backend:?}"),
                label,
                m * 1e3,
                1.0 / m,
                median(png_ms),
                r.adapter()
            );
        }
        if let Ok(mut r) = Renderer::new(&RendererOptions {
            backend,
            ..Default::default()
        }) {
            let frame = Frame::of_wall(
                kinect.pinhole.clone(),
                climb_render::scene_wall(&climb_scene::World::from_scene(&scene)),
            );
            let mut times = Vec::new();
            let links = model.link_poses(&pose.world_from_root, &pose.q).unwrap();
            let same_view = Frame {
                camera: camera.clone(),
                robot: Some(RobotView {
                    model: &model,
                    world_from_link: &links,
                }),
                ..frame.clone()
            };
            let mut t_same = Vec::new();
            for _ in 0..frames {
                let t0 = Instant::now();
                std::hint::black_box(r.range_m(&same_view).unwrap());
                t_same.push(t0.elapsed().as_secs_f64());
            }
            let m = median(t_same);
            println!(
                "{:<7} {:<22} {:7.2} ms/frame  {:6.1} frames/s",
                format!("{backend:?}"),
                "range pass, render view",
                m * 1e3,
                1.0 / m
            );
            for k in 0..frames + 5 {
                let t0 = Instant::now();
                std::hint::black_box(r.depth_image(&frame, &kinect).unwrap());
                if k >= 5 {
                    times.push(t0.elapsed().as_secs_f64());
                }
            }
            let m = median(times);
            println!(
                "{:<7} {:<22} {:7.2} ms/frame  {:6.1} frames/s",
                format!("{backend:?}"),
                "Kinect depth 640x480",
                m * 1e3,
                1.0 / m
            );
        }
    }
}
