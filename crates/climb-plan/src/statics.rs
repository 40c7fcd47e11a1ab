//! The planar four-limb static model of chapter 5 (§5.2).
//!
//! Each limb i touches the wall at hold `P_i = (x_i, y_i)` (m, x right, y up) and pushes or
//! pulls the body with a force of magnitude `f_i` along the fixed direction `φ_i` (rad from +x,
//! counter-clockwise). The body weighs `mg` (N, acting along −y).
//!
//! - Force balance (eqs 5.1, 5.2, 5.4): `A F = B` with `A = [cos φ; sin φ]` (2 × n) and
//!   `B = (0, mg)`. The dissertation picks one solution with the Moore–Penrose pseudo-inverse
//!   and a free vector `w` (eq. 5.5): `F = A⁺B + (I − A⁺A) w`.
//! - Moment balance (eqs 5.6, 5.7): with C = Σ f cos φ = 0 and D = Σ f sin φ = mg the moment
//!   equation reduces to `x = −E / mg`, a vertical *equilibrium line*, where
//!   `E = Σ f_i cos φ_i y_i − Σ f_i sin φ_i x_i`.
//! - Reachable area (§5.2.4): the intersection of the discs of radius `l_i` around the holds;
//!   the part of the equilibrium line inside it is where the body can keep balance.
//! - Joint torques (eq. 5.8): each limb is a two-link arm of equal links `L = l_i / 2` from the
//!   body to its hold, `τ_i = J_iᵀ u_i f_i` with `u_i = (cos φ_i, sin φ_i)`.
//!
//! Works for any number of limbs ≥ 1 (the local planner uses three-limb stances too).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::PlanError;
use climb_scene::SceneError;

/// Singular values below this are treated as zero in the pseudo-inverse (A's entries are
/// cosines and sines, so its singular values are O(1); 1e-12 only drops true rank loss).
pub const PINV_EPS: f64 = 1e-12;

/// One limb of the planar model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PlanarLimb {
    /// Label (`l_hand`, `P1`, …): only for printing.
    pub name: String,
    /// Hold position, m (x right, y up).
    pub x_m: f64,
    pub y_m: f64,
    /// Direction of the limb's force on the body, rad from +x, counter-clockwise.
    pub phi_rad: f64,
    /// Maximum limb length (radius of its reach disc), m.
    pub reach_m: f64,
}

/// The whole answer of §5.2 for one stance.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StaticsSolution {
    /// Force magnitudes along the limb directions, N, in the input order (eq. 5.5).
    pub forces_n: Vec<f64>,
    /// The equilibrium line x = −E/mg, m (eq. 5.7).
    pub equilibrium_x_m: f64,
    /// E of eq. 5.7, N·m.
    pub e_nm: f64,
    /// Residual |A F − B| of the force balance, N (zero when the directions span the plane).
    pub force_residual_n: f64,
    /// The part of the equilibrium line inside the reachable area: (y_low, y_high), m;
    /// `None` when the line misses it.
    pub segment_y_m: Option<(f64, f64)>,
    /// Two-link joint angles and torques of eq. 5.8 at the middle of the segment, per limb.
    pub torques: Option<Vec<LimbTorques>>,
}

/// The eq. 5.8 answer for one limb.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct LimbTorques {
    pub name: String,
    /// Link length L = reach / 2, m.
    pub link_m: f64,
    /// θ_i1 (absolute angle of the body-side link, rad from +x) and θ_i2 (relative angle).
    pub angles_rad: [f64; 2],
    /// τ_i1, τ_i2, N·m.
    pub torques_nm: [f64; 2],
}

/// Force magnitudes by eq. 5.5: `F = A⁺B + (I − A⁺A) w`. `w` must have one entry per limb.
pub fn limb_forces(phi_rad: &[f64], mg_n: f64, w: &[f64]) -> Result<Vec<f64>, PlanError> {
    let n = phi_rad.len();
    if n == 0 {
        return Err(PlanError::arg(
            "limbs",
            0,
            "the static model needs at least one limb",
        ));
    }
    if w.len() != n {
        return Err(PlanError::arg(
            "w",
            format!("{} values", w.len()),
            format!("expected {n} values, one per limb"),
        ));
    }
    let a = DMatrix::from_fn(2, n, |r, c| {
        if r == 0 {
            phi_rad[c].cos()
        } else {
            phi_rad[c].sin()
        }
    });
    let b = DVector::from_vec(vec![0.0, mg_n]);
    let a_pinv = a
        .clone()
        .pseudo_inverse(PINV_EPS)
        .map_err(|e| PlanError::arg("phi", format!("{phi_rad:?}"), e.to_string()))?;
    let wv = DVector::from_column_slice(w);
    let f = &a_pinv * b + (DMatrix::identity(n, n) - &a_pinv * a) * wv;
    Ok(f.iter().copied().collect())
}

