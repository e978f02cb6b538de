//! Table file formats, version 1 and version 2 (documented field by field in
//! `docs/table-format.md`). Little-endian: a 96-byte header, the payload its encoding names,
//! and a CRC-32 of everything before it. Version 1 is dense only; version 2 adds an encoding
//! word ([`Encoding`]: dense or sparse, lat-long16 or octahedral exits, zstd, flag-only) and a
//! section directory. Both are read; [`Table::to_bytes`] writes version 2 unless the header
//! says version 1. Written through [`crate::output::write_output`] (a temporary file beside the
//! target, fsynced and renamed), so a failed or killed write never leaves a half-written table.
//! Read back only after magic, version, length and checksum all check out; every count and offset is checked before it is used, so bad input gives a
//! [`TableError`] naming the file and the field, never a panic.

use super::encoding::{Compression, Contents, Encoding, ExitEncoding, Storage};
use super::octahedral::{decode_oct16, encode_oct16};
use super::{BakeParams, Table, FLAGGED, TRAPPED};
use crate::visibility::{DirectionMasks, WORDS as MASK_WORDS};
use crate::dirs::{ExitQuantizer, SampleLayout};
use rayon::prelude::*;
use std::path::Path;

pub const MAGIC: [u8; 8] = *b"MIRRBAKE";
/// The version this build writes. It reads [`FORMAT_VERSION_V1`] too.
pub const FORMAT_VERSION: u32 = 2;
pub const FORMAT_VERSION_V1: u32 = 1;
/// Encoding word 0: dense. In v1 the only encoding (`k` as V × S bytes, zero padding to an even
/// offset, then the exit indices as V × S little-endian u16); in v2 [`Encoding::DENSE`].
pub const ENCODING_DENSE: u32 = 0;
const LAYOUT_LATLONG: u32 = 0;
pub const HEADER_BYTES: usize = 96;
const CHECKSUM_BYTES: usize = 4;
/// One v2 directory entry: stored length u64, raw (decompressed) length u64.
const DIR_ENTRY_BYTES: usize = 16;
/// Bit 8 of a v2 encoding word: the file is a shard ([`super::shard::Shard`]), a table of a range
/// of the mesh's vertices with a `shard` section first. Not part of [`Encoding`]: an in-memory
/// [`Table`] is never a shard, and [`Table::from_bytes`] refuses shard files.
pub const SHARD_FLAG: u32 = 1 << 8;
/// Bit 9 of a v2 encoding word: the file ends with the hybrid's direction masks
/// ([`crate::visibility::DirectionMasks`]), sections `masks_index` (u32 per triangle and side)
/// and `masks_words` (8 u32 per pooled mask). Not part of [`Encoding`]: any table can carry
/// them (`bake --masks`, and the `flags` preset); a shard never does (masks are per triangle).
pub const MASKS_FLAG: u32 = 1 << 9;
/// The raw `shard` section: first vertex u32, the whole mesh's vertex count u32.
const SHARD_SECTION_BYTES: u64 = 8;

/// The CRC-32 a table file ends with: IEEE, over every byte before it (`docs/table-format.md`).
pub fn checksum(body: &[u8]) -> u32 {
    crc32fast::hash(body)
}

/// Makes a table file that was edited on purpose (by a test or a fuzzer) consistent again where
/// the reader checks it first: `payload_bytes` is set from the file's length and the trailing
/// CRC-32 recomputed, so [`Table::from_bytes`] gets past the length and checksum checks to the
/// fields and the payload. Anything shorter than a header and a checksum is left as it is.
pub fn reseal(bytes: &mut [u8]) {
    if bytes.len() < HEADER_BYTES + CHECKSUM_BYTES {
        return;
    }
    let payload_len = (bytes.len() - HEADER_BYTES - CHECKSUM_BYTES) as u64;
    bytes[64..72].copy_from_slice(&payload_len.to_le_bytes());
    let n = bytes.len() - CHECKSUM_BYTES;
    let crc = checksum(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
}

/// The table header: what the table was baked from and with, and how it is (or will be) stored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableHeader {
    /// The file version it was read from, or will be written as ([`FORMAT_VERSION`]).
    pub version: u32,
    /// The encoding word ([`Encoding::to_bits`]); [`ENCODING_DENSE`] is the paper's layout.
    /// [`Table::to_bytes`] writes with it; read tables keep the file's.
    pub encoding: u32,
    pub mesh_fingerprint: u64,
    pub vertex_count: u32,
    pub triangle_count: u32,
    pub params: BakeParams,
    /// Rays traced by the bake (a statistic; deterministic).
    pub rays_traced: u64,
}

impl TableHeader {
    /// The typed encoding; an unknown word reads as [`Encoding::DENSE`] (files with one are
    /// refused on read, so only a hand-built header can have it).
    pub fn encoding(&self) -> Encoding {
        Encoding::from_bits(self.encoding).unwrap_or(Encoding::DENSE)
    }
    pub fn contents(&self) -> Contents {
        self.encoding().contents
    }
}

