//! A baked object as one self-contained glTF 2.0 binary (`.glb`): the mesh (POSITION, NORMAL,
//! TANGENT = the bake's per-vertex frames, indices), a plain mirror material for stock viewers,
//! and the table under our vendor extension [`EXTENSION`] on the mesh primitive, in a layout made
//! for upload as integer textures. `docs/gltf-extension.md` specifies it field by field; the
//! three.js addon in `web/` reads it.
//!
//! The glTF JSON is written with `gltf-json` (re-exported by the `gltf` crate) and the GLB
//! container with `gltf::binary::Glb`; reading back goes through `gltf::Gltf`.

use crate::error::AssetError;
use gltf::json;
use json::validation::{Checked::Valid, USize64};
use mirrorbake_core::dirs::{ExitQuantizer, SampleLayout};
use mirrorbake_core::frame::Frame;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Encoding, Table, TableHeader, FORMAT_VERSION};
use mirrorbake_core::visibility::{DirectionMasks, GRID, WORDS};
use serde_json::{json as j, Value};
use std::borrow::Cow;

/// The extension's name, in `extensionsUsed` (never `extensionsRequired`: without it the
/// object is a plain mirror).
pub const EXTENSION: &str = "MIRRORBAKE_self_reflection";
/// The extension version this build writes and the only one it reads.
pub const EXTENSION_VERSION: u64 = 1;
/// Samples per mask word.
const WORD_BITS: usize = 32;

/// The table in the extension's texture layout (`docs/gltf-extension.md`, "Buffers").
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextureLayout {
    /// ⌈S / 32⌉: mask words per vertex.
    pub words_per_vertex: usize,
    /// `mask[v · W + w]`, bit `b` (LSB first) set where sample `32 w + b` of vertex v has k ≠ 1.
    pub mask: Vec<u32>,
    /// `word_offsets[v · W + w]`: index in `entries` of the first flagged sample of that word;
    /// a flagged sample's entry is `word_offsets[..] + popcount(mask word & ((1 << b) − 1))`.
    pub word_offsets: Vec<u32>,
    /// Per flagged sample, in vertex then sample order: `k << 16 | exit` (exit 0 when k = 0).
    /// Empty for a flag-only table.
    pub entries: Vec<u32>,
}

impl TextureLayout {
    /// The layout of `table`.
    ///
    /// # Panics
    /// When the table has 2³² or more flagged samples (V × S < 2³² is a table-format rule).
    pub fn of(table: &Table) -> TextureLayout {
        let s = table.sample_count();
        let w = s.div_ceil(WORD_BITS);
        let v_count = table.vertex_count();
        let flag_only = table.is_flag_only();
        let mut mask = vec![0u32; v_count * w];
        let mut word_offsets = vec![0u32; v_count * w];
        let mut entries = Vec::new();
        let mut flagged = 0u64;
        for v in 0..v_count {
            let (k, exit) = (table.k_of(v), table.exit_of(v));
            for word in 0..w {
                word_offsets[v * w + word] = u32::try_from(flagged).expect("flagged samples fit in u32");
                for bit in 0..WORD_BITS.min(s - word * WORD_BITS) {
                    let i = word * WORD_BITS + bit;
                    if k[i] != 1 {
                        mask[v * w + word] |= 1 << bit;
                        flagged += 1;
                        if !flag_only {
                            let e = if k[i] >= 2 { exit[i] as u32 } else { 0 };
                            entries.push((k[i] as u32) << 16 | e);
                        }
                    }
                }
            }
        }
        TextureLayout { words_per_vertex: w, mask, word_offsets, entries }
    }
}

