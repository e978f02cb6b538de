//! Wavefront OBJ through `tobj`: polygons triangulated, `vn` normals used when present
//! (`single_index` merges each position/normal pair into one vertex), all models merged.
//! Materials are ignored.

use super::MeshBuilder;
use crate::error::{read_bytes, AssetError};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use std::path::Path;

pub(crate) fn load(path: &Path) -> Result<Mesh, AssetError> {
    let file = path.display().to_string();
    let bytes = read_bytes(path)?;
    // Every face index against the v / vt / vn lines before it, before tobj sees them: tobj
    // 4.0.5 computes `vt * 2 + 1` and `vn * 3 + 2` unchecked, which overflows (a panic with
    // overflow checks, a wrong bounds check without) on an index near 2^63. Found by the
    // `mesh_obj` fuzz target (fuzz/regressions/mesh_obj/).
    if let Some(reason) = find_bad_face(&bytes) {
        return Err(AssetError::parse(&file, reason));
    }
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ignore_points: true, ignore_lines: true };
    // Materials are not needed: answer every mtllib with an empty set
    let (models, _materials) = tobj::load_obj_buf(&mut bytes.as_slice(), &options, |_| Ok(Default::default()))
        .map_err(|e| AssetError::parse(&file, format!("not a valid OBJ file: {e}")))?;
    let mut builder = MeshBuilder::default();
    for model in models {
        let m = model.mesh;
        let positions: Vec<Vec3> = m.positions.chunks_exact(3).map(Vec3::from_slice).collect();
        let normals = (!m.normals.is_empty()).then(|| m.normals.chunks_exact(3).map(Vec3::from_slice).collect());
        let triangles = m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        builder.add(&file, &format!("object {:?}: ", model.name), positions, normals, triangles)?;
    }
    builder.finish(&file)
}

/// Says which face refers to a position, texture coordinate or normal that does not exist
/// (yet: OBJ indices count the `v` / `vt` / `vn` lines above the face, negative ones backwards).
fn find_bad_face(bytes: &[u8]) -> Option<String> {
    let mut counts = [0i64; 3];
    const KINDS: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    for (n, line) in String::from_utf8_lossy(bytes).lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => counts[0] += 1,
            Some("vt") => counts[1] += 1,
            Some("vn") => counts[2] += 1,
            Some("f") => {
                for word in words {
                    for (k, part) in word.split('/').take(3).enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        // Not a number: tobj reports it
                        let Ok(i) = part.parse::<i64>() else { continue };
                        let resolved = if i < 0 { counts[k].saturating_add(i).saturating_add(1) } else { i };
                        if resolved < 1 || resolved > counts[k] {
                            let plural = if KINDS[k] == "vertex" { "vertices".to_string() } else { format!("{}s", KINDS[k]) };
                            return Some(format!("line {}: face refers to {} {i}, but there are only {} {plural} so far", n + 1, KINDS[k], counts[k]));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}
