//! Triangle meshes for drawing: the unit primitives the renderer scales per instance (box,
//! cylinder, sphere, cone, torus) and URDF mesh files turned into flat-shaded vertices.
//!
//! Every mesh is a list of [`Vertex`]es (three per triangle, no index buffer), counter-clockwise
//! seen from outside, with outward normals.

use climb_model::mesh::TriMesh;
use std::f32::consts::TAU;

/// One vertex: position and normal in the mesh's own frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

/// Segments around a curved primitive; set by eye at 640 × 480 (a 0.4 m robot seen from 1.6 m
/// shows no facets on its capsule limbs at 32).
pub const ROUND_SEGMENTS: usize = 32;
/// Segments around a torus's tube and around its centre line. A ring is about 12 pixels wide
/// at 640 × 480, so 8 × 24 facets look round; the count matters because CPU rasterisers pay
/// per triangle (34 rings at 12 × 48 facets cost lavapipe about half of each frame).
pub const TUBE_SEGMENTS: usize = 8;
pub const RING_SEGMENTS: usize = 24;
/// Segments around the CoG path's thin tube and its joints: the path is 3 mm thick, 2–3
/// pixels at 640 × 480, where 6 facets look round; 200 path points at [`ROUND_SEGMENTS`]
/// were about 230,000 triangles a frame, several times the rest of the scene on a CPU
/// rasteriser.
pub const THIN_SEGMENTS: usize = 6;

fn v(p: [f32; 3], n: [f32; 3]) -> Vertex {
    Vertex {
        position: p,
        normal: n,
    }
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A cube of edge 1 centred on the origin.
pub fn unit_box() -> Vec<Vertex> {
    let mut out = Vec::with_capacity(36);
    // Each face: normal axis, sign; the two in-face axes chosen so the winding faces outward.
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |a: f32, b: f32| {
                let mut p = [0.0f32; 3];
                p[axis] = 0.5 * sign;
                p[u] = 0.5 * a;
                p[w] = 0.5 * b * sign;
                p
            };
            let mut n = [0.0f32; 3];
            n[axis] = sign;
            let (p00, p10, p11, p01) = (
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            );
            for p in [p00, p10, p11, p00, p11, p01] {
                out.push(v(p, n));
            }
        }
    }
    out
}

/// A cylinder of radius 1 along z from −0.5 to 0.5, with caps.
pub fn unit_cylinder() -> Vec<Vertex> {
    cylinder_with(ROUND_SEGMENTS)
}

/// [`unit_cylinder`] with `n` segments around.
pub fn cylinder_with(n: usize) -> Vec<Vertex> {
    let n = n.max(3);
    let mut out = Vec::with_capacity(n * 12);
    for k in 0..n {
        let (a0, a1) = (TAU * k as f32 / n as f32, TAU * (k + 1) as f32 / n as f32);
        let (c0, s0, c1, s1) = (a0.cos(), a0.sin(), a1.cos(), a1.sin());
        let (b0, b1, t0, t1) = ([c0, s0, -0.5], [c1, s1, -0.5], [c0, s0, 0.5], [c1, s1, 0.5]);
        let (n0, n1) = ([c0, s0, 0.0], [c1, s1, 0.0]);
        out.extend([
            v(b0, n0),
            v(b1, n1),
            v(t1, n1),
            v(b0, n0),
            v(t1, n1),
            v(t0, n0),
        ]);
        out.extend([
            v([0.0, 0.0, 0.5], [0.0, 0.0, 1.0]),
            v(t0, [0.0, 0.0, 1.0]),
            v(t1, [0.0, 0.0, 1.0]),
        ]);
        out.extend([
            v([0.0, 0.0, -0.5], [0.0, 0.0, -1.0]),
            v(b1, [0.0, 0.0, -1.0]),
            v(b0, [0.0, 0.0, -1.0]),
        ]);
    }
    out
}

