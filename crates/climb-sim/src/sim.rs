//! The simulation: the robot as a rapier reduced-coordinate multibody with a free-floating
//! pelvis, the wall as one fixed body (board + a ring collider per hold), grips as switchable
//! spherical impulse joints, and one servo per actuated joint.
//!
//! Everything rapier stays inside this module; callers see [`SimState`] (plain `f64` data).

use std::collections::BTreeMap;

use climb_model::{LinkId, Model, Shape};
use climb_scene::{LIMBS, Scene, SelfCollision};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use crate::error::SimError;
use crate::servo::{ServoParams, distribute_weight, gravity_compensation, servo_table};
use crate::stance;

/// A link moving faster than this is a blow-up, m/s (the robot's limbs reach at most
/// 7.48 rad/s × 0.4 m ≈ 3 m/s; a free fall from the wall top lasts < 0.5 s, < 5 m/s).
pub const MAX_LINEAR_SPEED_M_S: f64 = 50.0;
/// A link spinning faster than this is a blow-up, rad/s (servo no-load speed 7.48 rad/s;
/// a few joints in series stay below 40 rad/s).
pub const MAX_ANGULAR_SPEED_RAD_S: f64 = 500.0;
/// Time constant of the low-pass filter on grip forces used for break decisions, s: long
/// enough to ignore single-step solver spikes, short next to a limb move (≥ 0.5 s).
pub const BREAK_FILTER_S: f64 = 0.01;
/// A hook lets go of its ring when the part of its load outside the hook cone exceeds this,
/// N: the ring sits in the hook's bend, so a load just outside the cone (a lightly loaded
/// hook pressed sideways, |F|·sin(θ − cone) small) is held by the seat and friction; a load
/// well outside it (the ring pushing the hook down off itself) unhooks it. Half a newton is a
/// thirtieth of the robot's weight; solver noise on an unloaded grip is ~1e-3 N.
pub const HOOK_SLIP_N: f64 = 0.5;
/// Relative weight of a foot in the compensation's weight distribution (a hand's is 1): the
/// hooks can only pull, so the controller plans for the hands to carry most of the weight and
/// the feet to steady the body; with equal weights a foot's grip at the end of a move took
/// the load off a hook until the ring pushed it off (pegboard, t = 26 s).
pub const FOOT_WEIGHT_SHARE: f64 = 0.25;
/// For this long after a grip is made the hook's load direction is not judged, s: the hook
/// seats on its ring while the arm's last motion dies out (the limb-move phases last ≥ 0.5 s).
pub const HOOK_SEAT_S: f64 = 0.3;
/// PGS iterations per substep. rapier does not warm-start a multibody's internal (motor)
/// constraints, so few iterations leave the servos short of their law and the CoG off: on the
/// hang at dt = 5 ms, 8 iterations put the CoG 0.094 mm from a dt = 0.25 ms run, 16 give
/// 0.014 mm, 32 give 0.0005 mm (0.0026 mm at dt = 10 ms) for ~1 µs per iteration and step
/// with the patched multibody (issue 12, `cargo bench -p climb-sim --bench hang`).
pub const SOLVER_PGS_ITERATIONS: usize = 32;
/// A joint's limit constraint is active when the joint is within this angle (plus two steps
/// of travel) of a limit, rad; farther away it cannot be reached within the step.
pub const LIMIT_ACTIVATION_RAD: f64 = 0.05;
/// Ring colliders are polygons of this many capsules around the ring's centre line.
const RING_SEGMENTS: usize = 12;

/// Options that are not scene data (used by tests and tools).
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Pin the pelvis to the world (the root becomes fixed): servo tests on a fixed base.
    pub fixed_base: bool,
    /// Rate-limit setpoints to the servo's no-load speed (on in every scene run).
    pub rate_limit_setpoints: bool,
    /// Engage the scene's start holds at t = 0.
    pub grip_start_holds: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            fixed_base: false,
            rate_limit_setpoints: true,
            grip_start_holds: true,
        }
    }
}

/// A grip as callers see it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GripState {
    /// Whether the limb is attached to a hold.
    pub active: bool,
    /// The hold id, when active.
    pub hold: Option<String>,
    /// Force of the hold on the robot, world frame, N (zero when inactive).
    pub force_n: [f64; 3],
}

