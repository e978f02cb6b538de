//! glTF 2.0 (`.gltf` with external or data-URI buffers, `.glb`) through the `gltf` crate: every
//! `TRIANGLES` primitive reachable from the default scene (else the first scene; else every mesh,
//! untransformed) is merged into one mesh, with its node's world transform applied to positions
//! and the inverse transpose to normals. Mirroring transforms (negative determinant) flip the
//! winding so triangles stay counter-clockwise from outside. Other primitive modes are skipped.

use super::MeshBuilder;
use crate::error::{read_bytes, AssetError};
use mirrorbake_core::glam::{Mat3, Mat4, Vec3};
use mirrorbake_core::mesh::Mesh;
use std::path::Path;

pub(crate) fn load(path: &Path) -> Result<Mesh, AssetError> {
    let file = path.display().to_string();
    let bytes = read_bytes(path)?;
    let gltf = parse(&bytes).map_err(|r| AssetError::parse(&file, r))?;
    let base = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let ::gltf::Gltf { document, blob } = gltf;
    check_buffer_uris(&document).map_err(|r| AssetError::parse(&file, r))?;
    let buffers = ::gltf::import_buffers(&document, Some(base), blob)
        .map_err(|e| AssetError::parse(&file, format!("cannot load its buffers: {e}")))?;

    // Collect (mesh, world transform) pairs from the scene graph
    let mut instances: Vec<(::gltf::Mesh, Mat4)> = Vec::new();
    match document.default_scene().or_else(|| document.scenes().next()) {
        Some(scene) => {
            for node in scene.nodes() {
                collect(&node, Mat4::IDENTITY, &mut instances, 0);
            }
        }
        None => instances.extend(document.meshes().map(|m| (m, Mat4::IDENTITY))),
    }

    let mut builder = MeshBuilder::default();
    for (mesh, world) in instances {
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
        for primitive in mesh.primitives() {
            if primitive.mode() != ::gltf::mesh::Mode::Triangles {
                continue;
            }
            let what = format!("mesh {} ({:?}) primitive {}: ", mesh.index(), mesh.name().unwrap_or(""), primitive.index());
            check_primitive(&primitive).map_err(|r| AssetError::parse(&file, format!("{what}{r}")))?;
            let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            // An untransformed node keeps its numbers bit for bit (even −0.0), so that a mesh
            // exported to GLB reads back with the same fingerprint; Mesh::new normalises normals
            let identity = world == Mat4::IDENTITY;
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| AssetError::parse(&file, format!("{what}has no POSITION attribute")))?
                .map(|p| if identity { Vec3::from_array(p) } else { world.transform_point3(Vec3::from_array(p)) })
                .collect();
            let normals = reader
                .read_normals()
                .map(|n| n.map(|n| if identity { Vec3::from_array(n) } else { normal_matrix * Vec3::from_array(n) }).collect::<Vec<_>>());
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            let triangles = indices
                .chunks_exact(3)
                .map(|t| if mirrored { [t[0], t[2], t[1]] } else { [t[0], t[1], t[2]] })
                .collect();
            builder.add(&file, &what, positions, normals, triangles)?;
        }
    }
    builder.finish(&file)
}

/// Depth-first walk accumulating node transforms (depth-limited against malformed cycles).
fn collect<'a>(node: &::gltf::Node<'a>, parent: Mat4, out: &mut Vec<(::gltf::Mesh<'a>, Mat4)>, depth: usize) {
    if depth > 256 {
        return;
    }
    let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
    if let Some(mesh) = node.mesh() {
        out.push((mesh, world));
    }
    for child in node.children() {
        collect(&child, world, out, depth + 1);
    }
}

