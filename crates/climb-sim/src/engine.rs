//! The rapier side of the simulation: the robot as a reduced-coordinate multibody with a
//! free-floating pelvis, the wall as one fixed body (board + a ring collider per hold), grips as
//! spherical impulse joints. Every rapier type stays inside this module; the rest of the crate
//! talks to [`Engine`] in `f64` nalgebra values.

use climb_model::{LinkId, Model, Shape};
use climb_robot::RobotState;
use climb_scene::SelfCollision;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use crate::controller::MotorCommand;
use crate::error::SimError;
use crate::model::{LimbFrame, SimModel};

/// A link moving faster than this is a blow-up, m/s (the robot's limbs reach at most
/// 7.48 rad/s × 0.4 m ≈ 3 m/s; a free fall from the wall top lasts < 0.5 s, < 5 m/s).
pub const MAX_LINEAR_SPEED_M_S: f64 = 50.0;
/// A link spinning faster than this is a blow-up, rad/s (servo no-load speed 7.48 rad/s;
/// a few joints in series stay below 40 rad/s).
pub const MAX_ANGULAR_SPEED_RAD_S: f64 = 500.0;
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

/// The rapier world of one simulation.
pub struct Engine {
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
    /// The fixed wall body (board and rings); holds attach to it.
    wall: RigidBodyHandle,
    /// Rapier body of each model link that carries one (`None`: merged into its parent).
    link_bodies: Vec<Option<RigidBodyHandle>>,
    /// For each DOF: the multibody link id.
    dof_links: Vec<usize>,
    root_body: RigidBodyHandle,
}

/// A grip's constraint in the engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GripJoint(ImpulseJointHandle);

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

/// rapier's integration parameters of `m`: its step and substeps, `m.options`' PGS
/// iterations, and the patch's block solve unless pristine rapier is asked for.
fn integration_parameters(m: &SimModel) -> Result<IntegrationParameters, SimError> {
    let mut params = IntegrationParameters {
        dt: m.dt_s as f32,
        num_solver_iterations: m.substeps,
        // Slop and prediction distances scale with this: the robot is 0.4 m tall.
        length_unit: 0.2,
        ..IntegrationParameters::default()
    };
    params.warmstart_joints = true;
    if m.options.pgs_iterations == 0 {
        return Err(SimError::BadInput {
            path: m.model().name.clone().into(),
            key: "SimOptions.pgs_iterations".into(),
            value: "0".into(),
            message: "the solver needs at least one PGS iteration per substep".into(),
        });
    }
    params.num_internal_pgs_iterations = m.options.pgs_iterations;
    // The patch's exact block solve of the multibody's motor, limit and grip rows
    // (vendor/README.md); pristine rapier sweeps them with PGS.
    params.multibody_block_solve = !m.options.pristine_rapier;
    Ok(params)
}

/// The wall as one fixed body: each panel's board behind its face (the plane y = 0 when the
/// wall is one vertical panel, else turned about the panel's bottom edge), rings in front of
/// them along their faces' normals.
fn insert_wall(
    m: &SimModel,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> RigidBodyHandle {
    let wall = bodies.insert(RigidBodyBuilder::fixed());
    let w = &m.wall;
    let (bw, bh, bt) = (w.width_m, w.height_m, w.thickness_m);
    let boards = if w.is_vertical() {
        let board =
            ColliderBuilder::cuboid((bw / 2.0) as f32, (bt / 2.0) as f32, (bh / 2.0) as f32);
        vec![board.translation(Vector::new(
            (bw / 2.0) as f32,
            (bt / 2.0) as f32,
            (w.bottom_m + bh / 2.0) as f32,
        ))]
    } else {
        // Each panel's board, turned about its hinge onto its incline.
        w.boards()
            .iter()
            .map(|b| {
                let half = b.size_m / 2.0;
                ColliderBuilder::cuboid(half.x as f32, half.y as f32, half.z as f32)
                    .position(to_pose(&b.pose()))
            })
            .collect()
    };
    for board in boards {
        let board = board
            .collision_groups(InteractionGroups::new(
                BOARD_GROUP,
                ROBOT_GROUP,
                InteractionTestMode::And,
            ))
            .friction(0.5);
        colliders.insert_with_parent(board, wall, bodies);
    }
    let ring_r = w.ring_radius_m;
    let wire_r = w.wire_radius_m;
    let rings = m
        .holds
        .iter()
        .filter(|(id, _)| m.hold_grips.get(*id).is_none_or(|g| g.kind.is_ring()));
    for c in rings.map(|(_, c)| *c) {
        // The ring stands in the plane normal to the wall (x = const), on any incline.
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
            colliders.insert_with_parent(seg, wall, bodies);
        }
    }
    wall
}

