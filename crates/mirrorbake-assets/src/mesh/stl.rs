//! STL (ASCII and binary) through `stl_io`. STL stores unshared triangles with facet normals
//! only, so identical positions (exact bit match) are welded and smooth area-weighted vertex
//! normals are computed. A triangle whose winding disagrees with a non-zero facet normal is
//! flipped, so the facet normal decides which side is outside.

use crate::error::{read_bytes, AssetError};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use std::path::Path;

pub(crate) fn load(path: &Path) -> Result<Mesh, AssetError> {
    let file = path.display().to_string();
    let bytes = read_bytes(path)?;
    // read_stl welds vertices whose coordinates have identical bits
    let stl = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
        .map_err(|e| AssetError::parse(&file, format!("not a valid STL file: {e}")))?;
    let positions: Vec<Vec3> = stl.vertices.iter().map(|v| Vec3::from_array(v.0)).collect();
    let mut triangles = Vec::with_capacity(stl.faces.len());
    for (f, face) in stl.faces.iter().enumerate() {
        let [a, b, c] = face.vertices;
        if [a, b, c].iter().any(|&i| i >= positions.len()) {
            return Err(AssetError::parse(&file, format!("facet {f} refers to a vertex that does not exist")));
        }
        let facet = Vec3::from_array(face.normal.0);
        let winding = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        let tri = [a as u32, b as u32, c as u32];
        triangles.push(if facet.is_finite() && winding.dot(facet) < 0.0 { [tri[0], tri[2], tri[1]] } else { tri });
    }
    Ok(Mesh::new(file, positions, None, triangles)?)
}
