//! What a frame shows, as plain data ([`Frame`]), and its conversion into a draw list of
//! mesh instances (pure CPU work, no GPU).

use climb_model::{Model, Shape};
use climb_scene::WallGeometry;
use nalgebra::{
    Isometry3, Matrix3, Matrix4, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use std::path::PathBuf;

use crate::camera::Pinhole;

/// The robot in a frame: its model and the world pose of every link (index = `LinkId.0`), as
/// `model.link_poses(&world_from_root, &q)` or the simulator's bodies give them.
#[derive(Debug, Clone, Copy)]
pub struct RobotView<'a> {
    pub model: &'a Model,
    pub world_from_link: &'a [Isometry3<f64>],
}

/// A force a hand or foot applies at a hold, drawn as an arrow from `at_m` along `force_n`.
#[derive(Debug, Clone, PartialEq)]
pub struct GripForce {
    pub at_m: Point3<f64>,
    pub force_n: Vector3<f64>,
}

/// Optional overlays a researcher wants to see on top of the scene (drawn without depth test,
/// so the centre of gravity inside the torso stays visible).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overlays {
    /// The current centre of gravity, m.
    pub cog_m: Option<Point3<f64>>,
    /// The centre of gravity's path so far, m, oldest first.
    pub cog_path_m: Vec<Point3<f64>>,
    /// Grip forces at the holds.
    pub grip_forces: Vec<GripForce>,
}

/// Everything one rendered image shows.
#[derive(Debug, Clone)]
pub struct Frame<'a> {
    pub camera: Pinhole,
    /// The pegboard and its ring holds (ring centres in the world, m), if drawn.
    pub wall: Option<WallView>,
    pub robot: Option<RobotView<'a>>,
    /// A floor at z = 0.
    pub floor: bool,
    pub overlays: Overlays,
}

/// The wall of a scene and where its rings are.
#[derive(Debug, Clone, PartialEq)]
pub struct WallView {
    pub wall: WallGeometry,
    /// Ring centres in the world, m (`World::holds` of kind ring).
    pub rings_m: Vec<Point3<f64>>,
    /// Pegs: the point of the face each stands out of and the face's outward normal, world.
    pub pegs_m: Vec<(Point3<f64>, Vector3<f64>)>,
    /// Jugs: the centre of each half-sphere (on its face), world, m.
    pub jugs_m: Vec<Point3<f64>>,
}

/// Drawn radius of a drilled hole, m. The scene does not give one; 3 mm (an M6 bolt's
/// clearance hole) looks right at the dissertation's 35 mm pitch.
pub const HOLE_RADIUS_M: f64 = 0.003;
/// Floor tile edge, m.
pub const FLOOR_TILE_M: f64 = 0.25;
/// Half the floor's edge, m (large enough that no camera here sees its border).
pub const FLOOR_HALF_M: f64 = 6.0;
/// Arrow length per newton of grip force, m/N (10 N, about two thirds of the robot's weight,
/// draws 0.1 m).
pub const ARROW_M_PER_N: f64 = 0.01;
/// Radius of the CoG marker and of its path, m.
pub const COG_MARKER_RADIUS_M: f64 = 0.012;
pub const COG_PATH_RADIUS_M: f64 = 0.003;

/// Colours (linear RGB) of the parts the URDF does not colour.
pub const BOARD_RGB: [f32; 3] = [0.62, 0.42, 0.22];
pub const FLOOR_RGB: [f32; 3] = [0.55, 0.56, 0.58];
pub const RING_RGB: [f32; 3] = [0.70, 0.71, 0.74];
/// Colour of a peg (a light hardwood dowel) and of a jug (a resin hold).
pub const PEG_RGB: [f32; 3] = [0.86, 0.74, 0.52];
pub const JUG_RGB: [f32; 3] = [0.85, 0.33, 0.12];
pub const DEFAULT_LINK_RGB: [f32; 3] = [0.5, 0.5, 0.5];
pub const COG_RGB: [f32; 3] = [1.0, 0.85, 0.0];
pub const COG_PATH_RGB: [f32; 3] = [1.0, 0.45, 0.0];
pub const ARROW_RGB: [f32; 3] = [0.1, 0.8, 0.2];

/// Shading of an instance (must match the shader's `MAT_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Material {
    Plain = 0,
    Board = 1,
    Floor = 2,
    Overlay = 3,
}