/// A rigid body for each link that is not merged into its parent, at `poses`, with the
/// link's mass properties; the root is fixed with `fixed_base`.
fn insert_link_bodies(
    m: &SimModel,
    poses: &[Isometry3<f64>],
    bodies: &mut RigidBodySet,
) -> Vec<Option<RigidBodyHandle>> {
    let model = m.model();
    let mut link_bodies: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
    for (i, link) in model.links.iter().enumerate() {
        if m.merged_into[i].0 != LinkId(i) {
            continue;
        }
        let is_root = i == model.root().0;
        let builder = if is_root && m.options.fixed_base {
            RigidBodyBuilder::fixed()
        } else {
            RigidBodyBuilder::dynamic()
        };
        let h = bodies.insert(
            builder
                .pose(to_pose(&poses[i]))
                .additional_mass_properties(mass_properties(&link.inertial))
                .can_sleep(false),
        );
        link_bodies[i] = Some(h);
    }
    link_bodies
}

/// A link's mass, centre of mass and inertia in rapier's `f32` terms.
fn mass_properties(inertial: &climb_model::Inertial) -> MassProperties {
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
    MassProperties::with_inertia_matrix(
        f32v(&inertial.com_in_link.coords),
        inertial.mass_kg as f32,
        inertia,
    )
}

/// Collision shapes of the links that can touch the board (meshes skipped); the limbs'
/// engaging links (forearm with the hook, foot) are left out: their contact with the ring is
/// the grip.
fn insert_link_colliders(
    m: &SimModel,
    link_bodies: &[Option<RigidBodyHandle>],
    robot_filter: Group,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) {
    let engaging: Vec<LinkId> = m.limb_frames.iter().map(|f| f.link).collect();
    for (i, link) in m.model().links.iter().enumerate() {
        let target = m.merged_into[i];
        if engaging.contains(&target.0) {
            continue;
        }
        let Some(h) = link_bodies[target.0.0] else {
            continue;
        };
        for g in &link.collisions {
            let Some((builder, pose)) = collider_of(&g.shape, target.1 * g.link_from_geometry)
            else {
                continue;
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
            colliders.insert_with_parent(builder, h, bodies);
        }
    }
}

/// The collider of a URDF shape at `pose` in its body, and its pose in parry's axes; `None`
/// for a mesh.
fn collider_of(shape: &Shape, pose: Isometry3<f64>) -> Option<(ColliderBuilder, Isometry3<f64>)> {
    // URDF cylinders run along z, parry's along y: turn y onto z.
    let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
    Some(match shape {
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
        Shape::Mesh { .. } => return None,
    })
}

/// The multibody: one revolute joint per DOF, inserted in the model's (parent-first) joint
/// order, so the construction is the same on every run. Returns each DOF's multibody link.
fn insert_joints(
    m: &SimModel,
    link_bodies: &[Option<RigidBodyHandle>],
    multibody_joints: &mut MultibodyJointSet,
) -> Result<Vec<usize>, SimError> {
    let model = m.model();
    let mut joint_handles = Vec::with_capacity(model.dof());
    for &jid in &model.dof_joints {
        let j = model.joint(jid);
        let (parent, parent_off) = m.merged_into[j.parent.0];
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
                path: model.name.clone().into(),
                key: "robot.urdf".into(),
                value: j.name.clone(),
                message: "this joint would close a kinematic loop; the robot must be a tree".into(),
            })?;
        joint_handles.push(handle);
    }
    Ok(joint_handles
        .iter()
        .map(|h| multibody_joints.get(*h).expect("joint exists").1)
        .collect())
}

/// Put the multibody at its root body's pose with `start`'s joint angles, and give each DOF
/// its servo's damping and armature.
fn pose_multibody(
    m: &SimModel,
    start: &RobotState,
    dof_links: &[usize],
    mb: &mut Multibody,
    bodies: &mut RigidBodySet,
) {
    mb.forward_kinematics(bodies, true);
    let mut disp = vec![0.0f32; mb.ndofs()];
    for (d, &lid) in dof_links.iter().enumerate() {
        let a = mb.link(lid).expect("link exists").assembly_id();
        disp[a] = start.q[d] as f32;
    }
    mb.apply_displacements(&disp);
    mb.forward_kinematics(bodies, true);
    mb.update_rigid_bodies(bodies, true);
    for (d, &lid) in dof_links.iter().enumerate() {
        let a = mb.link(lid).expect("link exists").assembly_id();
        mb.damping_mut()[a] = m.servos[d].damping_nm_s_per_rad as f32;
        mb.armature_mut()[a] = m.servos[d].armature_kg_m2 as f32;
    }
}

