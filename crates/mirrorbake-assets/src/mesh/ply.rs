//! Stanford PLY (ASCII and binary, either endianness) through `ply-rs-bw`: `vertex` elements with
//! `x, y, z` (any numeric type) and optionally `nx, ny, nz`; `face` elements with a
//! `vertex_indices` (or `vertex_index`) list, fan-triangulated.

use super::fan;
use crate::error::{read_bytes, AssetError};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};
use std::path::Path;

pub(crate) fn load(path: &Path) -> Result<Mesh, AssetError> {
    let file = path.display().to_string();
    let bytes = read_bytes(path)?;
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut bytes.as_slice())
        .map_err(|e| AssetError::parse(&file, format!("not a valid PLY file: {e}")))?;

    // Vertices: x, y, z and optional nx, ny, nz
    let vertices = ply.payload.get("vertex").ok_or_else(|| AssetError::parse(&file, "no \"vertex\" element"))?;
    let scalar = |v: &DefaultElement, index: usize, key: &str| -> Result<Option<f32>, AssetError> {
        match v.get(key) {
            None => Ok(None),
            Some(p) => p
                .to_f32_lossy()
                .map(Some)
                .ok_or_else(|| AssetError::parse(&file, format!("vertex {index}: property {key} is a list, not a number"))),
        }
    };
    let mut positions = Vec::with_capacity(vertices.len());
    let mut normals = Vec::with_capacity(vertices.len());
    let mut has_normals = true;
    for (index, v) in vertices.iter().enumerate() {
        let mut p = [0.0f32; 3];
        for (c, key) in ["x", "y", "z"].iter().enumerate() {
            p[c] = scalar(v, index, key)?
                .ok_or_else(|| AssetError::parse(&file, format!("vertex {index} has no property {key}")))?;
        }
        positions.push(Vec3::from_array(p));
        match (scalar(v, index, "nx")?, scalar(v, index, "ny")?, scalar(v, index, "nz")?) {
            (Some(x), Some(y), Some(z)) => normals.push(Vec3::new(x, y, z)),
            _ => has_normals = false,
        }
    }

    // Faces: index lists, checked against the vertex count, fan-triangulated
    let faces = ply.payload.get("face").map(Vec::as_slice).unwrap_or(&[]);
    let mut triangles = Vec::with_capacity(faces.len());
    for (f, face) in faces.iter().enumerate() {
        let list = face
            .get("vertex_indices")
            .or_else(|| face.get("vertex_index"))
            .ok_or_else(|| AssetError::parse(&file, format!("face {f} has no vertex_indices list")))?;
        let indices = index_list(list).ok_or_else(|| AssetError::parse(&file, format!("face {f}: vertex_indices is not an integer list")))?;
        let mut polygon = Vec::with_capacity(indices.len());
        for i in indices {
            if i < 0 || i as usize >= positions.len() {
                return Err(AssetError::parse(
                    &file,
                    format!("face {f} refers to vertex {i}, but there are only {} vertices", positions.len()),
                ));
            }
            polygon.push(i as u32);
        }
        fan(&polygon, &mut triangles);
    }
    let normals = (has_normals && !positions.is_empty()).then_some(normals);
    Ok(Mesh::new(file, positions, normals, triangles)?)
}

/// Any integer list property as i64 (floats are refused).
fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        _ => return None,
    })
}