/// The GLB bytes of `mesh` with `table` (which must have been baked from it).
///
/// # Errors
/// A message when the table belongs to another mesh or the file would pass glTF's 4 GiB limit.
pub fn write_baked_glb(mesh: &Mesh, table: &Table, name: &str) -> Result<Vec<u8>, String> {
    let h = &table.header;
    if h.mesh_fingerprint != mesh.fingerprint() || h.vertex_count as usize != mesh.vertex_count() {
        return Err(format!(
            "the table was baked from another mesh (fingerprint {:016x}, {} vertices) than {} (fingerprint {:016x}, {} vertices)",
            h.mesh_fingerprint,
            h.vertex_count,
            mesh.source(),
            mesh.fingerprint(),
            mesh.vertex_count()
        ));
    }
    let layout = TextureLayout::of(table);
    let tangents: Vec<[f32; 4]> = mesh.normals().iter().map(|&n| {
        // The lookup's frame (t, b, n) with t × b = n: glTF's bitangent cross(n, t) · w is b for w = +1
        let t = Frame::from_normal(n).t;
        [t.x, t.y, t.z, 1.0]
    }).collect();

    // Binary chunk: each view starts on a 4-byte boundary (all our data is 4-byte words)
    let mut bin = BinaryChunk::default();
    let positions: Vec<f32> = mesh.positions().iter().flat_map(|p| p.to_array()).collect();
    let normals: Vec<f32> = mesh.normals().iter().flat_map(|n| n.to_array()).collect();
    let tangent_words: Vec<f32> = tangents.iter().flatten().copied().collect();
    let indices: Vec<u32> = mesh.triangles().iter().flatten().copied().collect();
    let v_position = bin.push(&le_f32(&positions));
    let v_normal = bin.push(&le_f32(&normals));
    let v_tangent = bin.push(&le_f32(&tangent_words));
    let v_index = bin.push(&le_u32(&indices));
    let mesh_crc = crc32_of(&bin.bytes);
    let data_start = bin.bytes.len();
    let v_mask = bin.push(&le_u32(&layout.mask));
    let full = !table.is_flag_only();
    let v_offsets = full.then(|| bin.push(&le_u32(&layout.word_offsets)));
    let v_entries = (full && !layout.entries.is_empty()).then(|| bin.push(&le_u32(&layout.entries)));
    let data_crc = crc32_of(&bin.bytes[data_start..]);
    // Hybrid's direction masks, when the table has them (docs/gltf-extension.md, "directionMasks")
    let masks = match &table.masks {
        Some(m) => {
            m.validate(mesh.triangle_count()).map_err(|e| format!("the table's direction masks do not fit {}: {e}", mesh.source()))?;
            let masks_start = bin.bytes.len();
            let views = (bin.push(&le_u32(&m.index)), bin.push(&le_u32(&m.words)));
            Some((views, m.entries(), crc32_of(&bin.bytes[masks_start..])))
        }
        None => None,
    };
    let BinaryChunk { bytes: bin, views } = bin;
    let bin_len = bin.len();

    let mut root = json::Root::default();
    root.asset.generator = Some(format!("mirrorbake {}", env!("CARGO_PKG_VERSION")));
    let buffer = root.push(json::Buffer { byte_length: USize64::from(bin_len), extensions: None, extras: Default::default(), name: None, uri: None });
    let mut view_ids = Vec::new();
    for (i, &(offset, len)) in views.iter().enumerate() {
        let target = match i as u32 {
            x if x == v_index => Some(Valid(json::buffer::Target::ElementArrayBuffer)),
            x if x < v_index => Some(Valid(json::buffer::Target::ArrayBuffer)),
            _ => None,
        };
        view_ids.push(root.push(json::buffer::View {
            buffer,
            byte_length: USize64::from(len),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: None,
            extras: Default::default(),
            name: None,
            target,
        }));
    }
    let (lo, hi) = mesh.bounds();
    let accessor = |root: &mut json::Root, view: u32, count: usize, ty: json::accessor::Type, ct: json::accessor::ComponentType, min_max: Option<(Vec3, Vec3)>| {
        root.push(json::Accessor {
            buffer_view: Some(view_ids[view as usize]),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(ct)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(ty),
            min: min_max.map(|(a, _)| Value::from(a.to_array().to_vec())),
            max: min_max.map(|(_, b)| Value::from(b.to_array().to_vec())),
            name: None,
            normalized: false,
            sparse: None,
        })
    };
    use json::accessor::{ComponentType as C, Type as T};
    let n = mesh.vertex_count();
    let a_position = accessor(&mut root, v_position, n, T::Vec3, C::F32, Some((lo, hi)));
    let a_normal = accessor(&mut root, v_normal, n, T::Vec3, C::F32, None);
    let a_tangent = accessor(&mut root, v_tangent, n, T::Vec4, C::F32, None);
    let a_index = accessor(&mut root, v_index, indices.len(), T::Scalar, C::U32, None);

    // A stock viewer's closest material to a perfect mirror
    let material = root.push(json::Material {
        name: Some("mirror".into()),
        double_sided: true,
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor([1.0, 1.0, 1.0, 1.0]),
            metallic_factor: json::material::StrengthFactor(1.0),
            roughness_factor: json::material::StrengthFactor(0.0),
            ..Default::default()
        },
        ..Default::default()
    });

    let mut extension = extension_json(h, table, &layout, mesh_crc, data_crc);
    let ext = extension.as_object_mut().expect("object");
    ext.insert("mask".into(), j!(view_ids[v_mask as usize].value()));
    if let Some(v) = v_offsets {
        ext.insert("wordOffsets".into(), j!(view_ids[v as usize].value()));
    }
    if let Some(v) = v_entries {
        ext.insert("entries".into(), j!(view_ids[v as usize].value()));
    }
    if let Some(((index, words), entries, crc)) = masks {
        ext.insert(
            "directionMasks".into(),
            j!({ "grid": GRID, "entries": entries, "index": view_ids[index as usize].value(), "words": view_ids[words as usize].value(), "crc32": crc }),
        );
    }
    let mut others = serde_json::Map::new();
    others.insert(EXTENSION.to_string(), extension);
    let primitive = json::mesh::Primitive {
        attributes: [
            (Valid(json::mesh::Semantic::Positions), a_position),
            (Valid(json::mesh::Semantic::Normals), a_normal),
            (Valid(json::mesh::Semantic::Tangents), a_tangent),
        ]
        .into_iter()
        .collect(),
        extensions: Some(json::extensions::mesh::Primitive { others, ..Default::default() }),
        extras: Default::default(),
        indices: Some(a_index),
        material: Some(material),
        mode: Valid(json::mesh::Mode::Triangles),
        targets: None,
    };
    let gl_mesh = root.push(json::Mesh { extensions: None, extras: Default::default(), name: Some(name.to_string()), primitives: vec![primitive], weights: None });
    let node = root.push(json::Node { mesh: Some(gl_mesh), name: Some(name.to_string()), ..Default::default() });
    let scene = root.push(json::Scene { extensions: None, extras: Default::default(), name: None, nodes: vec![node] });
    root.scene = Some(scene);
    root.extensions_used.push(EXTENSION.to_string());

    let mut json_bytes = json::serialize::to_vec(&root).map_err(|e| format!("cannot serialise the glTF JSON: {e}"))?;
    while json_bytes.len() % 4 != 0 {
        json_bytes.push(b' '); // the JSON chunk is padded with spaces (glTF 2.0, "GLB File Format")
    }
    let length = 12 + 8 + json_bytes.len() + 8 + bin_len;
    let length = u32::try_from(length).map_err(|_| format!("the GLB would be {length} bytes; glTF's binary container holds at most 4 GiB"))?;
    let glb = gltf::binary::Glb { header: gltf::binary::Header { magic: *b"glTF", version: 2, length }, json: Cow::Owned(json_bytes), bin: Some(Cow::Owned(bin)) };
    glb.to_vec().map_err(|e| format!("cannot assemble the GLB: {e}"))
}

