//! A small COLLADA (`.dae`) reader: triangle geometry placed by the visual scene's node
//! transforms, in metres (`<unit meter>`), converted to Z up (`<up_axis>`). Materials,
//! textures, skinning and animation are ignored. Many third-party URDFs ship DAE meshes.

use nalgebra::{Matrix4, Point3, Rotation3, Unit, Vector3};
use std::collections::HashMap;
use xml::{Element, Xml};

use crate::mesh::TriMesh;

fn kids<'a>(e: &'a Element, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
    e.children.iter().filter_map(move |c| match c {
        Xml::ElementNode(k) if k.name == name => Some(k),
        _ => None,
    })
}

fn kid<'a>(e: &'a Element, name: &str) -> Option<&'a Element> {
    e.children.iter().find_map(|c| match c {
        Xml::ElementNode(k) if k.name == name => Some(k),
        _ => None,
    })
}

fn attr<'a>(e: &'a Element, name: &str) -> Option<&'a str> {
    e.attributes
        .iter()
        .find(|((n, _), _)| n == name)
        .map(|(_, v)| v.as_str())
}

fn numbers<T: std::str::FromStr>(e: &Element, what: &str) -> Result<Vec<T>, String> {
    e.content_str()
        .split_whitespace()
        .map(|t| {
            t.parse::<T>()
                .map_err(|_| format!("bad number `{t}` in <{what}>"))
        })
        .collect()
}

/// Each `<source>` of a mesh with a `<float_array>`, by id: its numbers and their stride.
fn float_sources(mesh: &Element) -> Result<HashMap<String, (Vec<f64>, usize)>, String> {
    let mut sources: HashMap<String, (Vec<f64>, usize)> = HashMap::new();
    for s in kids(mesh, "source") {
        let Some(arr) = kid(s, "float_array") else {
            continue;
        };
        let stride = kid(s, "technique_common")
            .and_then(|t| kid(t, "accessor"))
            .and_then(|a| attr(a, "stride"))
            .and_then(|v| v.parse().ok())
            .unwrap_or(3);
        sources.insert(
            attr(s, "id").unwrap_or("").to_string(),
            (numbers(arr, "float_array")?, stride),
        );
    }
    Ok(sources)
}

/// The position source of each `<vertices>` by id:
/// `<vertices id=…><input semantic="POSITION" source="#…"/></vertices>`.
fn position_sources(mesh: &Element) -> HashMap<String, String> {
    let mut vertices: HashMap<String, String> = HashMap::new();
    for v in kids(mesh, "vertices") {
        for i in kids(v, "input") {
            if attr(i, "semantic") == Some("POSITION") {
                vertices.insert(
                    attr(v, "id").unwrap_or("").to_string(),
                    attr(i, "source")
                        .unwrap_or("")
                        .trim_start_matches('#')
                        .to_string(),
                );
            }
        }
    }
    vertices
}

/// Positions of every `<geometry>` by id, as triangles of points in the geometry's frame.
fn geometry_triangles(geom: &Element) -> Result<Vec<[Point3<f64>; 3]>, String> {
    let Some(mesh) = kid(geom, "mesh") else {
        return Ok(Vec::new());
    };
    let sources = float_sources(mesh)?;
    let vertices = position_sources(mesh);
    let mut out = Vec::new();
    for prim in mesh.children.iter().filter_map(|c| match c {
        Xml::ElementNode(k)
            if matches!(
                k.name.as_str(),
                "triangles" | "polylist" | "polygons" | "trifans" | "tristrips"
            ) =>
        {
            Some(k)
        }
        _ => None,
    }) {
        let inputs: Vec<&Element> = kids(prim, "input").collect();
        let stride = inputs
            .iter()
            .filter_map(|i| attr(i, "offset").and_then(|o| o.parse::<usize>().ok()))
            .max()
            .map(|m| m + 1)
            .unwrap_or(1);
        let Some(vin) = inputs
            .iter()
            .find(|i| attr(i, "semantic") == Some("VERTEX"))
        else {
            continue;
        };
        let offset: usize = attr(vin, "offset")
            .and_then(|o| o.parse().ok())
            .unwrap_or(0);
        let src_ref = attr(vin, "source").unwrap_or("").trim_start_matches('#');
        let pos_id = vertices.get(src_ref).map(String::as_str).unwrap_or(src_ref);
        let (pos, pstride) = sources
            .get(pos_id)
            .ok_or_else(|| format!("position source `{pos_id}` not found"))?;
        let point = |k: usize| -> Result<Point3<f64>, String> {
            let b = k * pstride;
            if b + 2 >= pos.len() {
                return Err(format!("vertex index {k} out of range"));
            }
            Ok(Point3::new(pos[b], pos[b + 1], pos[b + 2]))
        };
        // Each <p> is one polygon (polygons, trifans, tristrips) or all of them (triangles, polylist).
        let vcount: Option<Vec<usize>> = kid(prim, "vcount")
            .map(|v| numbers(v, "vcount"))
            .transpose()?;
        for p in kids(prim, "p") {
            let idx: Vec<usize> = numbers(p, "p")?;
            let verts: Vec<usize> = idx
                .chunks(stride)
                .filter_map(|c| c.get(offset).copied())
                .collect();
            let mut polys: Vec<&[usize]> = Vec::new();
            match (prim.name.as_str(), &vcount) {
                ("triangles", _) => polys.extend(verts.chunks_exact(3)),
                ("polylist", Some(counts)) => {
                    let mut at = 0;
                    for &c in counts {
                        if at + c <= verts.len() {
                            polys.push(&verts[at..at + c]);
                        }
                        at += c;
                    }
                }
                _ => polys.push(&verts),
            }
            for poly in polys {
                if prim.name == "tristrips" {
                    for w in poly.windows(3) {
                        out.push([point(w[0])?, point(w[1])?, point(w[2])?]);
                    }
                } else {
                    for k in 1..poly.len().saturating_sub(1) {
                        out.push([point(poly[0])?, point(poly[k])?, point(poly[k + 1])?]);
                    }
                }
            }
        }
    }
    Ok(out)
}