/// `E` of eq. 5.7, N·m: Σ f cos φ y − Σ f sin φ x.
pub fn moment_e(limbs: &[PlanarLimb], forces_n: &[f64]) -> f64 {
    limbs
        .iter()
        .zip(forces_n)
        .map(|(l, f)| f * l.phi_rad.cos() * l.y_m - f * l.phi_rad.sin() * l.x_m)
        .sum()
}

/// The interval of y (m) where the vertical line x = `x_m` lies inside every limb's reach disc.
pub fn line_in_reach(limbs: &[PlanarLimb], x_m: f64) -> Option<(f64, f64)> {
    let mut lo = f64::NEG_INFINITY;
    let mut hi = f64::INFINITY;
    for l in limbs {
        let dx = x_m - l.x_m;
        let h2 = l.reach_m * l.reach_m - dx * dx;
        if h2 < 0.0 {
            return None;
        }
        let h = h2.sqrt();
        lo = lo.max(l.y_m - h);
        hi = hi.min(l.y_m + h);
    }
    (lo <= hi).then_some((lo, hi))
}

/// Two-link IK from the body point to the hold with links `L = reach/2`, and τ = Jᵀ u f
/// (eq. 5.8). Of the two elbow solutions this takes the one with θ2 ≥ 0 (elbow bent
/// counter-clockwise), the choice the dissertation does not state. `None` when the hold is
/// out of reach from the body point.
pub fn limb_torques(limb: &PlanarLimb, body: (f64, f64), force_n: f64) -> Option<LimbTorques> {
    let l = limb.reach_m / 2.0;
    let (dx, dy) = (limb.x_m - body.0, limb.y_m - body.1);
    let d = dx.hypot(dy);
    if d > 2.0 * l * (1.0 + 1e-12) || l <= 0.0 {
        return None;
    }
    let half = (d / (2.0 * l)).clamp(-1.0, 1.0).acos();
    let t1 = dy.atan2(dx) - half;
    let t2 = 2.0 * half;
    let (s1, c1, s12, c12) = (t1.sin(), t1.cos(), (t1 + t2).sin(), (t1 + t2).cos());
    // J of the tip position (L c1 + L c12, L s1 + L s12) with respect to (θ1, θ2).
    let j = [[-l * s1 - l * s12, -l * s12], [l * c1 + l * c12, l * c12]];
    let (ux, uy) = (limb.phi_rad.cos() * force_n, limb.phi_rad.sin() * force_n);
    Some(LimbTorques {
        name: limb.name.clone(),
        link_m: l,
        angles_rad: [t1, t2],
        torques_nm: [j[0][0] * ux + j[1][0] * uy, j[0][1] * ux + j[1][1] * uy],
    })
}

/// Solve §5.2 for one stance.
pub fn solve(limbs: &[PlanarLimb], mg_n: f64, w: &[f64]) -> Result<StaticsSolution, PlanError> {
    if !(mg_n.is_finite() && mg_n > 0.0) {
        return Err(PlanError::arg(
            "mg_n",
            mg_n,
            "the weight must be a positive number of newtons",
        ));
    }
    let phi: Vec<f64> = limbs.iter().map(|l| l.phi_rad).collect();
    let forces_n = limb_forces(&phi, mg_n, w)?;
    let (c, d) = limbs
        .iter()
        .zip(&forces_n)
        .fold((0.0, 0.0), |(c, d), (l, f)| {
            (c + f * l.phi_rad.cos(), d + f * l.phi_rad.sin())
        });
    let force_residual_n = c.hypot(d - mg_n);
    let e_nm = moment_e(limbs, &forces_n);
    let equilibrium_x_m = -e_nm / mg_n;
    let segment_y_m = line_in_reach(limbs, equilibrium_x_m);
    let torques = segment_y_m.and_then(|(lo, hi)| {
        let body = (equilibrium_x_m, 0.5 * (lo + hi));
        limbs
            .iter()
            .zip(&forces_n)
            .map(|(l, f)| limb_torques(l, body, *f))
            .collect::<Option<Vec<_>>>()
    });
    Ok(StaticsSolution {
        forces_n,
        equilibrium_x_m,
        e_nm,
        force_residual_n,
        segment_y_m,
        torques,
    })
}