/// Why a table could not be read or used.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: not a mirrorbake table (magic bytes {found:?}, expected \"MIRRBAKE\")")]
    BadMagic { path: String, found: [u8; 8] },
    #[error("{path}: table format version {found} is not supported (this build reads versions 1 and {FORMAT_VERSION})")]
    Version { path: String, found: u32 },
    #[error("{path}: truncated: {len} bytes, but {expected} are needed")]
    Truncated { path: String, len: u64, expected: u64 },
    #[error("{path}: checksum mismatch (stored {stored:08x}, computed {computed:08x}): the file is corrupt")]
    Checksum { path: String, stored: u32, computed: u32 },
    #[error("{path}: bad header field {field}: {reason}")]
    BadField { path: String, field: &'static str, reason: String },
    #[error("{path}: bad {section} section: {reason}")]
    BadSection { path: String, section: &'static str, reason: String },
    #[error("{path}: vertex {vertex} sample {sample}: {reason}")]
    BadSample { path: String, vertex: usize, sample: usize, reason: String },
    #[error("{path}: a shard (vertices {first}..{end} of {mesh_vertices}), not a whole table: join all the shards first (`mirrorbake merge SHARD... -o TABLE`, or `Table.merge` in Python)")]
    Shard { path: String, first: u32, end: u32, mesh_vertices: u32 },
    #[error("{path}: a whole table, not a shard (`mirrorbake merge` joins the shards of `mirrorbake bake --vertices A..B`)")]
    NotShard { path: String },
    #[error("table {path} was baked from another mesh (fingerprint {table:016x}, {table_vertices} vertices) than {mesh} (fingerprint {mesh_fp:016x}, {mesh_vertices} vertices)")]
    MeshMismatch { path: String, mesh: String, table: u64, mesh_fp: u64, table_vertices: u32, mesh_vertices: usize },
}

/// One part of an encoded table file, for size breakdowns (`mirrorbake info`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Part {
    /// `header`, `directory`, `offsets`, `mask`, `k`, `exits` or `checksum`.
    pub name: &'static str,
    /// Bytes before compression.
    pub raw_bytes: u64,
    /// Bytes in the file.
    pub stored_bytes: u64,
}

/// The v2 sections an encoding stores, in file order; a shard has its `shard` section first.
fn section_names(enc: Encoding, shard: bool, masks: bool) -> Vec<&'static str> {
    let table: &[&str] = match (enc.contents, enc.storage) {
        (Contents::FlagOnly, _) => &["mask"],
        (Contents::Full, Storage::Dense) => &["k", "exits"],
        (Contents::Full, Storage::Sparse) => &["offsets", "mask", "k", "exits"],
    };
    let mut names = if shard { vec!["shard"] } else { vec![] };
    names.extend_from_slice(table);
    if masks {
        names.extend_from_slice(&["masks_index", "masks_words"]);
    }
    names
}

/// Raw byte length of a v2 section for `v` vertices × `s` samples, `f` samples with k ≠ 1 and
/// `e` with k ≥ 2 (`masks_words`, whose length the pool decides, is checked on its own).
fn section_raw_len(name: &str, storage: Storage, v: u64, s: u64, f: u64, e: u64, triangles: u64) -> u64 {
    let n = v * s;
    match (name, storage) {
        ("shard", _) => SHARD_SECTION_BYTES,
        ("offsets", _) => 4 * (v + 1),
        ("mask", _) => v * s.div_ceil(8),
        ("k", Storage::Dense) => n,
        ("k", Storage::Sparse) => f,
        ("exits", Storage::Dense) => 2 * n,
        ("exits", Storage::Sparse) => 2 * e,
        ("masks_index", _) => 8 * triangles,
        _ => 0,
    }
}

/// The common 96-byte header. v2 adds the flagged (k ≠ 1) and exit (k ≥ 2) sample counts at
/// offsets 80 and 88, where v1 has zeros.
fn header_bytes(h: &TableHeader, version: u32, encoding: u32, payload_len: u64, counts: (u64, u64)) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES);
    let SampleLayout::LatLong { azimuths, rings } = h.params.layout;
    out.extend_from_slice(&MAGIC);
    for v in [version, encoding] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&h.mesh_fingerprint.to_le_bytes());
    for v in [
        h.vertex_count,
        h.triangle_count,
        LAYOUT_LATLONG,
        azimuths,
        rings,
        h.params.layout.count() as u32,
        h.params.max_bounces as u32,
        h.params.quantizer.azimuths,
        h.params.quantizer.rings,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&h.params.offset_scale.to_le_bytes());
    out.extend_from_slice(&payload_len.to_le_bytes());
    out.extend_from_slice(&h.rays_traced.to_le_bytes());
    if version >= 2 {
        out.extend_from_slice(&counts.0.to_le_bytes());
        out.extend_from_slice(&counts.1.to_le_bytes());
    }
    out.resize(HEADER_BYTES, 0);
    out
}

#[cfg(feature = "zstd")]
fn zstd_compress(raw: &[u8]) -> Option<Vec<u8>> {
    zstd::bulk::compress(raw, super::encoding::ZSTD_LEVEL).ok()
}
#[cfg(not(feature = "zstd"))]
fn zstd_compress(_raw: &[u8]) -> Option<Vec<u8>> {
    None
}