/// The extension's JSON object without its buffer-view indices.
fn extension_json(h: &TableHeader, table: &Table, layout: &TextureLayout, mesh_crc: u32, data_crc: u32) -> Value {
    let SampleLayout::LatLong { azimuths, rings } = h.params.layout;
    let flagged = layout.mask.iter().map(|w| w.count_ones() as u64).sum::<u64>();
    let exit_samples = table.k.iter().filter(|&&k| k >= 2).count() as u64;
    j!({
        "version": EXTENSION_VERSION,
        "contents": if table.is_flag_only() { "flagOnly" } else { "full" },
        "vertexCount": h.vertex_count,
        "triangleCount": h.triangle_count,
        "sampleLayout": { "kind": "latlong", "azimuths": azimuths, "rings": rings, "count": h.params.layout.count() },
        "exitDirections": { "kind": "latlong", "azimuths": h.params.quantizer.azimuths, "rings": h.params.quantizer.rings, "count": h.params.quantizer.count() },
        "maxBounces": h.params.max_bounces,
        "offsetScale": h.params.offset_scale,
        "wordsPerVertex": layout.words_per_vertex,
        "flaggedSamples": flagged,
        "exitSamples": if table.is_flag_only() { 0 } else { exit_samples },
        "raysTraced": h.rays_traced,
        "meshFingerprint": format!("{:016x}", h.mesh_fingerprint),
        "meshCrc32": mesh_crc,
        "dataCrc32": data_crc,
    })
}