/// A `climb statics` input file (TOML), as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StaticsFileRaw {
    #[serde(default)]
    name: String,
    mg_n: f64,
    w: Vec<f64>,
    #[serde(default)]
    reach_m: Option<f64>,
    holds: Vec<StaticsHoldRaw>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StaticsHoldRaw {
    #[serde(default)]
    name: Option<String>,
    x_m: f64,
    y_m: f64,
    #[serde(default)]
    phi_deg: Option<f64>,
    #[serde(default)]
    phi_rad: Option<f64>,
    #[serde(default)]
    reach_m: Option<f64>,
}

/// A validated statics problem.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticsProblem {
    pub name: String,
    pub path: PathBuf,
    /// Weight, N.
    pub mg_n: f64,
    /// The free vector of eq. 5.5.
    pub w: Vec<f64>,
    pub limbs: Vec<PlanarLimb>,
}

impl StaticsProblem {
    /// Read a statics file: `mg_n`, `w` (one number per hold), optional `reach_m` for all
    /// holds, and `[[holds]]` with `x_m`, `y_m`, one of `phi_deg`/`phi_rad`, optional `reach_m`
    /// and `name`.
    pub fn from_file(path: &Path) -> Result<StaticsProblem, PlanError> {
        let text = climb_scene::read_text_file(
            path,
            "a statics file",
            climb_scene::limits::SCENE_FILE_BYTES,
        )?;
        Self::from_str_at(&text, path)
    }

    /// Parse statics TOML text; `path` names it in errors.
    pub fn from_str_at(text: &str, path: &Path) -> Result<StaticsProblem, PlanError> {
        let raw: StaticsFileRaw = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
            PlanError::from(SceneError::Syntax {
                path: path.into(),
                line,
                column,
                message: e.message().trim().to_string(),
            })
        })?;
        let bad = |key: String, value: String, message: &str| {
            PlanError::from(SceneError::Invalid {
                path: path.into(),
                at: None,
                key,
                value,
                message: message.into(),
            })
        };
        if !(raw.mg_n.is_finite() && raw.mg_n > 0.0) {
            return Err(bad(
                "mg_n".into(),
                raw.mg_n.to_string(),
                "the weight must be a positive number of newtons",
            ));
        }
        if raw.holds.is_empty() {
            return Err(bad(
                "holds".into(),
                "[]".into(),
                "give at least one [[holds]] entry",
            ));
        }
        if raw.w.len() != raw.holds.len() {
            return Err(bad(
                "w".into(),
                format!("{:?}", raw.w),
                &format!("needs {} numbers, one per hold", raw.holds.len()),
            ));
        }
        if let Some(v) = raw.w.iter().find(|v| !v.is_finite()) {
            return Err(bad("w".into(), v.to_string(), "must be finite"));
        }
        let mut limbs = Vec::new();
        for (i, h) in raw.holds.iter().enumerate() {
            let key = |k: &str| format!("holds[{i}].{k}");
            let phi_rad = match (h.phi_deg, h.phi_rad) {
                (Some(d), None) => d.to_radians(),
                (None, Some(r)) => r,
                _ => {
                    return Err(bad(
                        key("phi_deg"),
                        "missing or doubled".into(),
                        "give exactly one of `phi_deg` and `phi_rad`",
                    ));
                }
            };
            let reach_m = h.reach_m.or(raw.reach_m).ok_or_else(|| {
                bad(
                    key("reach_m"),
                    "missing".into(),
                    "give `reach_m` here or at the top of the file",
                )
            })?;
            for (k, v) in [
                ("x_m", h.x_m),
                ("y_m", h.y_m),
                ("phi", phi_rad),
                ("reach_m", reach_m),
            ] {
                if !v.is_finite() {
                    return Err(bad(key(k), v.to_string(), "must be finite"));
                }
            }
            if reach_m <= 0.0 {
                return Err(bad(
                    key("reach_m"),
                    reach_m.to_string(),
                    "a limb reach must be positive",
                ));
            }
            limbs.push(PlanarLimb {
                name: h.name.clone().unwrap_or_else(|| format!("P{}", i + 1)),
                x_m: h.x_m,
                y_m: h.y_m,
                phi_rad,
                reach_m,
            });
        }
        Ok(StaticsProblem {
            name: raw.name,
            path: path.into(),
            mg_n: raw.mg_n,
            w: raw.w,
            limbs,
        })
    }

    /// Solve it.
    pub fn solve(&self) -> Result<StaticsSolution, PlanError> {
        solve(&self.limbs, self.mg_n, &self.w)
    }
}