/// Which vertex buffer an instance draws.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
///
/// Draw order is this order (instances are sorted by key, stably): the robot first, then the
/// rings, then the board and the floor, so that the depth test rejects hidden fragments
/// before they are shaded (a CPU rasteriser pays for every shaded fragment).
pub enum MeshKey {
    /// A mesh file (its winding is not trusted, so it is drawn without back-face culling).
    File(PathBuf),
    /// Capsule radius and length (m) as `f32` bits: the shape is not a scaled unit mesh.
    Capsule(u32, u32),
    Sphere,
    Cylinder,
    /// The CoG path's low-poly sphere and cylinder (`geometry::THIN_SEGMENTS` facets).
    ThinSphere,
    ThinCylinder,
    Cone,
    /// Torus centre-line and tube radius (m) as `f32` bits.
    Torus(u32, u32),
    Box,
}

impl MeshKey {
    /// Whether the mesh's triangles all wind counter-clockwise seen from outside (true for
    /// the generated primitives), so back faces may be culled.
    pub fn closed_and_outward(&self) -> bool {
        !matches!(self, MeshKey::File(_))
    }
}

/// One mesh instance: its world transform (may scale), colour and material.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    pub mesh: MeshKey,
    pub world_from_mesh: Matrix4<f64>,
    pub rgb: [f32; 3],
    pub material: Material,
}

/// The per-instance vertex data the shader reads.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct InstanceRaw {
    pub model: [[f32; 4]; 4],
    pub normal: [[f32; 4]; 3],
    pub color: [f32; 4],
    pub params: [f32; 4],
}

impl Instance {
    pub fn raw(&self) -> InstanceRaw {
        let m = self.world_from_mesh;
        let linear: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let nm = linear
            .try_inverse()
            .map(|i| i.transpose())
            .unwrap_or_else(Matrix3::identity);
        let col4 = |c: usize| {
            [
                m[(0, c)] as f32,
                m[(1, c)] as f32,
                m[(2, c)] as f32,
                m[(3, c)] as f32,
            ]
        };
        let col3 = |c: usize| [nm[(0, c)] as f32, nm[(1, c)] as f32, nm[(2, c)] as f32, 0.0];
        InstanceRaw {
            model: [col4(0), col4(1), col4(2), col4(3)],
            normal: [col3(0), col3(1), col3(2)],
            color: [self.rgb[0], self.rgb[1], self.rgb[2], 1.0],
            params: [self.material as u32 as f32, 0.0, 0.0, 0.0],
        }
    }
}

fn scaled(iso: &Isometry3<f64>, s: Vector3<f64>) -> Matrix4<f64> {
    iso.to_homogeneous() * Matrix4::new_nonuniform_scaling(&s)
}

/// A transform putting mesh z along the segment `a → b`, with radius scale `r` and the length
/// as z scale (for the unit cylinder, centred; for the cone, from its base).
fn along(a: &Point3<f64>, b: &Point3<f64>, r: f64, centred: bool) -> Option<Matrix4<f64>> {
    let d = b - a;
    let len = d.norm();
    if len.is_nan() || len <= 1e-9 {
        return None;
    }
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &d).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let origin = if centred { a + d * 0.5 } else { *a };
    Some(scaled(
        &Isometry3::from_parts(Translation3::from(origin.coords), rot),
        Vector3::new(r, r, len),
    ))
}

/// Linear RGB of a URDF colour (URDF colours are taken as sRGB, as viewers display them).
fn srgb_to_linear(c: f64) -> f32 {
    let c = c.clamp(0.0, 1.0);
    (if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }) as f32
}

impl<'a> Frame<'a> {
    /// The wall alone, with the floor, seen by `camera`: no robot, no overlays.
    pub fn of_wall(camera: Pinhole, wall: WallView) -> Frame<'a> {
        Frame {
            camera,
            wall: Some(wall),
            robot: None,
            floor: true,
            overlays: Overlays::default(),
        }
    }
}