/// The accessor types the glTF spec requires of what we read (POSITION and NORMAL: VEC3 of
/// FLOAT; indices: SCALAR of UNSIGNED_BYTE, _SHORT or _INT), checked before the `gltf` crate's
/// reader, which assumes them: on others it panics (`unreachable!` for float indices, a size
/// assertion for a VEC4 POSITION). Both found by the `mesh_gltf` and `baked_glb` fuzz targets
/// (`fuzz/regressions/`).
///
/// Also each such accessor's extent: at least one element, a stride no smaller than an element,
/// and `offset + stride × (count − 1) + size` within its buffer view, computed without overflow
/// (the reader computes `count - 1` and that sum unchecked: a panic with overflow checks for a
/// count of 0, found by `mesh_gltf`).
pub(crate) fn check_primitive(primitive: &::gltf::Primitive) -> Result<(), String> {
    use ::gltf::accessor::{DataType, Dimensions};
    let mut read = Vec::new();
    for (semantic, name) in [(::gltf::Semantic::Positions, "POSITION"), (::gltf::Semantic::Normals, "NORMAL")] {
        if let Some(a) = primitive.get(&semantic) {
            if a.dimensions() != Dimensions::Vec3 || a.data_type() != DataType::F32 || a.normalized() {
                return Err(format!("{name} accessor {} is {:?} of {:?}, but glTF requires VEC3 of FLOAT", a.index(), a.dimensions(), a.data_type()));
            }
            read.push((name, a));
        }
    }
    if let Some(a) = primitive.indices() {
        if a.dimensions() != Dimensions::Scalar || !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32) {
            return Err(format!("index accessor {} is {:?} of {:?}, but glTF requires SCALAR of an unsigned integer type", a.index(), a.dimensions(), a.data_type()));
        }
        read.push(("index", a));
    }
    for (name, a) in read {
        if a.count() == 0 {
            return Err(format!("{name} accessor {} has no elements", a.index()));
        }
        // gltf 1.4.1 slices a view as `offset + length` unchecked: a byteOffset near 2^64 overflows
        let views = a.view().into_iter().chain(a.sparse().into_iter().flat_map(|s| [s.indices().view(), s.values().view()]));
        for view in views {
            let end = view.offset().checked_add(view.length());
            if end.is_none_or(|end| end > view.buffer().length()) {
                return Err(format!(
                    "{name} accessor {}: buffer view {} ({} bytes at offset {}) runs past buffer {} ({} bytes)",
                    a.index(),
                    view.index(),
                    view.length(),
                    view.offset(),
                    view.buffer().index(),
                    view.buffer().length()
                ));
            }
        }
        let Some(view) = a.view() else { continue };
        let size = a.size();
        let stride = view.stride().unwrap_or(size);
        if stride < size {
            return Err(format!("{name} accessor {}: buffer view {} has a stride of {stride} bytes, less than an element's {size}", a.index(), view.index()));
        }
        let end = stride.checked_mul(a.count() - 1).and_then(|n| n.checked_add(a.offset())).and_then(|n| n.checked_add(size));
        if end.is_none_or(|end| end > view.length()) {
            return Err(format!("{name} accessor {}: {} elements at offset {} run past buffer view {} ({} bytes)", a.index(), a.count(), a.offset(), view.index(), view.length()));
        }
    }
    Ok(())
}

/// `gltf::Gltf::from_slice` after the checks it lacks (each a panic the `mesh_gltf` or
/// `baked_glb` fuzz target found, `fuzz/regressions/`): a GLB header whose length is shorter
/// than the header itself (gltf 1.4.1 subtracts unchecked), and a primitive attribute naming an
/// accessor that does not exist (its validation indexes `accessors[POSITION]` before checking).
///
/// # Errors
/// Why the file is not valid glTF.
pub(crate) fn parse(bytes: &[u8]) -> Result<::gltf::Gltf, String> {
    let invalid = |e: &dyn std::fmt::Display| format!("not a valid glTF file: {e}");
    let json: std::borrow::Cow<[u8]> = if bytes.starts_with(b"glTF") {
        let length = bytes.get(8..12).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        match length {
            Some(n) if n >= 12 => {}
            Some(n) => return Err(format!("not a valid glTF file: the GLB header says {n} bytes, less than the 12-byte header")),
            None => return Err("not a valid glTF file: the GLB header is truncated".to_string()),
        }
        ::gltf::binary::Glb::from_slice(bytes).map_err(|e| invalid(&e))?.json
    } else {
        std::borrow::Cow::Borrowed(bytes)
    };
    let root = ::gltf::json::Root::from_slice(&json).map_err(|e| invalid(&e))?;
    let accessors = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let targets = primitive.targets.iter().flatten().flat_map(|t| [t.positions, t.normals, t.tangents]).flatten();
            let named = primitive.attributes.values().copied().chain(primitive.indices).chain(targets);
            if let Some(bad) = named.map(|i| i.value()).find(|&i| i >= accessors) {
                return Err(format!("mesh {m} primitive {p} refers to accessor {bad}, but there are {accessors}"));
            }
        }
    }
    ::gltf::Gltf::from_slice(bytes).map_err(|e| invalid(&e))
}

/// gltf 1.4.1's `import_buffers` unwraps the percent-decoding of a relative buffer URI, which
/// panics when the decoded bytes are not UTF-8 (`"uri": "a%8A"`; found by `mesh_gltf`,
/// `fuzz/regressions/`). The same decoding, checked.
fn check_buffer_uris(document: &::gltf::Document) -> Result<(), String> {
    for buffer in document.buffers() {
        let ::gltf::buffer::Source::Uri(uri) = buffer.source() else { continue };
        if uri.contains(':') {
            continue; // data:, file: and other schemes are not percent-decoded
        }
        let bytes = uri.as_bytes();
        let mut decoded = Vec::with_capacity(bytes.len());
        let mut i = 0;
        while i < bytes.len() {
            let hex = |b: u8| (b as char).to_digit(16);
            match (bytes[i], bytes.get(i + 1).copied().and_then(hex), bytes.get(i + 2).copied().and_then(hex)) {
                (b'%', Some(hi), Some(lo)) => {
                    decoded.push((hi * 16 + lo) as u8);
                    i += 3;
                }
                (b, _, _) => {
                    decoded.push(b);
                    i += 1;
                }
            }
        }
        if std::str::from_utf8(&decoded).is_err() {
            return Err(format!("buffer {}: its uri {uri:?} is not UTF-8 once percent-decoded", buffer.index()));
        }
    }
    Ok(())
}