/// The local transform of a `<node>` from its transform children, in document order.
fn node_transform(node: &Element) -> Result<Matrix4<f64>, String> {
    let mut m = Matrix4::identity();
    for c in &node.children {
        let Xml::ElementNode(t) = c else { continue };
        let v: Vec<f64> = match t.name.as_str() {
            "matrix" | "translate" | "rotate" | "scale" => numbers(t, &t.name)?,
            _ => continue,
        };
        let step = match (t.name.as_str(), v.len()) {
            ("matrix", 16) => Matrix4::from_row_slice(&v),
            ("translate", 3) => Matrix4::new_translation(&Vector3::new(v[0], v[1], v[2])),
            ("scale", 3) => Matrix4::new_nonuniform_scaling(&Vector3::new(v[0], v[1], v[2])),
            ("rotate", 4) => match Unit::try_new(Vector3::new(v[0], v[1], v[2]), 1e-12) {
                Some(axis) => Rotation3::from_axis_angle(&axis, v[3].to_radians()).to_homogeneous(),
                None => Matrix4::identity(),
            },
            (name, n) => return Err(format!("<{name}> has {n} numbers")),
        };
        m *= step;
    }
    Ok(m)
}

fn walk(
    node: &Element,
    parent: &Matrix4<f64>,
    geoms: &HashMap<String, Vec<[Point3<f64>; 3]>>,
    out: &mut Vec<[Point3<f64>; 3]>,
) -> Result<(), String> {
    let m = parent * node_transform(node)?;
    let env = "CLIMB_LIMIT_MESH_TRIANGLES";
    let max = crate::error::limit_value(env, crate::error::MESH_MAX_TRIANGLES);
    for ig in kids(node, "instance_geometry") {
        let id = attr(ig, "url").unwrap_or("").trim_start_matches('#');
        if let Some(tris) = geoms.get(id) {
            if (out.len() + tris.len()) as u64 > max {
                return Err(format!(
                    "the scene's nodes expand to more than {max} triangles (raise the limit with {env})"
                ));
            }
            for t in tris {
                out.push(t.map(|p| m.transform_point(&p)));
            }
        }
    }
    for child in kids(node, "node") {
        walk(child, &m, geoms, out)?;
    }
    Ok(())
}

/// Parse COLLADA text into a triangle mesh (metres, Z up).
pub fn parse_dae(text: &str) -> Result<TriMesh, String> {
    // RustyXML builds (and drops) its tree recursively: refuse deep nesting first.
    let max = crate::error::COLLADA_MAX_DEPTH;
    if let Err((line, column)) = crate::error::check_xml_depth(text, max) {
        return Err(format!(
            "line {line}, column {column}: elements nest more than {max} deep"
        ));
    }
    let root: Element = text.parse().map_err(|e| format!("not valid XML: {e:?}"))?;
    let asset = kid(&root, "asset");
    let meter = asset
        .and_then(|a| kid(a, "unit"))
        .and_then(|u| attr(u, "meter"))
        .and_then(|m| m.parse::<f64>().ok())
        .unwrap_or(1.0);
    let up = asset
        .and_then(|a| kid(a, "up_axis"))
        .map(|u| u.content_str().trim().to_string())
        .unwrap_or_else(|| "Y_UP".into());
    let mut geoms = HashMap::new();
    for lib in kids(&root, "library_geometries") {
        for g in kids(lib, "geometry") {
            geoms.insert(
                attr(g, "id").unwrap_or("").to_string(),
                geometry_triangles(g)?,
            );
        }
    }
    let mut tris = Vec::new();
    let scenes: Vec<&Element> = kids(&root, "library_visual_scenes")
        .flat_map(|l| kids(l, "visual_scene"))
        .collect();
    if scenes.is_empty() {
        tris.extend(geoms.values().flatten().copied());
    } else {
        for s in scenes {
            for n in kids(s, "node") {
                walk(n, &Matrix4::identity(), &geoms, &mut tris)?;
            }
        }
    }
    let to_z_up = |p: Point3<f64>| -> Point3<f32> {
        let p = p * meter;
        let q = match up.as_str() {
            "Y_UP" => Point3::new(p.x, -p.z, p.y),
            "X_UP" => Point3::new(-p.y, p.x, p.z),
            _ => p,
        };
        Point3::new(q.x as f32, q.y as f32, q.z as f32)
    };
    let mut m = TriMesh::default();
    for t in tris {
        let base = m.vertices.len() as u32;
        for p in t {
            m.vertices.push(to_z_up(p));
        }
        m.triangles.push([base, base + 1, base + 2]);
    }
    Ok(m)
}
