//! Stanford PLY (ASCII and binary, either endianness) through `ply-rs-bw`: `vertex` elements with
//! `x, y, z` (any numeric type) and optionally `nx, ny, nz`; `face` elements with a
//! `vertex_indices` (or `vertex_index`) list, fan-triangulated.

use super::fan;
use crate::error::{read_bytes, AssetError};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{Encoding, Header, Property, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType};
use std::path::Path;

/// One vertex as read: x, y, z, nx, ny, nz and which of them the file set. Typed elements
/// instead of ply-rs's `DefaultElement` (a hash map per vertex, ~300 bytes): 1 MiB of ASCII
/// vertices took 83 MiB that way, 18 MiB this way (`docs/hostile-input.md`).
#[derive(Default)]
struct PlyVertex {
    values: [f32; 6],
    /// Bit i: `values[i]` was set.
    set: u8,
    /// The first of the six that the file declares as a list.
    list: Option<&'static str>,
}

const VERTEX_KEYS: [&str; 6] = ["x", "y", "z", "nx", "ny", "nz"];

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, key: &str, property: Property) -> PropertyAccessResult {
        let Some(i) = VERTEX_KEYS.iter().position(|&k| k == key) else { return PropertyAccessResult::Ignored };
        match property.to_f32_lossy() {
            Some(v) => {
                self.values[i] = v;
                self.set |= 1 << i;
            }
            None => self.list = self.list.or(Some(VERTEX_KEYS[i])),
        }
        PropertyAccessResult::Set
    }
}

/// One face as read: its index list, if it has one of integers.
#[derive(Default)]
struct PlyFace {
    indices: Option<Vec<i64>>,
    not_integers: bool,
}

impl PropertyAccess for PlyFace {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, key: &str, property: Property) -> PropertyAccessResult {
        if key != "vertex_indices" && key != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        match index_list(&property) {
            Some(list) => self.indices = Some(list),
            None => self.not_integers = true,
        }
        PropertyAccessResult::Set
    }
}

/// Any other element (materials, edges, ...): read past, nothing kept.
struct Skipped;

impl PropertyAccess for Skipped {
    fn new() -> Self {
        Skipped
    }
}

pub(crate) fn load(path: &Path) -> Result<Mesh, AssetError> {
    let file = path.display().to_string();
    let bytes = read_bytes(path)?;
    let invalid = |e: ply_rs_bw::parser::ParseError| AssetError::parse(&file, format!("not a valid PLY file: {e}"));
    let mut reader = Reader::new(bytes.as_slice());
    let header = Parser::<Skipped>::new().read_header(&mut reader).map_err(invalid)?;
    check_counts(&header, bytes.len()).map_err(|r| AssetError::parse(&file, format!("not a valid PLY file: {r}")))?;
    let (mut vertices, mut faces, mut saw_vertex) = (Vec::new(), Vec::new(), false);
    for element in header.elements.values() {
        match element.name.as_str() {
            "vertex" => {
                vertices = Parser::<PlyVertex>::new().read_payload_for_element(&mut reader, element, &header).map_err(invalid)?;
                saw_vertex = true;
            }
            "face" => faces = Parser::<PlyFace>::new().read_payload_for_element(&mut reader, element, &header).map_err(invalid)?,
            _ => {
                Parser::<Skipped>::new().read_payload_for_element(&mut reader, element, &header).map_err(invalid)?;
            }
        }
    }
    if !saw_vertex {
        return Err(AssetError::parse(&file, "no \"vertex\" element"));
    }

    // Vertices: x, y, z and optional nx, ny, nz
    let mut positions = Vec::with_capacity(vertices.len());
    let mut normals = Vec::with_capacity(vertices.len());
    let mut has_normals = true;
    for (index, v) in vertices.iter().enumerate() {
        if let Some(key) = v.list {
            return Err(AssetError::parse(&file, format!("vertex {index}: property {key} is a list, not a number")));
        }
        if let Some(c) = (0..3).find(|&c| v.set & (1 << c) == 0) {
            return Err(AssetError::parse(&file, format!("vertex {index} has no property {}", VERTEX_KEYS[c])));
        }
        positions.push(Vec3::new(v.values[0], v.values[1], v.values[2]));
        if v.set & 0b111000 == 0b111000 {
            normals.push(Vec3::new(v.values[3], v.values[4], v.values[5]));
        } else {
            has_normals = false;
        }
    }
    drop(vertices);

    // Faces: index lists, checked against the vertex count, fan-triangulated
    let mut triangles = Vec::with_capacity(faces.len());
    for (f, face) in faces.iter().enumerate() {
        if face.not_integers {
            return Err(AssetError::parse(&file, format!("face {f}: vertex_indices is not an integer list")));
        }
        let indices = face.indices.as_ref().ok_or_else(|| AssetError::parse(&file, format!("face {f} has no vertex_indices list")))?;
        let mut polygon = Vec::with_capacity(indices.len());
        for &i in indices {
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

/// The header's element counts against the file's length, before any element is read: every
/// element takes at least one byte per property in ASCII (one per line if it has none), its
/// scalars' and list counts' sizes in binary. An element of no properties takes no bytes in a
/// binary file, so ply-rs would read 2^40 of them from nothing (a header that declares
/// `element vertex` twice leaves the first with none): refused.
fn check_counts(header: &Header, file_len: usize) -> Result<(), String> {
    let size = |t: &ScalarType| match t {
        ScalarType::Char | ScalarType::UChar => 1u64,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    };
    let mut need = 0u64;
    for element in header.elements.values() {
        let count = element.count as u64;
        let per = match header.encoding {
            Encoding::Ascii => (element.properties.len() as u64).max(1),
            _ => element.properties.values().map(|p| match &p.data_type {
                PropertyType::Scalar(t) => size(t),
                PropertyType::List(count_type, _) => size(count_type),
            }).sum(),
        };
        if per == 0 && count > 0 {
            return Err(format!("element {} has {count} elements but no properties", element.name));
        }
        need = need.saturating_add(count.saturating_mul(per));
        if need > file_len as u64 {
            return Err(format!("element {}: expected {count} elements of at least {per} bytes each, but the whole file has {file_len} bytes", element.name));
        }
    }
    Ok(())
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