/// The simulator's state after a step, plain data in SI units and the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SimState {
    /// Simulated time, s.
    pub t_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Joint positions in the model's `q` order, rad.
    pub q: Vec<f64>,
    /// Joint velocities, rad/s.
    pub qd: Vec<f64>,
    /// Servo setpoints (after rate limiting), rad.
    pub setpoints: Vec<f64>,
    /// Torque each servo applied during the last step (control law, clamped), N·m.
    pub torques_nm: Vec<f64>,
    /// |commanded torque| / available torque at that speed, per servo (> 1: saturated).
    pub torque_fraction: Vec<f64>,
    /// Pose of the root link (`pelvis`).
    pub world_from_root: Isometry3<f64>,
    /// Pose of every model link (index = `LinkId.0`), from the model's kinematics at `q`.
    pub world_from_links: Vec<Isometry3<f64>>,
    /// Whole-body centre of mass, m.
    pub cog: Point3<f64>,
    /// Grips in `LIMBS` order (l_hand, r_hand, l_foot, r_foot).
    pub grips: [GripState; 4],
}

/// Something that happened during a step (grip, release, break).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SimEvent {
    pub t_s: f64,
    /// `grip`, `grip_missed`, `release`, `break`.
    pub kind: String,
    pub limb: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold: Option<String>,
    /// Human-readable detail (distance, force), when any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
}

/// Where the time of the steps went, s (accumulated once [`Sim::enable_profiling`] is on).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepProfile {
    pub steps: u64,
    /// Setpoints, kinematics and gravity compensation before the physics step.
    pub control_s: f64,
    /// rapier's whole `PhysicsPipeline::step` (its internal timers need rapier's `profiler`
    /// feature, which the workspace does not enable: profile it with `perf`, see
    /// docs/simulation.md).
    pub physics_s: f64,
    /// Reading the state back, torques, grip forces and blow-up checks.
    pub readout_s: f64,
}

struct Grip {
    joint: Option<ImpulseJointHandle>,
    hold: Option<String>,
    force: Vector3<f64>,
    filtered: Vector3<f64>,
    /// Share of the weight in the compensation's distribution (0 unloads the limb).
    share: f64,
    /// Simulated time the grip was made, s.
    since_s: f64,
}

/// One limb's engagement frame: the model link it is merged into and the point there.
#[derive(Debug, Clone, Copy)]
struct LimbFrame {
    /// The movable link carrying the frame (fixed joints merged away).
    link: LinkId,
    /// The frame's origin in that link, m.
    point_in_link: Point3<f64>,
}

/// The running simulation.
pub struct Sim {
    model: Model,
    servos: Vec<ServoParams>,
    gravity: Vector3<f64>,
    dt: f64,
    substeps: usize,
    compensation: bool,
    speed_feed_forward: bool,
    capture_radius_m: f64,
    break_force_n: f64,
    hook_cone_deg: f64,
    options: SimOptions,
    holds: BTreeMap<String, Point3<f64>>,
    limb_frames: [LimbFrame; 4],
    /// Position limits per DOF, rad.
    limits: Vec<(f64, f64)>,

    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    wall: RigidBodyHandle,
    /// Rapier body of each model link that carries one (`None`: merged into its parent).
    link_bodies: Vec<Option<RigidBodyHandle>>,
    /// For each DOF: the multibody link id.
    dof_links: Vec<usize>,
    root_body: RigidBodyHandle,

    grips: [Grip; 4],
    targets: Vec<f64>,
    setpoints: Vec<f64>,
    setpoint_rates: Vec<f64>,
    torques: Vec<f64>,
    torque_fraction: Vec<f64>,
    t: f64,
    steps: u64,
    events: Vec<SimEvent>,
    profile: Option<StepProfile>,
}