pub(crate) use climb_scene::line_col;

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// §5.2.4 with the exact angles of the text.
    fn paper() -> Vec<PlanarLimb> {
        let p = [
            (-1.0, 1.5, 2.0 * PI / 3.0),
            (-0.25, -0.1, 0.75 * PI),
            (0.75, 1.0, PI / 4.0),
            (0.2, -0.5, PI / 6.0),
        ];
        p.iter()
            .enumerate()
            .map(|(i, &(x, y, phi))| PlanarLimb {
                name: format!("P{}", i + 1),
                x_m: x,
                y_m: y,
                phi_rad: phi,
                reach_m: 1.3,
            })
            .collect()
    }

    #[test]
    fn paper_example_forces_and_line_to_printed_digits() {
        let s = solve(&paper(), 100.0, &[1.0, 10.0, 10.0, 10.0]).unwrap();
        let want = [37.68, 41.17, 35.40, 26.46];
        for (f, w) in s.forces_n.iter().zip(want) {
            // The dissertation prints two decimals: agree when rounded to them.
            assert_eq!(
                format!("{f:.2}"),
                format!("{w:.2}"),
                "forces {:?}",
                s.forces_n
            );
        }
        assert_eq!(format!("{:.4}", s.equilibrium_x_m), "-0.0671");
        assert!(s.force_residual_n < 1e-9);
        let (lo, hi) = s
            .segment_y_m
            .expect("the line crosses the reachable area (Fig. 5.4)");
        assert!(lo < hi);
    }

    #[test]
    fn forces_balance_weight_for_any_w() {
        let limbs = paper();
        for w in [
            [0.0, 0.0, 0.0, 0.0],
            [0.0, 1000.0, 1000.0, 1000.0],
            [5.0, -3.0, 2.0, 7.0],
        ] {
            let s = solve(&limbs, 100.0, &w).unwrap();
            assert!(
                s.force_residual_n < 1e-9,
                "w {w:?}: residual {}",
                s.force_residual_n
            );
            // The moment about the body point on the line vanishes (eq. 5.6) at any y.
            for y in [-1.0, 0.0, 2.0] {
                let m: f64 = limbs
                    .iter()
                    .zip(&s.forces_n)
                    .map(|(l, f)| {
                        f * l.phi_rad.cos() * (y - l.y_m)
                            - f * l.phi_rad.sin() * (s.equilibrium_x_m - l.x_m)
                    })
                    .sum();
                assert!(m.abs() < 1e-9, "moment {m} at y {y}");
            }
        }
    }

    #[test]
    fn torques_match_finite_difference_virtual_work() {
        let limbs = paper();
        let s = solve(&limbs, 100.0, &[1.0, 10.0, 10.0, 10.0]).unwrap();
        let (lo, hi) = s.segment_y_m.unwrap();
        let body = (s.equilibrium_x_m, 0.5 * (lo + hi));
        for (l, t) in limbs.iter().zip(s.torques.unwrap()) {
            let tip = |a: f64, b: f64| {
                (
                    t.link_m * (a.cos() + (a + b).cos()),
                    t.link_m * (a.sin() + (a + b).sin()),
                )
            };
            let (a, b) = (t.angles_rad[0], t.angles_rad[1]);
            let p = tip(a, b);
            // The IK puts the tip on the hold.
            assert!((body.0 + p.0 - l.x_m).hypot(body.1 + p.1 - l.y_m) < 1e-9);
            let h = 1e-6;
            let u = (l.phi_rad.cos(), l.phi_rad.sin());
            let f = s.forces_n[limbs.iter().position(|x| x.name == l.name).unwrap()];
            let d1 = ((tip(a + h, b).0 - tip(a - h, b).0) * u.0
                + (tip(a + h, b).1 - tip(a - h, b).1) * u.1)
                / (2.0 * h)
                * f;
            let d2 = ((tip(a, b + h).0 - tip(a, b - h).0) * u.0
                + (tip(a, b + h).1 - tip(a, b - h).1) * u.1)
                / (2.0 * h)
                * f;
            assert!((d1 - t.torques_nm[0]).abs() < 1e-5 && (d2 - t.torques_nm[1]).abs() < 1e-5);
        }
    }

    #[test]
    fn line_outside_reach_gives_no_segment() {
        let mut limbs = paper();
        for l in &mut limbs {
            l.reach_m = 0.3;
        }
        let s = solve(&limbs, 100.0, &[1.0, 10.0, 10.0, 10.0]).unwrap();
        assert_eq!(s.segment_y_m, None);
        assert!(s.torques.is_none());
    }

    #[test]
    fn bad_w_length_is_an_error() {
        assert!(solve(&paper(), 100.0, &[1.0]).is_err());
    }
}