/// Decompresses one section, refusing output longer or shorter than `raw_len` (without ever
/// holding more than `raw_len + 1` bytes).
#[cfg(feature = "zstd")]
fn zstd_decompress(stored: &[u8], raw_len: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let mut dec = zstd::stream::read::Decoder::with_buffer(stored).map_err(|e| format!("zstd: {e}"))?;
    let mut out = Vec::new();
    (&mut dec).take(raw_len + 1).read_to_end(&mut out).map_err(|e| format!("zstd: {e}"))?;
    if out.len() as u64 != raw_len {
        return Err(format!("zstd data decompresses to {}{} bytes, but the directory says {raw_len}", out.len(), if out.len() as u64 > raw_len { "+" } else { "" }));
    }
    Ok(out)
}
#[cfg(not(feature = "zstd"))]
fn zstd_decompress(_stored: &[u8], _raw_len: u64) -> Result<Vec<u8>, String> {
    Err("zstd-compressed, but this build has no zstd support (feature `zstd` of mirrorbake-core)".into())
}

impl Table {
    /// True when the table holds only the k ≠ 1 flags (a `flags` table): usable by `hybrid`
    /// only; `table-vertex` and `table-pixel` need [`super::encoding::Contents::Full`].
    pub fn is_flag_only(&self) -> bool {
        self.header.contents() == Contents::FlagOnly
    }

    /// The flag-only table of this one: k ≠ 1 becomes [`FLAGGED`], exits are dropped, and the
    /// header's encoding becomes [`Encoding::FLAGS`].
    pub fn to_flag_only(&self) -> Table {
        let mut header = self.header;
        header.version = FORMAT_VERSION;
        header.encoding = Encoding::FLAGS.to_bits();
        let k = self.k.iter().map(|&k| if k == 1 { 1 } else { FLAGGED }).collect();
        Table { header, k, exit: vec![0; self.exit.len()], masks: self.masks.clone() }
    }

    /// Serialises the table the way its header says: version 1 (dense) when
    /// `header.version == 1`, else version 2 with `header.encoding`.
    pub fn to_bytes(&self) -> Vec<u8> {
        if self.header.version == FORMAT_VERSION_V1 {
            self.to_bytes_v1()
        } else {
            self.encode(self.header.encoding())
        }
    }