fn f32v(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn f64v(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        f32v(&iso.translation.vector),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

fn from_pose(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::from(f64v(p.translation)),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// A rotation taking the x axis onto `axis` (rapier's revolute joints turn about their frame's x).
fn x_onto(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = −x: half a turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// Collision groups: the robot's links touch only the board; rings touch nothing (grips are
/// constraints, see docs/simulation.md).
const ROBOT_GROUP: Group = Group::GROUP_1;
const BOARD_GROUP: Group = Group::GROUP_2;
const RING_GROUP: Group = Group::GROUP_3;

impl Sim {
    /// Build the simulation of a scene: the robot placed on its start holds (or at the scene's
    /// base pose and joint angles), the wall, and the servos holding the initial pose.
    pub fn new(model: &Model, scene: &Scene) -> Result<Sim, SimError> {
        Sim::with_options(model, scene, SimOptions::default())
    }

    /// [`Sim::new`] with non-scene options.
    pub fn with_options(
        model: &Model,
        scene: &Scene,
        options: SimOptions,
    ) -> Result<Sim, SimError> {
        let stance = stance::initial_stance(model, scene)?;
        let servos = servo_table(model, &scene.servos, &scene.path)?;
        let sim_cfg = &scene.simulation;
        let dt = sim_cfg.dt_s;
        let mut params = IntegrationParameters {
            dt: dt as f32,
            num_solver_iterations: sim_cfg.substeps,
            // Slop and prediction distances scale with this: the robot is 0.4 m tall.
            length_unit: 0.2,
            ..IntegrationParameters::default()
        };
        params.warmstart_joints = true;
        params.num_internal_pgs_iterations = SOLVER_PGS_ITERATIONS;

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let impulse_joints = ImpulseJointSet::new();

        // The wall: board behind the face y = 0, rings in front of it.
        let wall = bodies.insert(RigidBodyBuilder::fixed());
        let w = &scene.wall;
        let (bw, bh, bt) = (
            w.width_mm / 1000.0,
            w.height_mm / 1000.0,
            w.thickness_mm / 1000.0,
        );
        let board =
            ColliderBuilder::cuboid((bw / 2.0) as f32, (bt / 2.0) as f32, (bh / 2.0) as f32)
                .translation(Vector::new(
                    (bw / 2.0) as f32,
                    (bt / 2.0) as f32,
                    (w.bottom_mm / 1000.0 + bh / 2.0) as f32,
                ))
                .collision_groups(InteractionGroups::new(
                    BOARD_GROUP,
                    ROBOT_GROUP,
                    InteractionTestMode::And,
                ))
                .friction(0.5);
        colliders.insert_with_parent(board, wall, &mut bodies);
        let mut holds = BTreeMap::new();
        let ring_r = w.ring.radius_mm / 1000.0;
        let wire_r = w.ring.wire_radius_mm / 1000.0;
        for (id, c) in scene.holds_world() {
            // The ring stands in the vertical plane normal to the wall (x = const).
            let seg_half = ring_r * (std::f64::consts::PI / RING_SEGMENTS as f64).tan();
            for k in 0..RING_SEGMENTS {
                let a = std::f64::consts::TAU * (k as f64 + 0.5) / RING_SEGMENTS as f64;
                let centre = c + Vector3::new(0.0, ring_r * a.cos(), ring_r * a.sin());
                let tangent = Vector3::new(0.0, -a.sin(), a.cos());
                let rot = UnitQuaternion::rotation_between(&Vector3::y(), &tangent)
                    .unwrap_or_else(UnitQuaternion::identity);
                let seg = ColliderBuilder::capsule_y(seg_half as f32, wire_r as f32)
                    .position(to_pose(&Isometry3::from_parts(
                        Translation3::from(centre.coords),
                        rot,
                    )))
                    .collision_groups(InteractionGroups::new(
                        RING_GROUP,
                        Group::NONE,
                        InteractionTestMode::And,
                    ));
                colliders.insert_with_parent(seg, wall, &mut bodies);
            }
            holds.insert(id, c);
        }

        // Robot bodies at their initial world poses. Links without mass behind fixed joints
        // (hook, sole frames) are merged into their parents.
        let poses = model.link_poses(&stance.world_from_root, &stance.q)?;
        let mut merged_into: Vec<(LinkId, Isometry3<f64>)> = (0..model.links.len())
            .map(|i| (LinkId(i), Isometry3::identity()))
            .collect();
        for j in &model.joints {
            if !j.kind.is_movable() {
                let (p, off) = merged_into[j.parent.0];
                merged_into[j.child.0] = (p, off * j.parent_from_joint);
            }
        }
        // Self-collision policy: `none`, or `non_adjacent` (links touch each other except across
        // a joint, whose `contacts_enabled` is off).
        let self_collision = sim_cfg.self_collision == SelfCollision::NonAdjacent;
        let robot_filter = if self_collision {
            BOARD_GROUP | ROBOT_GROUP
        } else {
            BOARD_GROUP
        };
        let mut link_bodies: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
        for (i, link) in model.links.iter().enumerate() {
            if merged_into[i].0 != LinkId(i) {
                continue;
            }
            let inertial = &link.inertial;
            let mut mprops_inertia = nalgebra::Matrix3::<f32>::zeros();
            for r in 0..3 {
                for c in 0..3 {
                    mprops_inertia[(r, c)] = inertial.inertia_kg_m2[(r, c)] as f32;
                }
            }
            let inertia = Matrix::from_cols_array(&[
                mprops_inertia[(0, 0)],
                mprops_inertia[(1, 0)],
                mprops_inertia[(2, 0)],
                mprops_inertia[(0, 1)],
                mprops_inertia[(1, 1)],
                mprops_inertia[(2, 1)],
                mprops_inertia[(0, 2)],
                mprops_inertia[(1, 2)],
                mprops_inertia[(2, 2)],
            ]);
            let mp = MassProperties::with_inertia_matrix(
                f32v(&inertial.com_in_link.coords),
                inertial.mass_kg as f32,
                inertia,
            );
            let is_root = i == model.root().0;
            let builder = if is_root && options.fixed_base {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let h = bodies.insert(
                builder
                    .pose(to_pose(&poses[i]))
                    .additional_mass_properties(mp)
                    .can_sleep(false),
            );
            link_bodies[i] = Some(h);
        }
        // Collision boxes of the links that can touch the board; the limbs' engaging links
        // (forearm with the hook, foot) are left out: their contact with the ring is the grip.
        let engaging: Vec<LinkId> = crate::stance::limb_frames(model)?
            .iter()
            .map(|(_, link)| merged_into[link.0].0)
            .collect();
        for (i, link) in model.links.iter().enumerate() {
            let target = merged_into[i];
            if engaging.contains(&target.0) {
                continue;
            }
            let Some(h) = link_bodies[target.0.0] else {
                continue;
            };
            for g in &link.collisions {
                let pose = target.1 * g.link_from_geometry;
                // URDF cylinders run along z, parry's along y: turn y onto z.
                let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
                let (builder, pose) = match &g.shape {
                    Shape::Box { size_m } => (
                        ColliderBuilder::cuboid(
                            (size_m.x / 2.0) as f32,
                            (size_m.y / 2.0) as f32,
                            (size_m.z / 2.0) as f32,
                        ),
                        pose,
                    ),
                    Shape::Sphere { radius_m } => (ColliderBuilder::ball(*radius_m as f32), pose),
                    Shape::Cylinder { radius_m, length_m } => (
                        ColliderBuilder::cylinder((length_m / 2.0) as f32, *radius_m as f32),
                        pose * y_to_z,
                    ),
                    Shape::Capsule { radius_m, length_m } => (
                        ColliderBuilder::capsule_z((length_m / 2.0) as f32, *radius_m as f32),
                        pose,
                    ),
                    Shape::Mesh { .. } => continue,
                };
                let builder = builder
                    .position(to_pose(&pose))
                    .density(0.0)
                    .friction(0.5)
                    .collision_groups(InteractionGroups::new(
                        ROBOT_GROUP,
                        robot_filter,
                        InteractionTestMode::And,
                    ));
                colliders.insert_with_parent(builder, h, &mut bodies);
            }
        }

        // The multibody: one revolute joint per DOF, inserted in the model's (parent-first)
        // joint order, so the construction is the same on every run.
        let root_body = link_bodies[model.root().0].expect("the root has a body");
        let mut joint_handles = Vec::with_capacity(model.dof());
        for &jid in &model.dof_joints {
            let j = model.joint(jid);
            let (parent, parent_off) = merged_into[j.parent.0];
            let parent_body = link_bodies[parent.0].expect("movable joints join bodies");
            let child_body = link_bodies[j.child.0].expect("a movable joint's child has a body");
            let align = x_onto(&j.axis.into_inner());
            let frame1 = parent_off
                * j.parent_from_joint
                * Isometry3::from_parts(Translation3::identity(), align);
            let frame2 = Isometry3::from_parts(Translation3::identity(), align);
            let mut data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(to_pose(&frame1))
                .local_frame2(to_pose(&frame2))
                .contacts_enabled(false)
                .build();
            if j.limits.lower.is_finite() && j.limits.upper.is_finite() {
                data.set_limits(
                    JointAxis::AngX,
                    [j.limits.lower as f32, j.limits.upper as f32],
                );
            }
            data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            let handle = multibody_joints
                .insert(parent_body, child_body, data, true)
                .ok_or_else(|| SimError::BadInput {
                    path: scene.path.clone(),
                    key: "robot.urdf".into(),
                    value: j.name.clone(),
                    message: "this joint would close a kinematic loop; the robot must be a tree"
                        .into(),
                })?;
            joint_handles.push(handle);
        }
        let mut sim_dof_links = Vec::with_capacity(model.dof());
        for h in &joint_handles {
            let (_, lid) = multibody_joints.get(*h).expect("joint exists");
            sim_dof_links.push(lid);
        }
        {
            // Settle the root type (free or fixed) at its body's pose, then set the angles.
            let link_id = *multibody_joints
                .rigid_body_link(root_body)
                .expect("the root is in the multibody");
            let mb = multibody_joints
                .get_multibody_mut(link_id.multibody)
                .expect("multibody exists");
            mb.set_self_contacts_enabled(self_collision);
            mb.forward_kinematics(&bodies, true);
            let mut disp = vec![0.0f32; mb.ndofs()];
            for (d, &lid) in sim_dof_links.iter().enumerate() {
                let a = mb.link(lid).expect("link exists").assembly_id();
                disp[a] = stance.q[d] as f32;
            }
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&bodies, true);
            mb.update_rigid_bodies(&mut bodies, true);
            for (d, &lid) in sim_dof_links.iter().enumerate() {
                let a = mb.link(lid).expect("link exists").assembly_id();
                mb.damping_mut()[a] = servos[d].damping_nm_s_per_rad as f32;
                mb.armature_mut()[a] = servos[d].armature_kg_m2 as f32;
            }
        }

        let limb_frames_v = stance::limb_frames(model)?;
        let mut limb_frames = [LimbFrame {
            link: model.root(),
            point_in_link: Point3::origin(),
        }; 4];
        for (k, (_, frame_link)) in limb_frames_v.iter().enumerate() {
            let (link, off) = merged_into[frame_link.0];
            limb_frames[k] = LimbFrame {
                link,
                point_in_link: Point3::from(off.translation.vector),
            };
        }

        let n = model.dof();
        let mut sim = Sim {
            model: model.clone(),
            servos,
            gravity: scene.gravity(),
            dt,
            substeps: sim_cfg.substeps,
            compensation: scene.servos.gravity_compensation,
            speed_feed_forward: scene.servos.speed_feed_forward,
            capture_radius_m: sim_cfg.capture_radius_mm / 1000.0,
            break_force_n: sim_cfg.grip_break_force_n,
            hook_cone_deg: sim_cfg.hook_cone_deg,
            options,
            holds,
            limb_frames,
            limits: model.position_limits(),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            wall,
            link_bodies,
            dof_links: sim_dof_links,
            root_body,
            grips: std::array::from_fn(|_| Grip {
                joint: None,
                hold: None,
                force: Vector3::zeros(),
                filtered: Vector3::zeros(),
                share: 1.0,
                since_s: f64::NEG_INFINITY,
            }),
            targets: stance.q.clone(),
            setpoints: stance.q.clone(),
            setpoint_rates: vec![0.0; n],
            torques: vec![0.0; n],
            torque_fraction: vec![0.0; n],
            t: 0.0,
            steps: 0,
            events: Vec::new(),
            profile: None,
        };
        if sim.options.grip_start_holds {
            for (limb, hold) in &scene.robot.start_holds {
                sim.command_grip(limb, hold)?;
            }
        }
        Ok(sim)
    }
}

impl Sim {
    /// The model the simulation was built from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Physics time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The servo parameters in `q` order.
    pub fn servos(&self) -> &[ServoParams] {
        &self.servos
    }

    /// The holds of the scene: id → ring centre in the world, m.
    pub fn holds(&self) -> &BTreeMap<String, Point3<f64>> {
        &self.holds
    }

    /// Set the joint targets (rad, `q` order); setpoints follow them at most at the servo's
    /// no-load speed.
    pub fn set_targets(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.model.check_q(q)?;
        self.targets.copy_from_slice(q);
        Ok(())
    }

    /// Set a limb's share of the weight in the gravity compensation (1 normal, 0 unloaded).
    pub fn set_load_share(&mut self, limb: usize, share: f64) {
        self.grips[limb].share = share.clamp(0.0, 1.0);
    }

    /// Index of a limb name in `LIMBS`.
    pub fn limb_index(name: &str) -> Option<usize> {
        LIMBS.iter().position(|l| *l == name)
    }

    /// World position of a limb's engagement frame, m.
    pub fn limb_point(&self, limb: usize) -> Point3<f64> {
        let f = self.limb_frames[limb];
        let h = self.link_bodies[f.link.0].expect("limb links have bodies");
        let pose = from_pose(self.bodies[h].position());
        pose * f.point_in_link
    }

    /// Grip `hold` with `limb` if the limb's frame is within the capture radius of the ring's
    /// centre; returns whether it engaged (an event `grip` or `grip_missed` is recorded).
    /// The joint is anchored where the limb is, so engaging does not snap the limb.
    pub fn command_grip(&mut self, limb: &str, hold: &str) -> Result<bool, SimError> {
        let k = Sim::limb_index(limb).ok_or_else(|| SimError::Unknown {
            what: "limb".into(),
            value: limb.into(),
            hint: "use l_hand, r_hand, l_foot or r_foot".into(),
        })?;
        let centre = *self.holds.get(hold).ok_or_else(|| SimError::Unknown {
            what: "hold".into(),
            value: hold.into(),
            hint: format!("the scene has {} holds, H1…", self.holds.len()),
        })?;
        if self.grips[k].joint.is_some() {
            self.release_index(k, "release", None);
        }
        let p = self.limb_point(k);
        let dist = (p - centre).norm();
        if dist > self.capture_radius_m {
            self.events.push(SimEvent {
                t_s: self.t,
                kind: "grip_missed".into(),
                limb: limb.into(),
                hold: Some(hold.into()),
                detail: Some(format!(
                    "limb frame {:.1} mm from the ring centre (capture radius {:.1} mm)",
                    dist * 1000.0,
                    self.capture_radius_m * 1000.0
                )),
            });
            return Ok(false);
        }
        let f = self.limb_frames[k];
        let body = self.link_bodies[f.link.0].expect("limb links have bodies");
        let joint = SphericalJointBuilder::new()
            .local_anchor1(f32v(&p.coords))
            .local_anchor2(f32v(&f.point_in_link.coords))
            .contacts_enabled(false);
        let h = self.impulse_joints.insert(self.wall, body, joint, true);
        let g = &mut self.grips[k];
        g.joint = Some(h);
        g.hold = Some(hold.into());
        g.force = Vector3::zeros();
        g.filtered = Vector3::zeros();
        g.since_s = self.t;
        self.events.push(SimEvent {
            t_s: self.t,
            kind: "grip".into(),
            limb: limb.into(),
            hold: Some(hold.into()),
            detail: Some(format!("{:.2} mm from the ring centre", dist * 1000.0)),
        });
        Ok(true)
    }

    /// Release a limb's grip (no effect when it holds nothing).
    pub fn release(&mut self, limb: &str) {
        if let Some(k) = Sim::limb_index(limb) {
            self.release_index(k, "release", None);
        }
    }

    fn release_index(&mut self, k: usize, kind: &str, why: Option<String>) {
        let g = &mut self.grips[k];
        if let Some(h) = g.joint.take() {
            self.impulse_joints.remove(h, true);
            let detail = why.map(|why| {
                format!(
                    "{why}: force {:.2} N ({:.2}, {:.2}, {:.2})",
                    g.filtered.norm(),
                    g.filtered.x,
                    g.filtered.y,
                    g.filtered.z
                )
            });
            self.events.push(SimEvent {
                t_s: self.t,
                kind: kind.into(),
                limb: LIMBS[k].into(),
                hold: g.hold.take(),
                detail,
            });
            g.force = Vector3::zeros();
            g.filtered = Vector3::zeros();
        }
    }

    /// Events recorded since the last call.
    pub fn take_events(&mut self) -> Vec<SimEvent> {
        std::mem::take(&mut self.events)
    }

    fn multibody(&self) -> &Multibody {
        let id = self
            .multibody_joints
            .rigid_body_link(self.root_body)
            .expect("root in multibody");
        self.multibody_joints
            .get_multibody(id.multibody)
            .expect("multibody exists")
    }

    /// Joint positions and velocities read from the multibody.
    fn joint_state(&self) -> (Vec<f64>, Vec<f64>) {
        let mb = self.multibody();
        let mut q = Vec::with_capacity(self.dof_links.len());
        let mut qd = Vec::with_capacity(self.dof_links.len());
        for &lid in &self.dof_links {
            let link = mb.link(lid).expect("link exists");
            q.push(link.joint().coords()[3] as f64);
            qd.push(mb.joint_velocity(link)[0] as f64);
        }
        (q, qd)
    }

    fn root_pose(&self) -> Isometry3<f64> {
        from_pose(self.bodies[self.root_body].position())
    }

    /// Advance one time step: setpoints, gravity compensation, servo torque limits, physics,
    /// grip forces and grip breaks. Fails when the state becomes non-finite or absurd.
    pub fn step(&mut self) -> Result<(), SimError> {
        let started = std::time::Instant::now();
        let dt = self.dt;
        let n = self.model.dof();
        // Setpoints follow the targets, rate-limited to the servo's no-load speed.
        for d in 0..n {
            let old = self.setpoints[d];
            let mut new = self.targets[d];
            if self.options.rate_limit_setpoints {
                let max = self.servos[d].no_load_speed_rad_s * dt;
                new = old + (new - old).clamp(-max, max);
            }
            self.setpoints[d] = new;
            self.setpoint_rates[d] = (new - old) / dt;
        }
        let (q, qd) = self.joint_state();
        let base = self.root_pose();
        let poses = self.model.link_poses(&base, &q)?;
        let tau_ff = if self.compensation {
            let mut active = Vec::new();
            for (k, g) in self.grips.iter().enumerate() {
                if g.joint.is_some() && !self.options.fixed_base {
                    active.push(k);
                }
            }
            let points: Vec<Point3<f64>> = active
                .iter()
                .map(|&k| poses[self.limb_frames[k].link.0] * self.limb_frames[k].point_in_link)
                .collect();
            let shares: Vec<f64> = active
                .iter()
                .map(|&k| {
                    let limb_weight = if k < 2 { 1.0 } else { FOOT_WEIGHT_SHARE };
                    (self.grips[k].share * limb_weight).max(1e-3)
                })
                .collect();
            let cog = self.model.center_of_mass_from_poses(&poses)?;
            let weight = self.gravity * self.model.total_mass();
            let forces = distribute_weight(&points, &shares, &cog, &weight);
            let grips: Vec<(LinkId, Point3<f64>, Vector3<f64>)> = active
                .iter()
                .zip(forces)
                .map(|(&k, f)| {
                    (
                        self.limb_frames[k].link,
                        self.limb_frames[k].point_in_link,
                        f,
                    )
                })
                .collect();
            gravity_compensation(&self.model, &poses, &self.gravity, &grips)
        } else {
            nalgebra::DVector::zeros(n)
        };
        // Servo motors: the PD law with the feed-forward folded into the position target
        // (kp (q* + τ_ff/kp − q) = kp (q* − q) + τ_ff), solved implicitly by rapier, and the
        // torque bound of the DC-motor line at the current speed.
        let mut motor_targets = vec![(0.0, 0.0); n];
        {
            let id = *self
                .multibody_joints
                .rigid_body_link(self.root_body)
                .expect("root in multibody");
            let mb = self
                .multibody_joints
                .get_multibody_mut(id.multibody)
                .expect("multibody exists");
            for d in 0..n {
                let s = &self.servos[d];
                let vel_target = if self.speed_feed_forward {
                    self.setpoint_rates[d]
                } else {
                    0.0
                };
                let pos_target = self.setpoints[d] + tau_ff[d] / s.kp_nm_per_rad;
                let predicted = s.kp_nm_per_rad * (pos_target - q[d])
                    + s.kd_nm_s_per_rad * (vel_target - qd[d]);
                let max = s.available_torque(qd[d], predicted);
                motor_targets[d] = (pos_target, vel_target);
                let link = mb.link_mut(self.dof_links[d]).expect("link exists");
                link.joint.data.set_motor(
                    JointAxis::AngX,
                    pos_target as f32,
                    vel_target as f32,
                    s.kp_nm_per_rad as f32,
                    s.kd_nm_s_per_rad as f32,
                );
                link.joint
                    .data
                    .set_motor_max_force(JointAxis::AngX, max as f32);
                // A limit row costs a solve with the multibody's mass matrix even when the
                // joint is far from it: switch it on only near the limit.
                let (lo, hi) = self.limits[d];
                let margin = LIMIT_ACTIVATION_RAD + 2.0 * qd[d].abs() * dt;
                let near = q[d] < lo + margin || q[d] > hi - margin;
                if lo.is_finite() && hi.is_finite() {
                    link.joint.data.limit_axes.set(JointAxesMask::ANG_X, near);
                }
            }
        }
        let before = self.body_poses();
        let control_done = std::time::Instant::now();
        self.pipeline.step(
            Vector::new(
                self.gravity.x as f32,
                self.gravity.y as f32,
                self.gravity.z as f32,
            ),
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        let physics_done = std::time::Instant::now();
        // Time as a whole number of nanoseconds, so the trace prints 0.015, not 0.015000000000000001.
        self.t = ((self.steps + 1) as f64 * dt * 1e9).round() / 1e9;
        self.steps += 1;

        // The torque the implicit motor applied: its law at the end-of-step state, clamped.
        let (q1, qd1) = self.joint_state();
        for d in 0..n {
            let s = &self.servos[d];
            let (pt, vt) = motor_targets[d];
            let law = s.kp_nm_per_rad * (pt - q1[d]) + s.kd_nm_s_per_rad * (vt - qd1[d]);
            let max = s.available_torque(qd[d], law);
            self.torques[d] = law.clamp(-max, max);
            self.torque_fraction[d] = if max > 0.0 {
                law.abs() / max
            } else if law == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
        }
        self.check_finite(&before)?;

        // Grip forces: F_robot = −R₁ λ / h with λ the spherical joint's last-substep impulse,
        // R₁ = identity (the wall body is the world frame) and h = dt / substeps.
        let h = dt / self.substeps as f64;
        let alpha = (dt / BREAK_FILTER_S).min(1.0);
        let mut breaks = Vec::new();
        for (k, g) in self.grips.iter_mut().enumerate() {
            if let Some(jh) = g.joint {
                let imp = self
                    .impulse_joints
                    .get(jh)
                    .expect("grip joint exists")
                    .impulses;
                g.force = -Vector3::new(imp[0] as f64, imp[1] as f64, imp[2] as f64) / h;
                g.filtered += (g.force - g.filtered) * alpha;
                let mag = g.filtered.norm();
                let is_hand = k < 2;
                if mag > self.break_force_n {
                    breaks.push((
                        k,
                        format!("over the hold's limit of {} N", self.break_force_n),
                    ));
                } else if is_hand
                    && self.t - g.since_s > HOOK_SEAT_S
                    && hook_excess(&g.filtered, self.hook_cone_deg.to_radians()) > HOOK_SLIP_N
                {
                    breaks.push((
                        k,
                        format!("outside the hook's {}° cone about +z", self.hook_cone_deg),
                    ));
                }
            }
        }
        for (k, why) in breaks {
            self.release_index(k, "break", Some(why));
        }
        if let Some(p) = &mut self.profile {
            p.steps += 1;
            p.control_s += (control_done - started).as_secs_f64();
            p.physics_s += (physics_done - control_done).as_secs_f64();
            p.readout_s += physics_done.elapsed().as_secs_f64();
        }
        Ok(())
    }

    /// Blow-up check. Speeds come from the pose change over the step (rapier does not keep
    /// multibody links' body velocities current) and from the bodies' own velocities.
    fn check_finite(&self, before: &[Option<Isometry3<f64>>]) -> Result<(), SimError> {
        for (i, h) in self.link_bodies.iter().enumerate() {
            let Some(h) = h else { continue };
            let rb = &self.bodies[*h];
            let now = from_pose(rb.position());
            let mut v = f64v(rb.linvel());
            let mut w = f64v(rb.angvel());
            if let Some(prev) = before[i] {
                let dv = (now.translation.vector - prev.translation.vector) / self.dt;
                let dw = (prev.rotation.inverse() * now.rotation).scaled_axis() / self.dt;
                if dv.norm() > v.norm() || !dv.norm().is_finite() {
                    v = dv;
                }
                if dw.norm() > w.norm() || !dw.norm().is_finite() {
                    w = dw;
                }
            }
            let p = now.translation.vector;
            let name = &self.model.links[i].name;
            if !(v
                .iter()
                .chain(w.iter())
                .chain(p.iter())
                .all(|x| x.is_finite()))
            {
                return Err(SimError::BlowUp {
                    t_s: self.t,
                    link: name.clone(),
                    what: "has a non-finite position or velocity".into(),
                });
            }
            if v.norm() > MAX_LINEAR_SPEED_M_S {
                return Err(SimError::BlowUp {
                    t_s: self.t,
                    link: name.clone(),
                    what: format!(
                        "moves at {:.1} m/s (limit {MAX_LINEAR_SPEED_M_S} m/s)",
                        v.norm()
                    ),
                });
            }
            if w.norm() > MAX_ANGULAR_SPEED_RAD_S {
                return Err(SimError::BlowUp {
                    t_s: self.t,
                    link: name.clone(),
                    what: format!(
                        "spins at {:.1} rad/s (limit {MAX_ANGULAR_SPEED_RAD_S} rad/s)",
                        w.norm()
                    ),
                });
            }
        }
        Ok(())
    }

    /// The current state as plain data.
    pub fn state(&self) -> SimState {
        let (q, qd) = self.joint_state();
        let base = self.root_pose();
        let poses = self
            .model
            .link_poses(&base, &q)
            .expect("q has the model's length");
        let cog = self
            .model
            .center_of_mass_from_poses(&poses)
            .unwrap_or(Point3::origin());
        let grips = std::array::from_fn(|k| {
            let g = &self.grips[k];
            GripState {
                active: g.joint.is_some(),
                hold: g.hold.clone(),
                force_n: [g.force.x, g.force.y, g.force.z],
            }
        });
        SimState {
            t_s: self.t,
            steps: self.steps,
            q,
            qd,
            setpoints: self.setpoints.clone(),
            torques_nm: self.torques.clone(),
            torque_fraction: self.torque_fraction.clone(),
            world_from_root: base,
            world_from_links: poses,
            cog,
            grips,
        }
    }

    /// Start accumulating a [`StepProfile`].
    pub fn enable_profiling(&mut self) {
        self.profile = Some(StepProfile::default());
    }

    /// The profile accumulated so far, if profiling is on.
    pub fn profile(&self) -> Option<&StepProfile> {
        self.profile.as_ref()
    }

    /// World poses of the rapier bodies (for checks against the model's kinematics).
    pub fn body_poses(&self) -> Vec<Option<Isometry3<f64>>> {
        self.link_bodies
            .iter()
            .map(|h| h.map(|h| from_pose(self.bodies[h].position())))
            .collect()
    }
}

/// How far a hook's load lies outside its cone of half-angle `cone` about +z, N:
/// |F|·sin(θ − cone) for a force at angle θ from +z beyond the cone, else 0.
pub fn hook_excess(f: &Vector3<f64>, cone: f64) -> f64 {
    let mag = f.norm();
    if mag == 0.0 {
        return 0.0;
    }
    let theta = (f.z / mag).clamp(-1.0, 1.0).acos();
    if theta <= cone {
        0.0
    } else {
        mag * (theta - cone).min(std::f64::consts::FRAC_PI_2).sin()
    }
}