impl Engine {
    /// Build the rapier world of `m` with the robot at `start` (root pose and joint angles).
    pub fn build(m: &SimModel, start: &RobotState) -> Result<Engine, SimError> {
        let model = m.model();
        model.check_q(&start.q)?;
        let params = integration_parameters(m)?;
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let impulse_joints = ImpulseJointSet::new();
        let wall = insert_wall(m, &mut bodies, &mut colliders);

        // Robot bodies at their initial world poses. Links without mass behind fixed joints
        // (hook, sole frames) are merged into their parents.
        let poses = model.link_poses(&start.world_from_root, &start.q)?;
        let link_bodies = insert_link_bodies(m, &poses, &mut bodies);
        // Self-collision policy: `none`, or `non_adjacent` (links touch each other except across
        // a joint, whose `contacts_enabled` is off).
        let self_collision = m.self_collision == SelfCollision::NonAdjacent;
        let robot_filter = if self_collision {
            BOARD_GROUP | ROBOT_GROUP
        } else {
            BOARD_GROUP
        };
        insert_link_colliders(m, &link_bodies, robot_filter, &mut bodies, &mut colliders);

        let root_body = link_bodies[model.root().0].expect("the root has a body");
        let dof_links = insert_joints(m, &link_bodies, &mut multibody_joints)?;
        // Settle the root type (free or fixed) at its body's pose, then set the angles.
        let link_id = *multibody_joints
            .rigid_body_link(root_body)
            .expect("the root is in the multibody");
        let mb = multibody_joints
            .get_multibody_mut(link_id.multibody)
            .expect("multibody exists");
        mb.set_self_contacts_enabled(self_collision);
        mb.set_pristine_algorithms(m.options.pristine_rapier);
        pose_multibody(m, start, &dof_links, mb, &mut bodies);

        Ok(Engine {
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
            dof_links,
            root_body,
        })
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

    /// Joint positions (rad) and velocities (rad/s) in `q` order.
    pub fn joint_state(&self) -> (Vec<f64>, Vec<f64>) {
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

    /// Pose of the root link.
    pub fn root_pose(&self) -> Isometry3<f64> {
        from_pose(self.bodies[self.root_body].position())
    }

    /// Set every joint's motor (the PD law solved implicitly by rapier, bounded by the
    /// command's torque) and switch limit rows on only near a limit: a limit row costs a solve
    /// with the multibody's mass matrix even when the joint is far from it.
    ///
    /// With `start` = (each joint's law at the step's start, θ) the motor applies
    /// `θ · law(end of step) + (1 − θ) · law_start` instead of the law at the end of the step
    /// alone (θ = ½: the trapezoidal rule on the servo force; see [`crate::sim::servo_theta`]).
    pub fn apply_motors(
        &mut self,
        m: &SimModel,
        commands: &[MotorCommand],
        start: Option<(&[f64], f64)>,
        q: &[f64],
        qd: &[f64],
    ) {
        let id = *self
            .multibody_joints
            .rigid_body_link(self.root_body)
            .expect("root in multibody");
        let mb = self
            .multibody_joints
            .get_multibody_mut(id.multibody)
            .expect("multibody exists");
        for (d, c) in commands.iter().enumerate() {
            let s = &m.servos[d];
            let link = mb.link_mut(self.dof_links[d]).expect("link exists");
            // rapier's force-based motor applies k (p − q) + c u − (k dt + c) v⁺ (v⁺: the
            // velocity at the step's end). With k = θ kp, c = θ kd, u = q̇* and the target moved
            // by (1 − θ)/θ · law_start / kp it applies θ · law⁺ + (1 − θ) · law_start.
            let (target, stiffness, damping) = match start {
                Some((law_start, theta)) if theta < 1.0 => (
                    c.position_rad + (1.0 - theta) / theta * law_start[d] / s.kp_nm_per_rad,
                    theta * s.kp_nm_per_rad,
                    theta * s.kd_nm_s_per_rad,
                ),
                _ => (c.position_rad, s.kp_nm_per_rad, s.kd_nm_s_per_rad),
            };
            link.joint.data.set_motor(
                JointAxis::AngX,
                target as f32,
                c.velocity_rad_s as f32,
                stiffness as f32,
                damping as f32,
            );
            link.joint
                .data
                .set_motor_max_force(JointAxis::AngX, c.max_torque_nm as f32);
            let (lo, hi) = m.limits[d];
            let margin = LIMIT_ACTIVATION_RAD + 2.0 * qd[d].abs() * m.dt_s;
            let near = q[d] < lo + margin || q[d] > hi - margin;
            if lo.is_finite() && hi.is_finite() {
                link.joint.data.limit_axes.set(JointAxesMask::ANG_X, near);
            }
        }
    }

    /// One physics step under `gravity`.
    pub fn step(&mut self, gravity: &Vector3<f64>) {
        self.pipeline.step(
            f32v(gravity),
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
    }

    /// Contact pairs with an active contact after the last step (link–board, link–ring, or
    /// self-contact when it is on).
    pub fn active_contact_pairs(&self) -> usize {
        self.narrow_phase
            .contact_pairs()
            .filter(|p| p.has_any_active_contact())
            .count()
    }

    /// World position of a limb's engagement frame, m.
    pub fn frame_point(&self, f: &LimbFrame) -> Point3<f64> {
        let h = self.link_bodies[f.link.0].expect("limb links have bodies");
        from_pose(self.bodies[h].position()) * f.point_in_link
    }

    /// Attach a limb frame to the wall where it is now (the anchor on the wall is the frame's
    /// current world position, so engaging does not snap the limb).
    pub fn add_grip(&mut self, f: &LimbFrame) -> GripJoint {
        let p = self.frame_point(f);
        let body = self.link_bodies[f.link.0].expect("limb links have bodies");
        let joint = SphericalJointBuilder::new()
            .local_anchor1(f32v(&p.coords))
            .local_anchor2(f32v(&f.point_in_link.coords))
            .contacts_enabled(false);
        GripJoint(self.impulse_joints.insert(self.wall, body, joint, true))
    }

    /// Detach a grip.
    pub fn remove_grip(&mut self, g: GripJoint) {
        self.impulse_joints.remove(g.0, true);
    }

    /// Force of the hold on the robot over the last step, world, N: F = −R₁ λ / h with λ the
    /// spherical joint's last-substep impulse, R₁ = identity (the wall body is the world frame)
    /// and h = dt / substeps.
    pub fn grip_force(&self, g: GripJoint, h_s: f64) -> Vector3<f64> {
        let imp = self
            .impulse_joints
            .get(g.0)
            .expect("grip joint exists")
            .impulses;
        -Vector3::new(imp[0] as f64, imp[1] as f64, imp[2] as f64) / h_s
    }

    /// World poses of the rapier bodies, by model link (for checks against the model's kinematics).
    pub fn body_poses(&self) -> Vec<Option<Isometry3<f64>>> {
        self.link_bodies
            .iter()
            .map(|h| h.map(|h| from_pose(self.bodies[h].position())))
            .collect()
    }

    /// Blow-up check. Speeds come from the pose change over the step (rapier does not keep
    /// multibody links' body velocities current) and from the bodies' own velocities.
    pub fn check_finite(
        &self,
        model: &Model,
        before: &[Option<Isometry3<f64>>],
        dt_s: f64,
        t_s: f64,
    ) -> Result<(), SimError> {
        for (i, h) in self.link_bodies.iter().enumerate() {
            let Some(h) = h else { continue };
            let rb = &self.bodies[*h];
            let now = from_pose(rb.position());
            let mut v = f64v(rb.linvel());
            let mut w = f64v(rb.angvel());
            if let Some(prev) = before[i] {
                let dv = (now.translation.vector - prev.translation.vector) / dt_s;
                let dw = (prev.rotation.inverse() * now.rotation).scaled_axis() / dt_s;
                if dv.norm() > v.norm() || !dv.norm().is_finite() {
                    v = dv;
                }
                if dw.norm() > w.norm() || !dw.norm().is_finite() {
                    w = dw;
                }
            }
            let p = now.translation.vector;
            let name = &model.links[i].name;
            if !(v
                .iter()
                .chain(w.iter())
                .chain(p.iter())
                .all(|x| x.is_finite()))
            {
                return Err(SimError::BlowUp {
                    t_s,
                    link: name.clone(),
                    what: "has a non-finite position or velocity".into(),
                });
            }
            if v.norm() > MAX_LINEAR_SPEED_M_S {
                return Err(SimError::BlowUp {
                    t_s,
                    link: name.clone(),
                    what: format!(
                        "moves at {:.1} m/s (limit {MAX_LINEAR_SPEED_M_S} m/s)",
                        v.norm()
                    ),
                });
            }
            if w.norm() > MAX_ANGULAR_SPEED_RAD_S {
                return Err(SimError::BlowUp {
                    t_s,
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
}