/// Reads a GLB written by [`write_baked_glb`] back into its mesh and table. The table's header
/// says version 2 and the `compact` encoding (`flags` for a flag-only table), so
/// `Table::to_bytes` gives exactly the compact file of the same bake.
///
/// # Errors
/// An [`AssetError`] naming `file` and what is wrong: not a GLB, no primitive with the
/// extension, a version this build does not read, buffers that disagree with the counts or the
/// checksums, or a mesh that is not the one the table was baked from.
pub fn read_baked_glb(file: &str, bytes: &[u8]) -> Result<(Mesh, Table), AssetError> {
    let bad = |reason: String| AssetError::parse(file, reason);
    let gltf = crate::mesh::parse_gltf(bytes).map_err(bad)?;
    let blob = gltf.blob.as_deref().ok_or_else(|| bad("has no binary chunk".into()))?;
    let (primitive, ext) = gltf
        .document
        .meshes()
        .flat_map(|m| m.primitives())
        .find_map(|p| p.extension_value(EXTENSION).cloned().map(|e| (p, e)))
        .ok_or_else(|| bad(format!("no mesh primitive carries the {EXTENSION} extension")))?;
    let field = |name: &str| -> Result<u64, AssetError> { ext.get(name).and_then(Value::as_u64).ok_or_else(|| bad(format!("{EXTENSION}.{name} is missing or not a whole number"))) };
    let version = field("version")?;
    if version != EXTENSION_VERSION {
        return Err(bad(format!("{EXTENSION} version {version} is not supported (this build reads version {EXTENSION_VERSION})")));
    }
    let view_bytes = |index: u64| -> Result<&[u8], AssetError> {
        let view = gltf.document.views().nth(index as usize).ok_or_else(|| bad(format!("buffer view {index} does not exist")))?;
        if view.buffer().index() != 0 {
            return Err(bad(format!("buffer view {index} is not in the binary chunk")));
        }
        view.offset().checked_add(view.length()).and_then(|end| blob.get(view.offset()..end)).ok_or_else(|| bad(format!("buffer view {index} runs past the binary chunk")))
    };
    let words = |name: &str, expected: usize| -> Result<Vec<u32>, AssetError> {
        let b = view_bytes(field(name)?)?;
        if b.len() != 4 * expected {
            return Err(bad(format!("{EXTENSION}.{name}: {} bytes, but the counts need {}", b.len(), 4 * expected)));
        }
        Ok(b.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    };

    let mesh = primitive_mesh(file, &primitive, blob)?;

    let params = BakeParams {
        layout: SampleLayout::LatLong { azimuths: sub_field(&ext, "sampleLayout", "azimuths").map_err(bad)?, rings: sub_field(&ext, "sampleLayout", "rings").map_err(bad)? },
        quantizer: ExitQuantizer { azimuths: sub_field(&ext, "exitDirections", "azimuths").map_err(bad)?, rings: sub_field(&ext, "exitDirections", "rings").map_err(bad)? },
        // K = 0 would make every k = 1 sample one past K (the spec: 1..=255)
        max_bounces: u8::try_from(field("maxBounces")?).ok().filter(|&k| k >= 1).ok_or_else(|| bad(format!("{EXTENSION}.maxBounces must be 1..=255")))?,
        offset_scale: ext.get("offsetScale").and_then(Value::as_f64).ok_or_else(|| bad(format!("{EXTENSION}.offsetScale is missing")))? as f32,
    };
    params.layout.validate().map_err(|e| bad(format!("{EXTENSION}.sampleLayout: {e}")))?;
    let v_count = field("vertexCount")? as usize;
    if v_count != mesh.vertex_count() {
        return Err(bad(format!("{EXTENSION}.vertexCount is {v_count}, but the mesh has {} vertices", mesh.vertex_count())));
    }
    let fingerprint = ext.get("meshFingerprint").and_then(Value::as_str).and_then(|s| u64::from_str_radix(s, 16).ok()).ok_or_else(|| bad(format!("{EXTENSION}.meshFingerprint is missing or not hexadecimal")))?;
    if fingerprint != mesh.fingerprint() {
        return Err(bad(format!("the table was baked from another mesh (fingerprint {fingerprint:016x}) than this file's ({:016x})", mesh.fingerprint())));
    }
    let flag_only = match ext.get("contents").and_then(Value::as_str) {
        Some("full") => false,
        Some("flagOnly") => true,
        other => return Err(bad(format!("{EXTENSION}.contents is {other:?}; expected \"full\" or \"flagOnly\""))),
    };
    let s = params.layout.count();
    mirrorbake_core::limits::check_table(v_count as u64 * s as u64).map_err(|r| bad(format!("{EXTENSION}: {v_count} vertices × {s} samples: {r}")))?;
    let w = s.div_ceil(WORD_BITS);
    if field("wordsPerVertex")? as usize != w {
        return Err(bad(format!("{EXTENSION}.wordsPerVertex must be {w} for {s} samples")));
    }
    let mask = words("mask", v_count * w)?;
    let flagged = field("flaggedSamples")? as usize;
    if mask.iter().map(|m| m.count_ones() as usize).sum::<usize>() != flagged {
        return Err(bad(format!("{EXTENSION}.mask has another number of set bits than flaggedSamples ({flagged})")));
    }
    let (word_offsets, entries) = if flag_only {
        (Vec::new(), Vec::new())
    } else {
        let entries = if flagged == 0 { Vec::new() } else { words("entries", flagged)? };
        (words("wordOffsets", v_count * w)?, entries)
    };
    let mut data = le_u32(&mask);
    data.extend(le_u32(&word_offsets));
    data.extend(le_u32(&entries));
    if crc32_of(&data) as u64 != field("dataCrc32")? {
        return Err(bad(format!("{EXTENSION}: the table buffers fail their checksum (dataCrc32): the file is corrupt")));
    }

    // Back to the dense in-memory table
    let mut k = vec![1u8; v_count * s];
    let mut exit = vec![0u16; v_count * s];
    let mut next = 0usize;
    for v in 0..v_count {
        for word in 0..w {
            let m = mask[v * w + word];
            if m == 0 {
                continue;
            }
            if !flag_only && word_offsets[v * w + word] as usize != next {
                return Err(bad(format!("{EXTENSION}.wordOffsets[{}] is {}, expected {next}", v * w + word, word_offsets[v * w + word])));
            }
            for bit in 0..WORD_BITS {
                if m >> bit & 1 == 0 {
                    continue;
                }
                let i = word * WORD_BITS + bit;
                if i >= s {
                    return Err(bad(format!("{EXTENSION}.mask: vertex {v} sets bit {i}, past its {s} samples")));
                }
                if flag_only {
                    k[v * s + i] = mirrorbake_core::table::FLAGGED;
                    continue;
                }
                let e = entries[next];
                next += 1;
                let (ks, ex) = ((e >> 16) as u8, e & 0xffff);
                if e >> 16 > params.max_bounces as u32 || ks == 1 || (ks >= 2 && ex >= params.quantizer.count()) || (ks == 0 && ex != 0) {
                    return Err(bad(format!("{EXTENSION}.entries[{}] = {e:#x} is not a valid (k, exit) for K = {}", next - 1, params.max_bounces)));
                }
                k[v * s + i] = ks;
                exit[v * s + i] = ex as u16;
            }
        }
    }
    let encoding = if flag_only { Encoding::FLAGS } else { Encoding::COMPACT };
    let header = TableHeader {
        version: FORMAT_VERSION,
        encoding: encoding.to_bits(),
        mesh_fingerprint: fingerprint,
        vertex_count: v_count as u32,
        triangle_count: field("triangleCount")? as u32,
        params,
        rays_traced: field("raysTraced")?,
    };
    let masks = match ext.get("directionMasks") {
        Some(m) => Some(direction_masks(file, m, &mesh, &view_bytes)?),
        None => None,
    };
    Ok((mesh, Table { header, k, exit, masks }))
}

/// The extension's `directionMasks` object, read and checked against `mesh`.
fn direction_masks<'a>(file: &str, m: &Value, mesh: &Mesh, view_bytes: &dyn Fn(u64) -> Result<&'a [u8], AssetError>) -> Result<DirectionMasks, AssetError> {
    let bad = |reason: String| AssetError::parse(file, format!("{EXTENSION}.directionMasks{reason}"));
    let field = |name: &str| m.get(name).and_then(Value::as_u64).ok_or_else(|| bad(format!(".{name} is missing or not a whole number")));
    let grid = field("grid")?;
    if grid != GRID as u64 {
        return Err(bad(format!(".grid is {grid}; this build reads {GRID} × {GRID} cells")));
    }
    let words = |name: &str, expected_words: u64| -> Result<(Vec<u32>, &'a [u8]), AssetError> {
        let index = field(name)?;
        let b = view_bytes(index).map_err(|_| bad(format!(".{name}: buffer view {index} does not exist or lies outside the binary chunk")))?;
        if b.len() as u64 != 4 * expected_words {
            return Err(bad(format!(".{name}: {} bytes, but the counts need {}", b.len(), 4 * expected_words)));
        }
        Ok((b.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect(), b))
    };
    let entries = field("entries")?;
    // (4 bytes a word: no count whose bytes overflow a u64 can match a view)
    let pool_words = entries.checked_mul(4 * WORDS as u64).map(|_| entries * WORDS as u64).ok_or_else(|| bad(format!(".entries is {entries}: more masks than any file holds")))?;
    let (index, index_bytes) = words("index", 2 * mesh.triangle_count() as u64)?;
    let (pool, pool_bytes) = words("words", pool_words)?;
    let mut crc = crc32fast::Hasher::new();
    crc.update(index_bytes);
    crc.update(pool_bytes);
    if crc.finalize() as u64 != field("crc32")? {
        return Err(bad(": the mask buffers fail their checksum (crc32): the file is corrupt".into()));
    }
    let masks = DirectionMasks { index, words: pool };
    masks.validate(mesh.triangle_count()).map_err(|e| bad(format!(": {e}")))?;
    Ok(masks)
}