/// A cone of base radius 1 at z = 0 with its apex at z = 1, with a base cap.
pub fn unit_cone() -> Vec<Vertex> {
    let n = ROUND_SEGMENTS;
    let mut out = Vec::with_capacity(n * 6);
    // The side normal of a cone of slope 1: (cos a, sin a, 1)/√2.
    let side = |a: f32| normalize([a.cos(), a.sin(), 1.0]);
    for k in 0..n {
        let (a0, a1) = (TAU * k as f32 / n as f32, TAU * (k + 1) as f32 / n as f32);
        let (p0, p1) = ([a0.cos(), a0.sin(), 0.0], [a1.cos(), a1.sin(), 0.0]);
        let am = 0.5 * (a0 + a1);
        out.extend([
            v(p0, side(a0)),
            v(p1, side(a1)),
            v([0.0, 0.0, 1.0], side(am)),
        ]);
        out.extend([
            v([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
            v(p1, [0.0, 0.0, -1.0]),
            v(p0, [0.0, 0.0, -1.0]),
        ]);
    }
    out
}

/// A UV sphere of radius 1.
pub fn unit_sphere() -> Vec<Vertex> {
    capsule(1.0, 0.0)
}

/// A UV sphere of radius 1 with `n` segments around (and `n / 2` from pole to pole).
pub fn sphere_with(n: usize) -> Vec<Vertex> {
    capsule_with(1.0, 0.0, n)
}

/// A capsule along z: hemispheres of `radius` whose centres are `length` apart (0 = sphere).
pub fn capsule(radius: f32, length: f32) -> Vec<Vertex> {
    capsule_with(radius, length, ROUND_SEGMENTS)
}

/// [`capsule`] with `n` segments around.
fn capsule_with(radius: f32, length: f32, n: usize) -> Vec<Vertex> {
    let n = n.max(4);
    let rings = n / 2;
    let half = 0.5 * length;
    // Latitude k from the south pole (0) to the north pole (rings); the southern hemisphere
    // is shifted down by half the length, the northern one up, and a cylinder band joins them.
    let point = |k: usize, j: usize, z_off: f32| {
        let lat = std::f32::consts::PI * (k as f32 / rings as f32) - std::f32::consts::FRAC_PI_2;
        let lon = TAU * j as f32 / n as f32;
        let nrm = [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()];
        (
            [radius * nrm[0], radius * nrm[1], radius * nrm[2] + z_off],
            nrm,
        )
    };
    let mut out = Vec::new();
    for k in 0..rings {
        let z_off = if 2 * k < rings { -half } else { half };
        for j in 0..n {
            let (a, na) = point(k, j, z_off);
            let (b, nb) = point(k, j + 1, z_off);
            let (c, nc) = point(k + 1, j + 1, z_off);
            let (d, nd) = point(k + 1, j, z_off);
            out.extend([v(a, na), v(b, nb), v(c, nc), v(a, na), v(c, nc), v(d, nd)]);
        }
    }
    if length > 0.0 {
        for j in 0..n {
            let (a0, a1) = (TAU * j as f32 / n as f32, TAU * (j + 1) as f32 / n as f32);
            let (n0, n1) = ([a0.cos(), a0.sin(), 0.0], [a1.cos(), a1.sin(), 0.0]);
            let p = |nn: [f32; 3], z: f32| [radius * nn[0], radius * nn[1], z];
            out.extend([
                v(p(n0, -half), n0),
                v(p(n1, -half), n1),
                v(p(n1, half), n1),
                v(p(n0, -half), n0),
                v(p(n1, half), n1),
                v(p(n0, half), n0),
            ]);
        }
    }
    out
}

/// A torus around the z axis: centre-line radius `major`, tube radius `minor`.
pub fn torus(major: f32, minor: f32) -> Vec<Vertex> {
    let (n, m) = (RING_SEGMENTS, TUBE_SEGMENTS);
    let point = |i: usize, j: usize| {
        let (u, w) = (TAU * i as f32 / n as f32, TAU * j as f32 / m as f32);
        let nrm = [w.cos() * u.cos(), w.cos() * u.sin(), w.sin()];
        let r = major + minor * w.cos();
        ([r * u.cos(), r * u.sin(), minor * w.sin()], nrm)
    };
    let mut out = Vec::with_capacity(n * m * 6);
    for i in 0..n {
        for j in 0..m {
            let (a, na) = point(i, j);
            let (b, nb) = point(i + 1, j);
            let (c, nc) = point(i + 1, j + 1);
            let (d, nd) = point(i, j + 1);
            out.extend([v(a, na), v(b, nb), v(c, nc), v(a, na), v(c, nc), v(d, nd)]);
        }
    }
    out
}

/// `mesh` as its distinct vertices and, three per triangle, their indices: a rasteriser
/// then shades a vertex that several triangles share once (Mesa's CPU rasterisers run the
/// vertex shader per vertex fetched; a ring's 1,152 become 225).
pub fn indexed(mesh: &[Vertex]) -> (Vec<Vertex>, Vec<u32>) {
    let mut seen = std::collections::HashMap::with_capacity(mesh.len());
    let mut vertices = Vec::new();
    let indices = mesh
        .iter()
        .map(|v| {
            let key: [u32; 6] = bytemuck::cast(*v);
            *seen.entry(key).or_insert_with(|| {
                vertices.push(*v);
                (vertices.len() - 1) as u32
            })
        })
        .collect();
    (vertices, indices)
}

/// The bounding box of `mesh` (lowest and highest corner); zeros for no vertices.
pub fn bounds(mesh: &[Vertex]) -> ([f32; 3], [f32; 3]) {
    let Some(first) = mesh.first() else {
        return ([0.0; 3], [0.0; 3]);
    };
    mesh.iter()
        .fold((first.position, first.position), |(lo, hi), v| {
            let p = v.position;
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        })
}

/// A file mesh as flat-shaded vertices (each triangle's normal from its winding).
pub fn from_trimesh(mesh: &TriMesh) -> Vec<Vertex> {
    let mut out = Vec::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        let p = t.map(|i| {
            let q = mesh.vertices[i as usize];
            [q.x, q.y, q.z]
        });
        let n = normalize(cross(sub(p[1], p[0]), sub(p[2], p[0])));
        out.extend([v(p[0], n), v(p[1], n), v(p[2], n)]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume by the divergence theorem: positive when every triangle winds outward.
    fn volume(m: &[Vertex]) -> f32 {
        m.chunks(3)
            .map(|t| {
                let (a, b, c) = (t[0].position, t[1].position, t[2].position);
                let cr = cross(b, c);
                (a[0] * cr[0] + a[1] * cr[1] + a[2] * cr[2]) / 6.0
            })
            .sum()
    }

    // Tessellated volumes fall short of the exact ones: an inscribed n-gon has the fraction
    // n·sin(2π/n)/(2π) of the circle's area, 0.994 at n = 32 (2 % bounds it) and 0.90 for the
    // torus tube's 8 (with its 24 around, 12 % bounds it).
    const FACET_VOLUME_REL: f32 = 0.02;
    const TUBE_VOLUME_REL: f32 = 0.12;

    #[test]
    fn indexed_meshes_draw_the_same_triangles_from_fewer_vertices() {
        for mesh in [unit_box(), torus(2.0, 0.5), sphere_with(THIN_SEGMENTS)] {
            let (vertices, indices) = indexed(&mesh);
            assert_eq!(indices.len(), mesh.len());
            assert!(vertices.len() < mesh.len());
            for (v, i) in mesh.iter().zip(&indices) {
                assert_eq!(*v, vertices[*i as usize]);
            }
        }
    }

    #[test]
    fn primitives_wind_outward_with_their_exact_volumes() {
        let pi = std::f32::consts::PI;
        let cases: [(&str, Vec<Vertex>, f32); 5] = [
            ("box", unit_box(), 1.0),
            ("cylinder", unit_cylinder(), pi),
            ("sphere", unit_sphere(), 4.0 / 3.0 * pi),
            (
                "capsule",
                capsule(0.5, 2.0),
                pi * 0.25 * 2.0 + 4.0 / 3.0 * pi * 0.125,
            ),
            ("torus", torus(2.0, 0.5), 2.0 * pi * pi * 2.0 * 0.25),
        ];
        for (name, mesh, exact) in cases {
            let got = volume(&mesh);
            let tol = if name == "torus" {
                TUBE_VOLUME_REL
            } else {
                FACET_VOLUME_REL
            };
            assert!(
                got > 0.0 && (got - exact).abs() <= tol * exact,
                "{name}: volume {got}, exact {exact}"
            );
        }
        let cone = volume(&unit_cone());
        assert!(
            (cone - pi / 3.0).abs() <= FACET_VOLUME_REL * pi / 3.0,
            "cone volume {cone}"
        );
    }
}
