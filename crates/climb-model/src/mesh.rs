//! Triangle meshes: reading STL (binary and ASCII), Wavefront OBJ and COLLADA, writing binary STL.

use nalgebra::Point3;
use std::path::Path;

use crate::error::ModelError;

/// An indexed triangle mesh, metres in the mesh's own frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<Point3<f32>>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Read an `.stl`, `.obj` or `.dae` file (chosen by extension, case-insensitive).
    pub fn read(path: &Path) -> Result<TriMesh, ModelError> {
        let err = |message: String| ModelError::Mesh {
            path: path.to_path_buf(),
            message,
        };
        let env = "CLIMB_LIMIT_MESH_FILE_BYTES";
        let limit = crate::error::limit_value(env, crate::error::MESH_FILE_MAX_BYTES);
        let bytes = crate::error::read_capped(path, "the mesh", limit, env).map_err(err)?;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let mesh = match ext.as_str() {
            "stl" => parse_stl(&bytes).map_err(err)?,
            "obj" => parse_obj(&String::from_utf8_lossy(&bytes)).map_err(err)?,
            "dae" => crate::collada::parse_dae(&String::from_utf8_lossy(&bytes)).map_err(err)?,
            other => {
                return Err(err(format!(
                    "unsupported mesh format `.{other}` (STL, OBJ and COLLADA are read)"
                )));
            }
        };
        if let Some(v) = mesh
            .vertices
            .iter()
            .find(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(err(format!("vertex {v:?} is not finite")));
        }
        Ok(mesh)
    }

    /// Binary STL bytes of this mesh (normals computed from the winding).
    pub fn to_stl_bytes(&self) -> Vec<u8> {
        let mut out = vec![0u8; 80];
        let header = b"climb-model binary STL";
        out[..header.len()].copy_from_slice(header);
        out.extend_from_slice(&(self.triangles.len() as u32).to_le_bytes());
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            let n = (b - a).cross(&(c - a));
            let n = if n.norm() > 0.0 { n.normalize() } else { n };
            for v in [n.x, n.y, n.z, a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z] {
                out.extend_from_slice(&v.to_le_bytes());
            }
            out.extend_from_slice(&[0, 0]);
        }
        out
    }
}

fn parse_stl(bytes: &[u8]) -> Result<TriMesh, String> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * n {
            let mut m = TriMesh::default();
            for i in 0..n {
                let base = 84 + 50 * i + 12;
                let f = |k: usize| {
                    let o = base + 4 * k;
                    f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]])
                };
                let start = m.vertices.len() as u32;
                for v in 0..3 {
                    m.vertices
                        .push(Point3::new(f(3 * v), f(3 * v + 1), f(3 * v + 2)));
                }
                m.triangles.push([start, start + 1, start + 2]);
            }
            return Ok(m);
        }
    }
    let text = std::str::from_utf8(bytes)
        .map_err(|_| "neither a binary STL of consistent size nor ASCII STL".to_string())?;
    if !text.trim_start().starts_with("solid") {
        return Err("neither a binary STL of consistent size nor ASCII STL".into());
    }
    let mut m = TriMesh::default();
    let mut face = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        if it.next() == Some("vertex") {
            let c: Result<Vec<f32>, _> = it.map(str::parse::<f32>).collect();
            let c = c.map_err(|e| format!("line {}: {e}", ln + 1))?;
            if c.len() != 3 {
                return Err(format!("line {}: a vertex needs 3 coordinates", ln + 1));
            }
            face.push(m.vertices.len() as u32);
            m.vertices.push(Point3::new(c[0], c[1], c[2]));
            if face.len() == 3 {
                m.triangles.push([face[0], face[1], face[2]]);
                face.clear();
            }
        }
    }
    Ok(m)
}

fn parse_obj(text: &str) -> Result<TriMesh, String> {
    let mut m = TriMesh::default();
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Result<Vec<f32>, _> = it.take(3).map(str::parse::<f32>).collect();
                let c = c.map_err(|e| format!("line {}: {e}", ln + 1))?;
                if c.len() != 3 {
                    return Err(format!("line {}: a vertex needs 3 coordinates", ln + 1));
                }
                m.vertices.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| format!("line {}: bad face index `{tok}`", ln + 1))?;
                    let n = m.vertices.len() as i64;
                    let i = if i < 0 { n + i } else { i - 1 };
                    if i < 0 || i >= n {
                        return Err(format!("line {}: face index `{tok}` out of range", ln + 1));
                    }
                    idx.push(i as u32);
                }
                for k in 1..idx.len().saturating_sub(1) {
                    m.triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(m)
}

/// Append a box (centre, full size, m) to a mesh, outward-wound.
pub fn push_box(center: [f64; 3], size: [f64; 3], mesh: &mut TriMesh) {
    let base = mesh.vertices.len() as u32;
    for i in 0..8u32 {
        let s = |bit: u32, k: usize| if i & bit != 0 { 0.5 } else { -0.5 } * size[k] + center[k];
        mesh.vertices
            .push(Point3::new(s(1, 0) as f32, s(2, 1) as f32, s(4, 2) as f32));
    }
    // Vertex index bits: 1 = +x, 2 = +y, 4 = +z.
    const QUADS: [[u32; 4]; 6] = [
        [0, 2, 6, 4],
        [1, 5, 7, 3],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 6, 7, 5],
    ];
    for [a, b, c, d] in QUADS {
        mesh.triangles.push([base + a, base + b, base + c]);
        mesh.triangles.push([base + a, base + c, base + d]);
    }
}
