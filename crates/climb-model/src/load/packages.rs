//! Where the files that mesh URIs name are looked for.

use std::path::{Path, PathBuf};

use crate::error::read_capped;

/// Where a mesh URI may live, most likely first.
///
/// `package://NAME/rest` is looked for under: an ancestor folder of the URDF named NAME or
/// holding a `package.xml` that declares NAME; then each extra root (the root itself when it is
/// that package, or `root/NAME`, or a direct child declaring NAME). `file://` and plain paths
/// are taken relative to the URDF's folder.
pub fn mesh_candidates(uri: &str, urdf_path: &Path, roots: &[PathBuf]) -> Vec<PathBuf> {
    let urdf_dir = urdf_path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    if let Some(rest) = uri.strip_prefix("package://") {
        // Some exporters write `package:///name/...`.
        let rest = rest.trim_start_matches('/');
        let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
        let mut out = Vec::new();
        let abs_dir = std::fs::canonicalize(&urdf_dir).unwrap_or(urdf_dir.clone());
        for anc in abs_dir.ancestors() {
            if package_name(anc).as_deref() == Some(pkg)
                || anc.file_name().map(|n| n == pkg).unwrap_or(false)
            {
                out.push(anc.join(rel));
            }
            // A package folder beside the URDF or one of its ancestors (the xarm layout:
            // `<dir>/xarm_description/...` next to `<dir>/xarm.urdf`).
            let beside = anc.join(pkg);
            if beside.is_dir() {
                out.push(beside.join(rel));
            }
        }
        for root in roots {
            if package_name(root).as_deref() == Some(pkg)
                || root.file_name().map(|n| n == pkg).unwrap_or(false)
            {
                out.push(root.join(rel));
            }
            out.push(root.join(pkg).join(rel));
            if let Ok(rd) = std::fs::read_dir(root) {
                let mut kids: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
                kids.sort();
                for k in kids {
                    if package_name(&k).as_deref() == Some(pkg) {
                        out.push(k.join(rel));
                    }
                }
            }
        }
        // Last resort: the URDF's folder and its parent, as many exported description packages
        // expect; and `package://meshes/x.stl` read as a bare path from the URDF's folder
        // (ROS tools do so when no package is named so).
        out.push(urdf_dir.join(rel));
        out.push(urdf_dir.join(pkg).join(rel));
        if let Some(up) = urdf_dir.parent() {
            out.push(up.join(rel));
        }
        out.dedup();
        out
    } else {
        let p = uri.strip_prefix("file://").unwrap_or(uri);
        let p = Path::new(p);
        if p.is_absolute() {
            vec![p.to_path_buf()]
        } else {
            vec![urdf_dir.join(p)]
        }
    }
}

/// The `<name>` declared by `dir/package.xml`, if there is one.
fn package_name(dir: &Path) -> Option<String> {
    let bytes = read_capped(&dir.join("package.xml"), "package.xml", 1 << 20, "").ok()?;
    let text = String::from_utf8(bytes).ok()?;
    let start = text.find("<name>")? + "<name>".len();
    let end = text[start..].find("</name>")? + start;
    Some(text[start..end].trim().to_string())
}