impl Frame<'_> {
    /// Lit instances (scene geometry, which casts and receives shadows) and overlay instances.
    pub fn instances(&self) -> (Vec<Instance>, Vec<Instance>) {
        let mut lit = Vec::new();
        // Nearest first: the floor's box comes after the board's (see `MeshKey`).
        if let Some(r) = &self.robot {
            robot_instances(r, &mut lit);
        }
        if let Some(w) = &self.wall {
            wall_instances(w, &mut lit);
        }
        if self.floor {
            // Top face at z = 0.
            let t = 0.01;
            lit.push(Instance {
                mesh: MeshKey::Box,
                world_from_mesh: Matrix4::new_translation(&Vector3::new(0.0, 0.0, -0.5 * t))
                    * Matrix4::new_nonuniform_scaling(&Vector3::new(
                        2.0 * FLOOR_HALF_M,
                        2.0 * FLOOR_HALF_M,
                        t,
                    )),
                rgb: FLOOR_RGB,
                material: Material::Floor,
            });
        }
        (lit, overlay_instances(&self.overlays))
    }

    /// Centre and radius of a sphere around everything that casts or receives a shadow worth
    /// seeing (the wall and the robot; the floor only near them).
    pub fn shadow_bounds(&self) -> (Point3<f64>, f64) {
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let mut add = |p: Point3<f64>| {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        };
        if let Some(w) = &self.wall {
            let (x0, z0, wd, ht) = board_rect_m(&w.wall);
            if w.wall.is_vertical() {
                add(Point3::new(x0, -0.1, z0.min(0.0)));
                add(Point3::new(x0 + wd, w.wall.thickness_m, z0 + ht));
            } else {
                // Each panel's board: its face corners, 0.1 m in front and its thickness
                // behind.
                for b in w.wall.boards() {
                    let n = b.tilt.map_or(-Vector3::y(), |t| t * -Vector3::y());
                    for p in b.face_corners_m() {
                        add(p + n * 0.1);
                        add(p - n * w.wall.thickness_m);
                    }
                }
                add(Point3::new(x0, 0.0, z0.min(0.0)));
            }
        }
        if let Some(r) = &self.robot {
            for p in r.world_from_link {
                add(Point3::from(p.translation.vector));
            }
        }
        if !lo.x.is_finite() {
            return (Point3::origin(), 1.0);
        }
        let margin = 0.3;
        let c = nalgebra::center(&lo, &hi);
        (c, 0.5 * (hi - lo).norm() + margin)
    }
}

/// Board rectangle in the face's own frame (on a vertical face the plane y = 0; an inclined
/// face is this rectangle turned by [`board_tilt`] about the hinge): left x, bottom z, width,
/// height (m).
pub fn board_rect_m(w: &WallGeometry) -> (f64, f64, f64, f64) {
    (0.0, w.bottom_m, w.width_m, w.height_m)
}

fn wall_instances(w: &WallView, out: &mut Vec<Instance>) {
    let wall = w.wall;
    // Each panel's board: its climbing face at the box's front (y = its corner), its back one
    // thickness behind, turned about its hinge to the panel's incline.
    for b in wall.boards() {
        let upright = Matrix4::new_translation(&b.upright_centre_m().coords)
            * Matrix4::new_nonuniform_scaling(&b.size_m);
        out.push(Instance {
            mesh: MeshKey::Box,
            world_from_mesh: match b.tilt {
                Some(t) => t.to_homogeneous() * upright,
                None => upright,
            },
            rgb: BOARD_RGB,
            material: Material::Board,
        });
    }
    let (major, minor) = (wall.ring_radius_m as f32, wall.wire_radius_m as f32);
    for c in &w.rings_m {
        // The ring lies level (axis z), like an eye bolt turned flat: the hooks drop into it
        // from above and the feet stand on it. Its bolt (8 mm long, hidden behind the ring's
        // back from most views) is not drawn.
        out.push(Instance {
            mesh: MeshKey::Torus(major.to_bits(), minor.to_bits()),
            world_from_mesh: Matrix4::new_translation(&c.coords),
            rgb: RING_RGB,
            material: Material::Plain,
        });
    }
    for (p, n) in &w.pegs_m {
        let tip = p + n * wall.peg_length_m;
        if let Some(m) = along(p, &tip, wall.peg_radius_m, true) {
            out.push(Instance {
                mesh: MeshKey::Cylinder,
                world_from_mesh: m,
                rgb: PEG_RGB,
                material: Material::Plain,
            });
        }
    }
    for c in &w.jugs_m {
        // A whole sphere: its back half lies inside the board.
        out.push(Instance {
            mesh: MeshKey::Sphere,
            world_from_mesh: Matrix4::new_translation(&c.coords)
                * Matrix4::new_scaling(wall.jug_radius_m),
            rgb: JUG_RGB,
            material: Material::Plain,
        });
    }
}

