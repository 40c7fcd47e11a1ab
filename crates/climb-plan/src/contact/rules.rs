//! The contact rules the planner checks, the holds and the search settings.

use climb_model::nalgebra::{Point3, Vector3};
pub use climb_robot::HoldId;
use climb_robot::Limb;
use climb_scene::{GripRule, HoldKind, Profile, Scene, World};
use std::collections::BTreeMap;

/// The holds of the four limbs, as indices into the planner's hold list, indexed by [`Limb`].
pub type Stance = [usize; 4];

/// The contact model the planner checks, shared with the simulator's rules. The planner's
/// numbers are stricter than the simulator's by the margins named here.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactRules {
    /// Half-angle of the cone about +z a hook's force (the ring's force on the robot) must lie
    /// in, rad. The simulator lets go of a hook whose load lies outside 90° (its
    /// `hook_cone_deg`) by more than 0.5 N; the planner keeps 30° of margin inside it.
    pub hook_cone_rad: f64,
    /// Largest force on one grip, N: the simulator breaks a grip above 40 N; half of it leaves
    /// room for the dynamic loads of a move.
    pub grip_force_max_n: f64,
    /// Foot friction coefficient: a foot's force must have |f_t| ≤ μ f_n about +z with f_n ≥ 0
    /// when `Some`; `None` lets a foot pull (the simulator's feet are spherical joints).
    pub foot_mu: Option<f64>,
    /// Servo stall torque and no-load speed (the DC-motor line), N·m and rad/s.
    pub stall_torque_nm: f64,
    pub no_load_speed_rad_s: f64,
    /// Joints move at most at this fraction of the no-load speed.
    pub speed_fraction: f64,
    /// Static torques stay within this fraction of the torque the line leaves at the planned
    /// speed: the rest covers the servos' dynamic loads and the PD corrections.
    pub torque_fraction_max: f64,
    /// Weights of a hand and a foot in the gravity compensation's force split (the simulator's
    /// 1 and [`climb_scene::world::FOOT_WEIGHT_SHARE`]).
    pub hand_weight: f64,
    pub foot_weight: f64,
    /// Links that do not grip keep this far in front of the wall face, m.
    pub wall_clearance_m: f64,
    /// The simulator's load ramp before a release and after a grip
    /// ([`climb_scene::world::LOAD_RAMP_S`]) and the hook seating time
    /// ([`climb_scene::world::HOOK_SEAT_S`]), s: the values the simulator reads.
    pub load_ramp_s: f64,
    pub hook_seat_s: f64,
    /// Ring centres' distance in front of the wall face, m.
    pub standoff_m: f64,
    /// The climbing surface: its panels' frames (one plane y = 0 facing −Y unless the wall
    /// leans or has panels).
    pub wall: Profile,
    /// Gravity, m/s².
    pub gravity_m_s2: Vector3<f64>,
}

impl Default for ContactRules {
    fn default() -> Self {
        ContactRules {
            hook_cone_rad: 60f64.to_radians(),
            grip_force_max_n: 20.0,
            foot_mu: None,
            stall_torque_nm: 1.373,
            no_load_speed_rad_s: 7.48,
            speed_fraction: 0.25,
            torque_fraction_max: 0.9,
            hand_weight: 1.0,
            foot_weight: climb_scene::world::FOOT_WEIGHT_SHARE,
            wall_clearance_m: 0.003,
            load_ramp_s: climb_scene::world::LOAD_RAMP_S,
            hook_seat_s: climb_scene::world::HOOK_SEAT_S,
            standoff_m: 0.02,
            wall: Profile::new(0.0, &[]),
            gravity_m_s2: Vector3::new(0.0, 0.0, -9.80665),
        }
    }
}

/// The planner keeps hooks this far inside the scene's hook cone, rad (30°).
pub const HOOK_CONE_MARGIN_RAD: f64 = std::f64::consts::FRAC_PI_6;
/// Load a hook may carry outside the planner's cone, N: a fifth of the simulator's 0.5 N
/// (`HOOK_SLIP_N`), so that an unloaded hook's residual force does not count.
pub const HOOK_SLIP_N: f64 = 0.1;
/// Fraction of the scene's grip break force the planner allows on a grip.
pub const GRIP_FORCE_FRACTION: f64 = 0.5;

impl ContactRules {
    /// The rules of a validated world: its hook cone less [`HOOK_CONE_MARGIN_RAD`], its break
    /// force times [`GRIP_FORCE_FRACTION`], its servo line, gravity and ring standoff; the rest
    /// the defaults. The first plan and every re-plan of a world check these.
    pub fn from_world(world: &World) -> ContactRules {
        ContactRules {
            hook_cone_rad: (world.contact.hook_cone_rad - HOOK_CONE_MARGIN_RAD).max(0.1),
            grip_force_max_n: world.contact.break_force_n * GRIP_FORCE_FRACTION,
            stall_torque_nm: world.servos.stall_torque_nm,
            no_load_speed_rad_s: world.servos.no_load_speed_rad_s,
            standoff_m: world.wall.standoff_m,
            wall: world.wall.profile,
            gravity_m_s2: world.sim.gravity_m_s2,
            ..ContactRules::default()
        }
    }

    /// [`ContactRules::from_world`] of a scene.
    pub fn from_scene(scene: &Scene) -> ContactRules {
        ContactRules::from_world(&World::from_scene(scene))
    }

    /// Planned joint speed, rad/s.
    pub fn speed_rad_s(&self) -> f64 {
        self.speed_fraction * self.no_load_speed_rad_s
    }