    /// Serialises as version 1: dense, lat-long16, uncompressed. A flag-only table reads back
    /// from v1 as a full table whose flagged samples are trapped.
    pub fn to_bytes_v1(&self) -> Vec<u8> {
        let h = &self.header;
        let n = self.k.len();
        let pad = n % 2;
        let payload_len = n + pad + 2 * n;
        let mut out = header_bytes(h, FORMAT_VERSION_V1, ENCODING_DENSE, payload_len as u64, (0, 0));
        out.reserve(payload_len + CHECKSUM_BYTES);
        // Payload
        out.extend_from_slice(&self.k);
        out.resize(out.len() + pad, 0);
        for &e in &self.exit {
            out.extend_from_slice(&e.to_le_bytes());
        }
        // Checksum
        let crc = checksum(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Serialises as version 2 with `enc`. A full table written flag-only loses its exits; a
    /// flag-only table is always written flag-only (its exits are gone). Without the `zstd`
    /// feature, zstd falls back to no compression (the header says so).
    pub fn encode(&self, enc: Encoding) -> Vec<u8> {
        self.encode_with_parts(enc).0
    }

    /// As [`Table::encode`], with the size of each part.
    pub fn encode_with_parts(&self, enc: Encoding) -> (Vec<u8>, Vec<Part>) {
        self.encode_v2(enc, None)
    }

    /// Version 2 with `enc`; `shard` = (first vertex, the mesh's vertex count) writes a shard
    /// file: [`SHARD_FLAG`] in the encoding word and the `shard` section first.
    pub(crate) fn encode_v2(&self, enc: Encoding, shard: Option<(u32, u32)>) -> (Vec<u8>, Vec<Part>) {
        let mut enc = enc;
        if self.is_flag_only() || enc.contents == Contents::FlagOnly {
            enc = Encoding { compression: enc.compression, ..Encoding::FLAGS };
        }
        let s = self.sample_count();
        let v_count = self.vertex_count();
        let q = self.header.params.quantizer;
        // Build the raw sections
        let mask_row = s.div_ceil(8);
        let build_mask = || {
            let mut mask = vec![0u8; v_count * mask_row];
            for (v, row) in mask.chunks_exact_mut(mask_row.max(1)).enumerate().take(v_count) {
                for (i, &k) in self.k[v * s..(v + 1) * s].iter().enumerate() {
                    if k != 1 {
                        row[i / 8] |= 1 << (i % 8);
                    }
                }
            }
            mask
        };
        let exit_code = |i: usize| -> [u8; 2] {
            match enc.exits {
                ExitEncoding::LatLong16 => self.exit[i].to_le_bytes(),
                ExitEncoding::Octahedral16 => encode_oct16(q.decode(self.exit[i] as u32)),
            }
        };
        // Exit codes as two byte planes (low bytes, then high bytes): each plane is smooth, so
        // it compresses better than interleaved u16.
        let planes = |indices: &mut dyn Iterator<Item = usize>, len: usize| {
            let mut out = vec![0u8; 2 * len];
            for (j, i) in indices.enumerate() {
                let c = exit_code(i);
                out[j] = c[0];
                out[len + j] = c[1];
            }
            out
        };
        let flagged = self.k.iter().filter(|&&k| k != 1).count() as u64;
        let exits = if enc.contents == Contents::FlagOnly { 0 } else { self.k.iter().filter(|&&k| k >= 2).count() as u64 };
        let mut sections: Vec<(&'static str, Vec<u8>)> = match (enc.contents, enc.storage) {
            (Contents::FlagOnly, _) => vec![("mask", build_mask())],
            (Contents::Full, Storage::Dense) => {
                let n = self.k.len();
                // Dense: every sample has a code slot, 0 where k < 2.
                let mut ex = vec![0u8; 2 * n];
                for i in (0..n).filter(|&i| self.k[i] >= 2) {
                    let c = exit_code(i);
                    ex[i] = c[0];
                    ex[n + i] = c[1];
                }
                vec![("k", self.k.clone()), ("exits", ex)]
            }
            (Contents::Full, Storage::Sparse) => {
                let offsets = || {
                    let mut offsets = Vec::with_capacity(4 * (v_count + 1));
                    let mut acc = 0u32;
                    offsets.extend_from_slice(&acc.to_le_bytes());
                    for v in 0..v_count {
                        acc += self.k[v * s..(v + 1) * s].iter().filter(|&&k| k != 1).count() as u32;
                        offsets.extend_from_slice(&acc.to_le_bytes());
                    }
                    offsets
                };
                let k = || self.k.iter().copied().filter(|&k| k != 1).collect::<Vec<u8>>();
                let ex = || planes(&mut (0..self.k.len()).filter(|&i| self.k[i] >= 2), exits as usize);
                // Each section is a pass over the whole table: made side by side
                let ((offsets, mask), (k, ex)) = rayon::join(|| rayon::join(offsets, build_mask), || rayon::join(k, ex));
                vec![("offsets", offsets), ("mask", mask), ("k", k), ("exits", ex)]
            }
        };
        let masks = self.masks.as_ref().filter(|_| shard.is_none());
        if let Some(m) = masks {
            let le = |v: &[u32]| v.iter().flat_map(|w| w.to_le_bytes()).collect::<Vec<u8>>();
            sections.push(("masks_index", le(&m.index)));
            sections.push(("masks_words", le(&m.words)));
        }
        if let Some((first, mesh_vertices)) = shard {
            let mut raw = first.to_le_bytes().to_vec();
            raw.extend_from_slice(&mesh_vertices.to_le_bytes());
            sections.insert(0, ("shard", raw));
        }
        // Compress each section on its own (one zstd frame each, so side by side: the same bytes)
        let mut stored: Vec<Vec<u8>> = vec![];
        if enc.compression == Compression::Zstd {
            let frames: Vec<Option<Vec<u8>>> = sections.par_iter().map(|(_, raw)| zstd_compress(raw)).collect();
            match frames.into_iter().collect::<Option<Vec<_>>>() {
                Some(frames) => stored = frames,
                None => enc.compression = Compression::None,
            }
        }
        if enc.compression == Compression::None {
            stored = sections.iter().map(|(_, raw)| raw.clone()).collect();
        }
        // Header, directory, sections, checksum
        let dir_len = DIR_ENTRY_BYTES * sections.len();
        let payload_len = dir_len + stored.iter().map(Vec::len).sum::<usize>();
        let word = enc.to_bits() | if shard.is_some() { SHARD_FLAG } else { 0 } | if masks.is_some() { MASKS_FLAG } else { 0 };
        let mut out = header_bytes(&self.header, FORMAT_VERSION, word, payload_len as u64, (flagged, exits));
        out.reserve(payload_len + CHECKSUM_BYTES);
        for ((_, raw), st) in sections.iter().zip(&stored) {
            out.extend_from_slice(&(st.len() as u64).to_le_bytes());
            out.extend_from_slice(&(raw.len() as u64).to_le_bytes());
        }
        for st in &stored {
            out.extend_from_slice(st);
        }
        let crc = checksum(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        let mut parts = vec![Part { name: "header", raw_bytes: HEADER_BYTES as u64, stored_bytes: HEADER_BYTES as u64 }];
        parts.push(Part { name: "directory", raw_bytes: dir_len as u64, stored_bytes: dir_len as u64 });
        for ((name, raw), st) in sections.iter().zip(&stored) {
            parts.push(Part { name, raw_bytes: raw.len() as u64, stored_bytes: st.len() as u64 });
        }
        parts.push(Part { name: "checksum", raw_bytes: 4, stored_bytes: 4 });
        (out, parts)
    }

    /// Bytes of the encoded file ([`Table::to_bytes`]): header, payload, checksum. Computed
    /// without encoding unless the header asks for compression.
    pub fn encoded_len(&self) -> usize {
        let n = self.k.len();
        if self.header.version == FORMAT_VERSION_V1 {
            return HEADER_BYTES + n + n % 2 + 2 * n + CHECKSUM_BYTES;
        }
        let enc = self.header.encoding();
        if enc.compression == Compression::Zstd {
            return self.to_bytes().len();
        }
        let flagged = self.k.iter().filter(|&&k| k != 1).count() as u64;
        let exits = self.k.iter().filter(|&&k| k >= 2).count() as u64;
        let enc = if self.is_flag_only() { Encoding::FLAGS } else { enc };
        let names = section_names(enc, false, self.masks.is_some());
        let triangles = self.header.triangle_count as u64;
        let raw: u64 = names.iter().map(|name| section_raw_len(name, enc.storage, self.vertex_count() as u64, self.sample_count() as u64, flagged, exits, triangles)).sum();
        let pool = self.masks.as_ref().map_or(0, |m| 4 * m.words.len());
        HEADER_BYTES + DIR_ENTRY_BYTES * names.len() + raw as usize + pool + CHECKSUM_BYTES
    }

    /// Parses a table from bytes (version 1 or 2); `path` names it in errors.
    ///
    /// # Errors
    /// [`TableError`] for a wrong magic or version, a short file, a checksum mismatch, an
    /// unknown encoding, a bad section directory, offsets or mask, or samples out of range.
    pub fn from_bytes(path: &str, bytes: &[u8]) -> Result<Table, TableError> {
        Table::from_bytes_with_parts(path, bytes).map(|(t, _)| t)
    }

    /// As [`Table::from_bytes`], with the size of each part of the file.
    ///
    /// # Errors
    /// See [`Table::from_bytes`]; a shard file is [`TableError::Shard`].
    pub fn from_bytes_with_parts(path: &str, bytes: &[u8]) -> Result<(Table, Vec<Part>), TableError> {
        match Table::decode(path, bytes)? {
            (table, None, parts) => Ok((table, parts)),
            (table, Some((first, mesh_vertices)), _) => Err(TableError::Shard { path: path.to_string(), first, end: first + table.header.vertex_count, mesh_vertices }),
        }
    }

    /// Parses a whole table or a shard: the table of the vertices the file holds, and for a
    /// shard (first vertex, the mesh's vertex count).
    pub(crate) fn decode(path: &str, bytes: &[u8]) -> Result<Decoded, TableError> {
        let path_s = || path.to_string();
        let len = bytes.len() as u64;
        // Magic, version, length, checksum
        if bytes.len() < 8 + 4 {
            return Err(TableError::Truncated { path: path_s(), len, expected: (HEADER_BYTES + CHECKSUM_BYTES) as u64 });
        }
        let mut magic = [0u8; 8];
        magic.copy_from_slice(&bytes[..8]);
        if magic != MAGIC {
            return Err(TableError::BadMagic { path: path_s(), found: magic });
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
        let version = u32_at(8);
        if version != FORMAT_VERSION_V1 && version != FORMAT_VERSION {
            return Err(TableError::Version { path: path_s(), found: version });
        }
        if bytes.len() < HEADER_BYTES + CHECKSUM_BYTES {
            return Err(TableError::Truncated { path: path_s(), len, expected: (HEADER_BYTES + CHECKSUM_BYTES) as u64 });
        }
        let payload_len = u64_at(64);
        let expected = (HEADER_BYTES as u64).saturating_add(payload_len).saturating_add(CHECKSUM_BYTES as u64);
        if len < expected {
            return Err(TableError::Truncated { path: path_s(), len, expected });
        }
        if len > expected {
            return Err(TableError::BadField { path: path_s(), field: "payload_bytes", reason: format!("{} bytes follow the checksum", len - expected) });
        }
        let body = &bytes[..bytes.len() - CHECKSUM_BYTES];
        let stored = u32::from_le_bytes(bytes[bytes.len() - CHECKSUM_BYTES..].try_into().unwrap());
        let computed = checksum(body);
        if stored != computed {
            return Err(TableError::Checksum { path: path_s(), stored, computed });
        }
        // Fields
        let bad = |field: &'static str, reason: String| TableError::BadField { path: path_s(), field, reason };
        let word = u32_at(12);
        let is_shard = version != FORMAT_VERSION_V1 && word & SHARD_FLAG != 0;
        let has_masks = version != FORMAT_VERSION_V1 && word & MASKS_FLAG != 0;
        if is_shard && has_masks {
            return Err(bad("encoding", "a shard cannot carry direction masks (they are per triangle, not per vertex)".into()));
        }
        let encoding_bits = if version == FORMAT_VERSION_V1 { word } else { word & !(SHARD_FLAG | MASKS_FLAG) };
        let enc = if version == FORMAT_VERSION_V1 {
            if encoding_bits != ENCODING_DENSE {
                return Err(bad("encoding", format!("{encoding_bits} is not a known version-1 encoding (0 = dense)")));
            }
            Encoding::DENSE
        } else {
            Encoding::from_bits(encoding_bits).map_err(|r| bad("encoding", r))?
        };
        let mesh_fingerprint = u64_at(16);
        let vertex_count = u32_at(24);
        let triangle_count = u32_at(28);
        if u32_at(32) != LAYOUT_LATLONG {
            return Err(bad("sample_layout", format!("{} is not a known layout (0 = lat-long)", u32_at(32))));
        }
        let layout = SampleLayout::LatLong { azimuths: u32_at(36), rings: u32_at(40) };
        layout.validate().map_err(|r| bad("sample_layout", r))?;
        if u32_at(44) as usize != layout.count() {
            return Err(bad("sample_count", format!("{} does not match the layout's {}", u32_at(44), layout.count())));
        }
        let max_bounces = u32_at(48);
        if !(1..=255).contains(&max_bounces) {
            return Err(bad("max_bounces", format!("{max_bounces} is outside 1..=255")));
        }
        let quantizer = ExitQuantizer { azimuths: u32_at(52), rings: u32_at(56) };
        if quantizer.azimuths == 0 || quantizer.rings == 0 || quantizer.azimuths as u64 * quantizer.rings as u64 + 2 > 65_536 {
            return Err(bad("exit_grid", format!("{} × {} + 2 directions do not fit 16 bits", quantizer.azimuths, quantizer.rings)));
        }
        let offset_scale = f32::from_le_bytes(bytes[60..64].try_into().unwrap());
        if !(offset_scale.is_finite() && offset_scale > 0.0) {
            return Err(bad("offset_scale", format!("{offset_scale} must be positive")));
        }
        let rays_traced = u64_at(72);
        let s = layout.count();
        let n64 = vertex_count as u64 * s as u64;
        if n64 > u32::MAX as u64 {
            return Err(bad("vertex_count", format!("{vertex_count} vertices × {s} samples exceed 2^32 samples")));
        }
        crate::limits::check_table(n64).map_err(|r| bad("vertex_count", format!("{vertex_count} vertices × {s} samples: {r}")))?;
        let n = n64 as usize;
        let params = BakeParams { layout, max_bounces: max_bounces as u8, quantizer, offset_scale };
        let header = TableHeader { version, encoding: encoding_bits, mesh_fingerprint, vertex_count, triangle_count, params, rays_traced };
        let payload = &bytes[HEADER_BYTES..HEADER_BYTES + payload_len as usize];
        let ctx = Ctx { path, s, max_bounces: max_bounces as u8, quantizer };

        // Version 1: the dense payload
        if version == FORMAT_VERSION_V1 {
            let pad = n % 2;
            if payload_len != (n + pad + 2 * n) as u64 {
                return Err(bad("payload_bytes", format!("{payload_len} bytes, but {vertex_count} vertices × {s} samples need {}", 3 * n + pad)));
            }
            let k = payload[..n].to_vec();
            let exit: Vec<u16> = payload[n + pad..].chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
            for (i, (&ki, &ei)) in k.iter().zip(&exit).enumerate() {
                ctx.check_k(i, ki, true)?;
                if ki >= 2 && ei as u32 >= quantizer.count() {
                    return Err(ctx.sample(i, format!("exit index {ei} ≥ {}", quantizer.count())));
                }
            }
            let parts = vec![
                Part { name: "header", raw_bytes: HEADER_BYTES as u64, stored_bytes: HEADER_BYTES as u64 },
                Part { name: "k", raw_bytes: (n + pad) as u64, stored_bytes: (n + pad) as u64 },
                Part { name: "exits", raw_bytes: 2 * n as u64, stored_bytes: 2 * n as u64 },
                Part { name: "checksum", raw_bytes: 4, stored_bytes: 4 },
            ];
            return Ok((Table { header, k, exit, masks: None }, None, parts));
        }

        // Version 2: counts and the section directory
        let flagged = u64_at(80);
        let exits = u64_at(88);
        if flagged > n64 {
            return Err(bad("flagged_samples", format!("{flagged} exceeds {vertex_count} vertices × {s} samples")));
        }
        if exits > flagged || (enc.contents == Contents::FlagOnly && exits != 0) {
            return Err(bad("exit_samples", format!("{exits} with {flagged} flagged samples ({})", enc.contents_name())));
        }
        let names = section_names(enc, is_shard, has_masks);
        let dir_len = DIR_ENTRY_BYTES * names.len();
        if (payload.len()) < dir_len {
            return Err(bad("payload_bytes", format!("{payload_len} bytes cannot hold the {dir_len}-byte section directory")));
        }
        let mut parts = vec![
            Part { name: "header", raw_bytes: HEADER_BYTES as u64, stored_bytes: HEADER_BYTES as u64 },
            Part { name: "directory", raw_bytes: dir_len as u64, stored_bytes: dir_len as u64 },
        ];
        let mut at = dir_len as u64;
        let mut raw_sections: Vec<Vec<u8>> = Vec::with_capacity(names.len());
        for (i, &name) in names.iter().enumerate() {
            let e = &payload[DIR_ENTRY_BYTES * i..DIR_ENTRY_BYTES * (i + 1)];
            let stored_len = u64::from_le_bytes(e[..8].try_into().unwrap());
            let raw_len = u64::from_le_bytes(e[8..].try_into().unwrap());
            let sec = |reason: String| TableError::BadSection { path: path_s(), section: name, reason };
            let want = section_raw_len(name, enc.storage, vertex_count as u64, s as u64, flagged, exits, triangle_count as u64);
            if name == "masks_words" {
                // The pool: EMPTY and FULL, then at most one mask per triangle side
                let most = 4 * MASK_WORDS as u64 * (2 * triangle_count as u64 + 2);
                if raw_len % (4 * MASK_WORDS as u64) != 0 || raw_len < 8 * MASK_WORDS as u64 || raw_len > most {
                    return Err(sec(format!("{raw_len} raw bytes: not whole {}-byte masks, or outside 2..={} of them for {triangle_count} triangles", 4 * MASK_WORDS, 2 * triangle_count as u64 + 2)));
                }
            } else if raw_len != want {
                return Err(sec(format!("directory says {raw_len} raw bytes, but {vertex_count} vertices × {s} samples ({flagged} flagged, {exits} with exits) need {want}")));
            }
            if stored_len > payload.len() as u64 - at {
                return Err(sec(format!("{stored_len} stored bytes at payload offset {at} run past the payload's {} bytes", payload.len())));
            }
            let data = &payload[at as usize..(at + stored_len) as usize];
            let raw = match enc.compression {
                Compression::None => {
                    if stored_len != raw_len {
                        return Err(sec(format!("uncompressed, but {stored_len} stored bytes ≠ {raw_len} raw bytes")));
                    }
                    data.to_vec()
                }
                Compression::Zstd => zstd_decompress(data, raw_len).map_err(sec)?,
            };
            parts.push(Part { name, raw_bytes: raw_len, stored_bytes: stored_len });
            raw_sections.push(raw);
            at += stored_len;
        }
        if at != payload.len() as u64 {
            return Err(bad("payload_bytes", format!("{payload_len} bytes, but the directory accounts for {at}")));
        }
        parts.push(Part { name: "checksum", raw_bytes: 4, stored_bytes: 4 });

        // A shard's range: inside the mesh, and not empty
        let shard = if is_shard {
            let raw = raw_sections.remove(0);
            let first = u32::from_le_bytes(raw[..4].try_into().unwrap());
            let mesh_vertices = u32::from_le_bytes(raw[4..8].try_into().unwrap());
            if vertex_count == 0 || first as u64 + vertex_count as u64 > mesh_vertices as u64 {
                return Err(sec_err_shard(path, format!("vertices {first}..{} do not lie in the mesh's 0..{mesh_vertices}, or are none", first as u64 + vertex_count as u64)));
            }
            Some((first, mesh_vertices))
        } else {
            None
        };

        // Decode the sections into the dense in-memory table
        let v_count = vertex_count as usize;
        let sec_err = |section: &'static str, reason: String| TableError::BadSection { path: path_s(), section, reason };
        let (k, exit) = match (enc.contents, enc.storage) {
            (Contents::FlagOnly, _) => {
                let mask = &raw_sections[0];
                let k = ctx.unpack_mask(mask, v_count)?;
                let set = k.iter().filter(|&&k| k != 1).count() as u64;
                if set != flagged {
                    return Err(bad("flagged_samples", format!("{flagged}, but the mask has {set} bits set")));
                }
                (k, vec![0u16; n])
            }
            (Contents::Full, Storage::Dense) => {
                let (k, planes) = (&raw_sections[0], &raw_sections[1]);
                let mut exit = vec![0u16; n];
                let (mut f, mut e) = (0u64, 0u64);
                for i in 0..n {
                    ctx.check_k(i, k[i], true)?;
                    f += (k[i] != 1) as u64;
                    if k[i] >= 2 {
                        e += 1;
                        exit[i] = ctx.decode_exit(i, [planes[i], planes[n + i]], enc.exits)?;
                    }
                }
                if (f, e) != (flagged, exits) {
                    return Err(bad("flagged_samples", format!("header says {flagged} flagged and {exits} with exits, the payload has {f} and {e}")));
                }
                (k.clone(), exit)
            }
            (Contents::Full, Storage::Sparse) => {
                let (offsets, mask, ks, planes) = (&raw_sections[0], &raw_sections[1], &raw_sections[2], &raw_sections[3]);
                let off = |v: usize| u32::from_le_bytes(offsets[4 * v..4 * v + 4].try_into().unwrap()) as u64;
                if off(0) != 0 {
                    return Err(sec_err("offsets", format!("vertex 0 starts at {}, not 0", off(0))));
                }
                if off(v_count) != flagged {
                    return Err(sec_err("offsets", format!("the end offset is {}, but {flagged} samples are flagged", off(v_count))));
                }
                let flags = ctx.unpack_mask(mask, v_count)?;
                let mut k = vec![1u8; n];
                let mut exit = vec![0u16; n];
                let mut j = 0usize; // next flagged sample
                let mut e = 0usize; // next exit
                let e_len = exits as usize;
                for v in 0..v_count {
                    let row = &flags[v * s..(v + 1) * s];
                    let count = row.iter().filter(|&&k| k != 1).count() as u64;
                    if off(v + 1) < off(v) || off(v + 1) - off(v) != count {
                        return Err(sec_err("offsets", format!("vertex {v}: offsets {}..{} hold {} samples, but its mask flags {count}", off(v), off(v + 1), off(v + 1) as i64 - off(v) as i64)));
                    }
                    for si in (0..s).filter(|&si| row[si] != 1) {
                        let i = v * s + si;
                        let ki = ks[j];
                        j += 1;
                        ctx.check_k(i, ki, false)?;
                        k[i] = ki;
                        if ki >= 2 {
                            if e >= e_len {
                                return Err(bad("exit_samples", format!("{exits}, but more samples than that have k ≥ 2")));
                            }
                            exit[i] = ctx.decode_exit(i, [planes[e], planes[e_len + e]], enc.exits)?;
                            e += 1;
                        }
                    }
                }
                if e != e_len {
                    return Err(bad("exit_samples", format!("{exits}, but {e} samples have k ≥ 2")));
                }
                (k, exit)
            }
        };
        let masks = if has_masks {
            let words = raw_sections.pop().unwrap();
            let index = raw_sections.pop().unwrap();
            let u32s = |b: &[u8]| b.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect::<Vec<u32>>();
            let m = DirectionMasks { index: u32s(&index), words: u32s(&words) };
            m.validate(triangle_count as usize).map_err(|r| sec_err("masks_index", r))?;
            Some(m)
        } else {
            None
        };
        Ok((Table { header, k, exit, masks }, shard, parts))
    }

    /// Writes the table ([`Table::to_bytes`]) with [`crate::output::write_output`]: atomically
    /// to a regular file, through to a device or FIFO.
    ///
    /// # Errors
    /// I/O errors, naming `path`.
    pub fn write(&self, path: &Path) -> Result<(), TableError> {
        write_atomic(path, &self.to_bytes()).map_err(|source| TableError::Io { path: path.display().to_string(), source })
    }

    /// Reads and validates a table file.
    ///
    /// # Errors
    /// See [`Table::from_bytes`]; I/O errors name `path`.
    pub fn read(path: &Path) -> Result<Table, TableError> {
        Table::read_with_parts(path).map(|(t, _)| t)
    }

    /// As [`Table::read`], with the size of each part of the file.
    ///
    /// # Errors
    /// See [`Table::from_bytes`]; I/O errors name `path`.
    pub fn read_with_parts(path: &Path) -> Result<(Table, Vec<Part>), TableError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| TableError::Io { path: name.clone(), source })?;
        Table::from_bytes_with_parts(&name, &bytes)
    }
}

impl Encoding {
    fn contents_name(&self) -> &'static str {
        match self.contents {
            Contents::Full => "full",
            Contents::FlagOnly => "flag-only: no exits",
        }
    }
}

/// A decoded file: the table of the vertices it holds, a shard's (first vertex, the mesh's
/// vertex count), the size of each part.
pub(crate) type Decoded = (Table, Option<(u32, u32)>, Vec<Part>);

fn sec_err_shard(path: &str, reason: String) -> TableError {
    TableError::BadSection { path: path.to_string(), section: "shard", reason }
}

/// What sample checks need to know, and how they name a sample in errors.
struct Ctx<'a> {
    path: &'a str,
    s: usize,
    max_bounces: u8,
    quantizer: ExitQuantizer,
}