/// The primitive's mesh, as any glTF reader sees it.
fn primitive_mesh(file: &str, primitive: &::gltf::Primitive, blob: &[u8]) -> Result<Mesh, AssetError> {
    let bad = |reason: String| AssetError::parse(file, reason);
    crate::mesh::check_primitive(primitive).map_err(|r| bad(format!("the primitive: {r}")))?;
    let reader = primitive.reader(|b| (b.index() == 0).then_some(blob));
    let positions: Vec<Vec3> = reader.read_positions().ok_or_else(|| bad("the primitive has no POSITION".into()))?.map(Vec3::from_array).collect();
    let normals: Vec<Vec3> = reader.read_normals().ok_or_else(|| bad("the primitive has no NORMAL".into()))?.map(Vec3::from_array).collect();
    let indices: Vec<u32> = reader.read_indices().ok_or_else(|| bad("the primitive has no indices".into()))?.into_u32().collect();
    let triangles = indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    Ok(Mesh::new(file, positions, Some(normals), triangles)?)
}

/// Makes an exported GLB that was edited on purpose (by a test or a fuzzer) consistent again
/// where [`read_baked_glb`] checks it first, so that a corrupted file reaches the table's
/// decoding behind those checks: the GLB and chunk lengths are set from the chunks (a BIN
/// chunk that claims more than the file holds is cut to what it holds), and the extension's
/// `dataCrc32`, `meshCrc32` and `meshFingerprint` recomputed from the bytes the file holds.
/// Nothing else changes: counts, offsets and indices stay as wrong as they were.
///
/// `None` where there is nothing to reseal: no GLB container with a JSON chunk, JSON that does
/// not parse, or no mesh primitive carrying [`EXTENSION`].
pub fn reseal_baked_glb(bytes: &[u8]) -> Option<Vec<u8>> {
    let u32_at = |o: usize| bytes.get(o..o.checked_add(4)?).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    if !bytes.starts_with(b"glTF") || bytes.get(16..20)? != b"JSON" {
        return None;
    }
    let version = u32_at(4)?;
    let json_end = 20usize.checked_add(u32_at(12)? as usize)?;
    let mut root: Value = serde_json::from_slice(bytes.get(20..json_end)?).ok()?;
    let bin: &[u8] = match (u32_at(json_end), bytes.get(json_end + 4..json_end + 8)) {
        (Some(len), Some(b"BIN\0")) => {
            let rest = &bytes[json_end + 8..];
            &rest[..rest.len().min(len as usize)]
        }
        _ => &[],
    };
    // Where the extension sits
    let (m, p) = root.get("meshes")?.as_array()?.iter().enumerate().find_map(|(m, mesh)| {
        let primitives = mesh.get("primitives")?.as_array()?;
        primitives.iter().position(|p| p.pointer(&format!("/extensions/{EXTENSION}")).is_some()).map(|p| (m, p))
    })?;
    let ext_path = format!("/meshes/{m}/primitives/{p}/extensions/{EXTENSION}");
    // The bytes of a buffer view, of an accessor's view
    let view_bytes = |root: &Value, view: &Value| -> Option<Vec<u8>> {
        let view = root.get("bufferViews")?.get(usize::try_from(view.as_u64()?).ok()?)?;
        let offset = usize::try_from(view.get("byteOffset").map_or(Some(0), Value::as_u64)?).ok()?;
        let len = usize::try_from(view.get("byteLength")?.as_u64()?).ok()?;
        bin.get(offset..offset.checked_add(len)?).map(<[u8]>::to_vec)
    };
    let accessor_bytes = |root: &Value, accessor: Option<&Value>| -> Vec<u8> {
        let view = accessor.and_then(Value::as_u64).and_then(|a| root.get("accessors")?.get(usize::try_from(a).ok()?)?.get("bufferView"));
        view.and_then(|v| view_bytes(root, v)).unwrap_or_default()
    };
    let primitive = root.pointer(&format!("/meshes/{m}/primitives/{p}"))?;
    let mut mesh_bytes = Vec::new();
    for semantic in ["POSITION", "NORMAL", "TANGENT"] {
        mesh_bytes.extend(accessor_bytes(&root, primitive.get("attributes").and_then(|a| a.get(semantic))));
    }
    mesh_bytes.extend(accessor_bytes(&root, primitive.get("indices")));
    let ext = root.pointer(&ext_path)?;
    let flag_only = ext.get("contents").and_then(Value::as_str) == Some("flagOnly");
    let no_entries = ext.get("flaggedSamples").and_then(Value::as_u64) == Some(0);
    let mut data = Vec::new();
    for (name, used) in [("mask", true), ("wordOffsets", !flag_only), ("entries", !flag_only && !no_entries)] {
        if let (true, Some(v)) = (used, ext.get(name)) {
            data.extend(view_bytes(&root, v).unwrap_or_default());
        }
    }
    let masks_data = ext.get("directionMasks").map(|m| {
        let bytes = |name: &str| m.get(name).and_then(|v| view_bytes(&root, v)).unwrap_or_default();
        [bytes("index"), bytes("words")].concat()
    });
    let ext = root.pointer_mut(&ext_path)?.as_object_mut()?;
    ext.insert("meshCrc32".into(), j!(crc32_of(&mesh_bytes)));
    ext.insert("dataCrc32".into(), j!(crc32_of(&data)));
    if let (Some(data), Some(m)) = (masks_data, ext.get_mut("directionMasks").and_then(Value::as_object_mut)) {
        m.insert("crc32".into(), j!(crc32_of(&data)));
    }
    let assemble = |root: &Value| -> Option<Vec<u8>> {
        let mut json = serde_json::to_vec(root).ok()?;
        while json.len() % 4 != 0 {
            json.push(b' ');
        }
        let bin_padded = bin.len().div_ceil(4) * 4;
        let length = u32::try_from(12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin_padded }).ok()?;
        let mut out = Vec::with_capacity(length as usize);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&version.to_le_bytes());
        out.extend_from_slice(&length.to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        if !bin.is_empty() {
            out.extend_from_slice(&(bin_padded as u32).to_le_bytes());
            out.extend_from_slice(b"BIN\0");
            out.extend_from_slice(bin);
            out.resize(length as usize, 0);
        }
        Some(out)
    };
    // The fingerprint of the mesh the file now holds, where it holds one
    let glb = assemble(&root)?;
    let fingerprint = crate::mesh::parse_gltf(&glb).ok().and_then(|gltf| {
        let blob = gltf.blob.as_deref()?;
        let primitive = gltf.document.meshes().nth(m)?.primitives().nth(p)?;
        primitive_mesh("reseal", &primitive, blob).ok().map(|mesh| mesh.fingerprint())
    });
    match fingerprint {
        Some(f) => {
            root.pointer_mut(&ext_path)?.as_object_mut()?.insert("meshFingerprint".into(), j!(format!("{f:016x}")));
            assemble(&root)
        }
        None => Some(glb),
    }
}

/// The GLB's binary chunk as it grows, with the (offset, length) of each buffer view.
#[derive(Default)]
struct BinaryChunk {
    bytes: Vec<u8>,
    views: Vec<(usize, usize)>,
}

impl BinaryChunk {
    fn push(&mut self, data: &[u8]) -> u32 {
        self.views.push((self.bytes.len(), data.len()));
        self.bytes.extend_from_slice(data);
        (self.views.len() - 1) as u32
    }
}

fn sub_field(ext: &Value, object: &str, name: &str) -> Result<u32, String> {
    ext.get(object)
        .and_then(|o| o.get(name))
        .and_then(Value::as_u64)
        .and_then(|v| u32::try_from(v).ok())
        .ok_or_else(|| format!("{EXTENSION}.{object}.{name} is missing or not a whole number"))
}

fn crc32_of(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// Little-endian bytes, as glTF stores every number.
fn le_f32(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}
fn le_u32(v: &[u32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}
