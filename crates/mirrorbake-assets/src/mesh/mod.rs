//! Mesh input: [`load_mesh`] reads OBJ, PLY (ASCII and binary), STL (ASCII and binary) and
//! glTF/GLB by extension, or returns a built-in mesh by name. Every format ends in
//! [`Mesh::new`], which validates the geometry; files without normals get smooth area-weighted
//! ones (SPEC "Conventions").

mod gltf;
pub(crate) use gltf::{check_primitive, parse as parse_gltf};
mod obj;
mod ply;
mod stl;

use crate::builtin::{builtin_mesh, BUILTIN_MESHES};
use crate::error::{extension, AssetError};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::{area_weighted_normals, Mesh};
use std::path::Path;

/// The file extensions [`load_mesh`] understands (matched case-insensitively).
pub const MESH_EXTENSIONS: &[&str] = &["obj", "ply", "stl", "gltf", "glb"];

/// Loads a mesh from `spec`: a built-in name (see [`BUILTIN_MESHES`]) or a file path whose
/// extension picks the format: `.obj`, `.ply`, `.stl`, `.gltf`, `.glb` (any case). Built-in names
/// win over files of the same name; write `./teapot` to mean a file.
///
/// All objects, models or primitives in a file are merged into one mesh; polygons are
/// triangulated. A file's vertex normals are used where it has them; otherwise smooth
/// area-weighted normals are computed.
///
/// # Errors
/// An [`AssetError`] naming the file: it cannot be read, its extension is unknown, it is
/// malformed, or the geometry is invalid (non-finite coordinates, indices out of range, no
/// triangles).
pub fn load_mesh(spec: &str) -> Result<Mesh, AssetError> {
    if let Some(mesh) = builtin_mesh(spec) {
        return Ok(mesh);
    }
    // `teapot:SEGMENTS`: Newell's patches at any tessellation, for big test meshes (32 · S²
    // vertices: 200 gives 1.28 M)
    if let Some(n) = spec.strip_prefix("teapot:") {
        use crate::builtin::teapot::{teapot_with_segments, MAX_TEAPOT_SEGMENTS};
        let bad = || AssetError::Parse { file: spec.to_string(), reason: format!("teapot:SEGMENTS takes a whole number of segments per patch edge in 2..={MAX_TEAPOT_SEGMENTS} (20 is the paper's teapot)") };
        let segments: usize = n.trim().parse().map_err(|_| bad())?;
        if !(2..=MAX_TEAPOT_SEGMENTS).contains(&segments) {
            return Err(bad());
        }
        return Ok(teapot_with_segments(segments));
    }
    let path = Path::new(spec);
    let ext = extension(path);
    if ext.is_empty() && !path.exists() {
        return Err(AssetError::NotFound { name: spec.to_string(), known: BUILTIN_MESHES.join(", ") });
    }
    let mesh = match ext.as_str() {
        "obj" => obj::load(path),
        "ply" => ply::load(path),
        "stl" => stl::load(path),
        "gltf" | "glb" => gltf::load(path),
        _ => Err(AssetError::UnknownFormat {
            file: spec.to_string(),
            extension: ext,
            expected: ".obj, .ply, .stl, .gltf, .glb",
        }),
    }?;
    // The readers allocate only for data the file holds; the limits cap what it may hold
    mirrorbake_core::limits::check_mesh(mesh.vertex_count() as u64, mesh.triangle_count() as u64).map_err(|r| AssetError::parse(spec, r))?;
    Ok(mesh)
}

/// Collects the parts of a file (OBJ models, glTF primitives) into one mesh. Parts without
/// normals get area-weighted ones of their own when another part has file normals, so the file's
/// normals are kept wherever it has them.
#[derive(Default)]
pub(crate) struct MeshBuilder {
    parts: Vec<Part>,
}

/// One part: positions, its own normals if the file has them, triangles indexing `positions`.
type Part = (Vec<Vec3>, Option<Vec<Vec3>>, Vec<[u32; 3]>);

impl MeshBuilder {
    /// Adds a part whose triangle indices refer to its own `positions`.
    ///
    /// # Errors
    /// If an index is out of range or the normal count does not match (`what` names the part).
    pub(crate) fn add(
        &mut self,
        file: &str,
        what: &str,
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<(), AssetError> {
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(AssetError::parse(
                    file,
                    format!("{what}triangle {t} refers to vertex {i}, but there are only {} vertices", positions.len()),
                ));
            }
        }
        // A part whose normal count disagrees with its positions gets computed normals
        let normals = normals.filter(|n| n.len() == positions.len());
        self.parts.push((positions, normals, triangles));
        Ok(())
    }

    pub(crate) fn finish(self, file: &str) -> Result<Mesh, AssetError> {
        let any_normals = self.parts.iter().any(|p| p.1.is_some());
        let (mut positions, mut normals, mut triangles) = (Vec::new(), Vec::new(), Vec::new());
        for (p, n, t) in self.parts {
            let base = positions.len() as u32;
            if any_normals {
                normals.extend(n.unwrap_or_else(|| area_weighted_normals(&p, &t)));
            }
            triangles.extend(t.iter().map(|tri| tri.map(|i| i + base)));
            positions.extend(p);
        }
        Ok(Mesh::new(file, positions, any_normals.then_some(normals), triangles)?)
    }
}

/// Fan-triangulates a polygon `[a, b, c, d, ..]` into `[a, b, c], [a, c, d], ..`.
pub(crate) fn fan(polygon: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..polygon.len().saturating_sub(1) {
        out.push([polygon[0], polygon[k], polygon[k + 1]]);
    }
}