fn robot_instances(r: &RobotView<'_>, out: &mut Vec<Instance>) {
    for (link, pose) in r.model.links.iter().zip(r.world_from_link) {
        for g in &link.visuals {
            let t = pose * g.link_from_geometry;
            let (mesh, m) = match &g.shape {
                Shape::Box { size_m } => (MeshKey::Box, scaled(&t, *size_m)),
                Shape::Cylinder { radius_m, length_m } => (
                    MeshKey::Cylinder,
                    scaled(&t, Vector3::new(*radius_m, *radius_m, *length_m)),
                ),
                Shape::Sphere { radius_m } => {
                    (MeshKey::Sphere, scaled(&t, Vector3::repeat(*radius_m)))
                }
                Shape::Capsule { radius_m, length_m } => (
                    MeshKey::Capsule((*radius_m as f32).to_bits(), (*length_m as f32).to_bits()),
                    t.to_homogeneous(),
                ),
                Shape::Mesh { path, scale, .. } => {
                    (MeshKey::File(path.clone()), scaled(&t, *scale))
                }
            };
            // The loader resolves named URDF materials into `rgba`.
            let rgb = g
                .rgba
                .map(|c| {
                    [
                        srgb_to_linear(c[0]),
                        srgb_to_linear(c[1]),
                        srgb_to_linear(c[2]),
                    ]
                })
                .unwrap_or(DEFAULT_LINK_RGB);
            out.push(Instance {
                mesh,
                world_from_mesh: m,
                rgb,
                material: Material::Plain,
            });
        }
    }
}

fn overlay_instances(o: &Overlays) -> Vec<Instance> {
    let mut out = Vec::new();
    let push = |out: &mut Vec<Instance>, mesh: MeshKey, m: Matrix4<f64>, rgb: [f32; 3]| {
        out.push(Instance {
            mesh,
            world_from_mesh: m,
            rgb,
            material: Material::Overlay,
        })
    };
    for (a, b) in o.cog_path_m.iter().zip(o.cog_path_m.iter().skip(1)) {
        if let Some(m) = along(a, b, COG_PATH_RADIUS_M, true) {
            push(&mut out, MeshKey::ThinCylinder, m, COG_PATH_RGB);
        }
        push(
            &mut out,
            MeshKey::ThinSphere,
            Matrix4::new_translation(&b.coords) * Matrix4::new_scaling(COG_PATH_RADIUS_M),
            COG_PATH_RGB,
        );
    }
    if let Some(c) = o.cog_m {
        push(
            &mut out,
            MeshKey::Sphere,
            Matrix4::new_translation(&c.coords) * Matrix4::new_scaling(COG_MARKER_RADIUS_M),
            COG_RGB,
        );
    }
    for f in &o.grip_forces {
        let len = f.force_n.norm() * ARROW_M_PER_N;
        if len.is_nan() || len <= 1e-6 {
            continue;
        }
        let dir = f.force_n / f.force_n.norm();
        // Head: a cone of a fifth of the length (at most 25 mm), twice as wide as the shaft.
        let head = (0.2 * len).min(0.025);
        let shaft_end = f.at_m + dir * (len - head);
        if let Some(m) = along(&f.at_m, &shaft_end, 0.004, true) {
            push(&mut out, MeshKey::Cylinder, m, ARROW_RGB);
        }
        if let Some(m) = along(&shaft_end, &(f.at_m + dir * len), 1.0, false) {
            let widen = Matrix4::new_nonuniform_scaling(&Vector3::new(0.009, 0.009, 1.0));
            push(&mut out, MeshKey::Cone, m * widen, ARROW_RGB);
        }
    }
    out
}

/// A rotation as roll, pitch, yaw (degrees, fixed axes x, y, z, the URDF convention).
pub fn rotation_from_rpy_deg(rpy: [f64; 3]) -> Rotation3<f64> {
    Rotation3::from_euler_angles(
        rpy[0].to_radians(),
        rpy[1].to_radians(),
        rpy[2].to_radians(),
    )
}
