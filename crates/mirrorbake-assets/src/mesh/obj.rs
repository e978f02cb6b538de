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
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ignore_points: true, ignore_lines: true };
    // Materials are not needed: answer every mtllib with an empty set
    let (models, _materials) = tobj::load_obj_buf(&mut bytes.as_slice(), &options, |_| Ok(Default::default()))
        .map_err(|e| match e {
            tobj::LoadError::FaceVertexOutOfBounds => match find_bad_face(&bytes) {
                Some(reason) => AssetError::parse(&file, reason),
                None => AssetError::parse(&file, format!("not a valid OBJ file: {e}")),
            },
            e => AssetError::parse(&file, format!("not a valid OBJ file: {e}")),
        })?;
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

/// Says which face refers to a vertex that does not exist (tobj only says that one does).
fn find_bad_face(bytes: &[u8]) -> Option<String> {
    let mut vertices: i64 = 0;
    for (n, line) in String::from_utf8_lossy(bytes).lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => vertices += 1,
            Some("f") => {
                for word in words {
                    let i: i64 = word.split('/').next()?.parse().ok()?;
                    let resolved = if i < 0 { vertices + i + 1 } else { i };
                    if resolved < 1 || resolved > vertices {
                        return Some(format!(
                            "line {}: face refers to vertex {i}, but there are only {vertices} vertices so far",
                            n + 1
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    None
}