    /// Largest static torque a servo may hold, N·m.
    pub fn torque_max_nm(&self) -> f64 {
        self.torque_fraction_max * self.stall_torque_nm * (1.0 - self.speed_fraction)
    }
}

/// The top row of a wall: the holds within half a hole pitch of the highest hold, by index.
/// The planner's goal and a run's `reached_top` share this rule.
pub fn top_row(holds_z_m: &[f64], hole_pitch_m: f64) -> Vec<usize> {
    let top = holds_z_m.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    (0..holds_z_m.len())
        .filter(|&i| holds_z_m[i] >= top - 0.5 * hole_pitch_m - 1e-9)
        .collect()
}

/// [`top_row`] of a scene, as hold ids.
pub fn top_row_ids(scene: &Scene) -> Vec<HoldId> {
    let holds = scene_holds(scene);
    let z: Vec<f64> = holds.iter().map(|h| h.p.z).collect();
    top_row(&z, scene.wall.hole_pitch_mm / 1000.0)
        .into_iter()
        .map(|i| holds[i].id.clone())
        .collect()
}

/// A hold as the contact planner sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Hold {
    pub id: HoldId,
    /// Where a limb's frame grips it (a ring's centre), world frame, m.
    pub p: Point3<f64>,
    pub kind: HoldKind,
    /// The rule each limb's grip on it obeys, by [`Limb`]; `None` where the limb cannot use
    /// it (the world's one set of rules, [`climb_scene::ContactRules::grip_rule`]).
    pub grips: [Option<GripRule>; 4],
    /// Largest force the hold takes, N (the planner allows [`GRIP_FORCE_FRACTION`] of it).
    pub force_limit_n: f64,
}

impl Hold {
    /// A ring at `p`: hooks hang in it, feet stand in it.
    pub fn ring(id: impl Into<HoldId>, p: Point3<f64>) -> Hold {
        let hand = Some(GripRule::Hook);
        let foot = Some(GripRule::Seated);
        Hold {
            id: id.into(),
            p,
            kind: HoldKind::Ring,
            grips: [hand, hand, foot, foot],
            force_limit_n: f64::INFINITY,
        }
    }

    /// The planner's holds of a hold set under a world's contact rules, in its order.
    pub fn all_of(holds: &climb_scene::Holds, rules: &climb_scene::ContactRules) -> Vec<Hold> {
        holds
            .all()
            .iter()
            .map(|h| Hold {
                id: HoldId::from(h.id.as_str()),
                p: h.world_m,
                kind: h.kind,
                grips: Limb::ALL.map(|l| rules.grip_rule(l, h)),
                force_limit_n: rules.force_limit_n(h.kind),
            })
            .collect()
    }

    /// The planner's holds of a world.
    pub fn of_world(world: &World) -> Vec<Hold> {
        Hold::all_of(&world.holds, &world.contact)
    }

    /// Whether `limb` can grip it.
    pub fn usable_by(&self, limb: Limb) -> bool {
        self.grips[limb].is_some()
    }
}

/// Search settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchParams {
    /// Weight of the heuristic (1 = A*; more = greedier, faster).
    pub heuristic_weight: f64,
    /// Most stances the search pops before giving up.
    pub max_expansions: usize,
    /// Hole pitch, m (for the top-row rule).
    pub hole_pitch_m: f64,
    /// Longest single-limb move considered, m.
    pub max_move_m: f64,
    /// Height the highest hand gains per limb move on average, m: the heuristic's unit
    /// (four moves, one per limb, climb two 70 mm rows). Smaller is greedier.
    pub climb_per_move_m: f64,
    /// The most a limb may rise in one move, m (`None`: up to [`SearchParams::max_move_m`]);
    /// the scene's `planning.max_rise_mm`. A wall's row spacing makes the climb go row by row.
    pub max_rise_m: Option<f64>,
    /// The goal needs one of the robot's goal limbs on a top-row hold (the KHR-3HV's right
    /// hand: the goal of the dissertation's Right Hand Search, §6.4), not either upper limb:
    /// the scene's `planning.right_hand_goal`.
    pub right_hand_goal: bool,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            heuristic_weight: 2.0,
            max_expansions: 4000,
            hole_pitch_m: 0.035,
            max_move_m: 0.2,
            climb_per_move_m: 0.035,
            max_rise_m: None,
            right_hand_goal: false,
        }
    }
}

impl SearchParams {
    /// The search settings of a validated world: its hole pitch, rise limit and goal
    /// (`planning.max_rise_mm`, `planning.right_hand_goal`), the robot's move length and
    /// climb per move (its description's `[planning]`), the rest the defaults. The first plan
    /// and every re-plan of a world search with these.
    pub fn from_world(world: &World) -> SearchParams {
        let scale = &world.description.planning;
        SearchParams {
            hole_pitch_m: world.wall.hole_pitch_m,
            max_move_m: scale.max_move_m,
            climb_per_move_m: scale.climb_per_move_m,
            max_rise_m: world.planning.max_rise_m,
            right_hand_goal: world.planning.right_hand_goal,
            ..SearchParams::default()
        }
    }
}

/// The hold ids of a stance, by limb.
pub fn hold_ids(holds: &[Hold], s: &Stance) -> BTreeMap<Limb, HoldId> {
    Limb::ALL
        .iter()
        .map(|&l| (l, holds[s[l]].id.clone()))
        .collect()
}

/// The holds of a scene as the contact planner sees them (those of its world).
pub fn scene_holds(scene: &Scene) -> Vec<Hold> {
    Hold::of_world(&World::from_scene(scene))
}