impl Ctx<'_> {
    fn sample(&self, i: usize, reason: String) -> TableError {
        TableError::BadSample { path: self.path.to_string(), vertex: i / self.s, sample: i % self.s, reason }
    }

    /// k must be trapped or 1..=K; a sparse table stores no k = 1.
    fn check_k(&self, i: usize, k: u8, allow_one: bool) -> Result<(), TableError> {
        if k != TRAPPED && k > self.max_bounces {
            return Err(self.sample(i, format!("k = {k} exceeds K = {}", self.max_bounces)));
        }
        if k == 1 && !allow_one {
            return Err(self.sample(i, "k = 1 is flagged, but flagged samples must have k ≠ 1".into()));
        }
        Ok(())
    }

    /// A stored exit code → the lat-long index the in-memory table holds.
    fn decode_exit(&self, i: usize, code: [u8; 2], exits: ExitEncoding) -> Result<u16, TableError> {
        match exits {
            ExitEncoding::LatLong16 => {
                let idx = u16::from_le_bytes(code);
                if idx as u32 >= self.quantizer.count() {
                    return Err(self.sample(i, format!("exit index {idx} ≥ {}", self.quantizer.count())));
                }
                Ok(idx)
            }
            ExitEncoding::Octahedral16 => Ok(self.quantizer.encode(decode_oct16(code)) as u16),
        }
    }

    /// The per-vertex bit mask → k of 1 (clear) or [`FLAGGED`] (set). Padding bits must be 0.
    fn unpack_mask(&self, mask: &[u8], v_count: usize) -> Result<Vec<u8>, TableError> {
        let s = self.s;
        let row_len = s.div_ceil(8);
        let mut k = vec![1u8; v_count * s];
        for v in 0..v_count {
            let row = &mask[v * row_len..(v + 1) * row_len];
            if !s.is_multiple_of(8) && row[row_len - 1] >> (s % 8) != 0 {
                return Err(TableError::BadSection { path: self.path.to_string(), section: "mask", reason: format!("vertex {v}: padding bits past sample {} are set", s - 1) });
            }
            for si in 0..s {
                if row[si / 8] >> (si % 8) & 1 == 1 {
                    k[v * s + si] = FLAGGED;
                }
            }
        }
        Ok(k)
    }
}

/// Writes `bytes` to `path` with [`crate::output::write_output`]: atomically (temporary sibling
/// file, fsync, rename) for regular files, written through for standard output (`-`), devices and
/// FIFOs; a directory is refused. Kept under this name for the callers that predate
/// [`crate::output`].
///
/// # Errors
/// See [`crate::output::write_output`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    crate::output::write_output(path, bytes)
}
