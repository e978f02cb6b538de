//! Sharded tables: the bake is independent per vertex (SPEC steps 1–3 look at one vertex at a
//! time), so a range of vertices can be baked on its own, on another machine, and the shards
//! joined afterwards into exactly the table a single bake gives, byte for byte.
//!
//! A shard file is a version-2 table file of the range's vertices (`vertex_count` = the range's
//! length) with [`SHARD_FLAG`] set in the encoding word and a `shard` section first in the
//! directory: the range's first vertex and the whole mesh's vertex count
//! (`docs/table-format.md`, "Shards"). Everything else — fingerprint, triangle count, bake
//! parameters — is the whole mesh's. [`Table::read`] refuses shard files
//! ([`TableError::Shard`]), so no renderer can use one by mistake; [`merge`] joins them.

use super::format::{write_atomic, Part, TableError, SHARD_FLAG};
use super::{Encoding, Table, FORMAT_VERSION};
use std::ops::Range;
use std::path::Path;

/// The table of a range of a mesh's vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct Shard {
    /// The range's table: `table.header.vertex_count` is the range's length; the fingerprint,
    /// triangle count and parameters are the whole mesh's.
    pub table: Table,
    /// The range's first vertex.
    pub first_vertex: u32,
    /// The whole mesh's vertex count.
    pub mesh_vertex_count: u32,
}

/// Why shards could not be joined. Each names the shards it is about.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("no shards to merge")]
    NoShards,
    #[error("{a} and {b} are shards of different meshes (fingerprint {fa:016x}, {va} vertices; fingerprint {fb:016x}, {vb} vertices)")]
    MeshMismatch { a: String, b: String, fa: u64, fb: u64, va: u32, vb: u32 },
    #[error("{a} and {b} were baked differently: {what} {va} against {vb}; bake every shard with the same options")]
    Mismatch { a: String, b: String, what: &'static str, va: String, vb: String },
    #[error("{a} (vertices {ra:?}) and {b} (vertices {rb:?}) overlap")]
    Overlap { a: String, ra: Range<u32>, b: String, rb: Range<u32> },
    #[error("no shard holds vertices {missing:?} of the mesh's {mesh_vertices}")]
    Missing { missing: Range<u32>, mesh_vertices: u32 },
}

impl Shard {
    /// The range of the mesh's vertices this shard holds.
    pub fn vertices(&self) -> Range<usize> {
        let first = self.first_vertex as usize;
        first..first + self.table.vertex_count()
    }

    /// Serialises as a shard file: version 2 with the table header's encoding.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.to_bytes_with_parts().0
    }

    /// As [`Shard::to_bytes`], with the size of each part.
    pub fn to_bytes_with_parts(&self) -> (Vec<u8>, Vec<Part>) {
        self.table.encode_v2(self.table.header.encoding(), Some((self.first_vertex, self.mesh_vertex_count)))
    }

    /// Parses a shard file; `path` names it in errors.
    ///
    /// # Errors
    /// Everything [`Table::from_bytes`] refuses, a `shard` section whose range is empty or runs
    /// past the mesh, and [`TableError::NotShard`] for a whole table.
    pub fn from_bytes(path: &str, bytes: &[u8]) -> Result<Shard, TableError> {
        Shard::from_bytes_with_parts(path, bytes).map(|(s, _)| s)
    }

    /// As [`Shard::from_bytes`], with the size of each part.
    ///
    /// # Errors
    /// See [`Shard::from_bytes`].
    pub fn from_bytes_with_parts(path: &str, bytes: &[u8]) -> Result<(Shard, Vec<Part>), TableError> {
        match Table::decode(path, bytes)? {
            (table, Some((first_vertex, mesh_vertex_count)), parts) => Ok((Shard { table, first_vertex, mesh_vertex_count }, parts)),
            (_, None, _) => Err(TableError::NotShard { path: path.to_string() }),
        }
    }

    /// Reads and validates a shard file.
    ///
    /// # Errors
    /// See [`Shard::from_bytes`]; I/O errors name `path`.
    pub fn read(path: &Path) -> Result<Shard, TableError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| TableError::Io { path: name.clone(), source })?;
        Shard::from_bytes(&name, &bytes)
    }

    /// Writes the shard atomically (temporary file, then rename).
    ///
    /// # Errors
    /// I/O errors, naming `path`.
    pub fn write(&self, path: &Path) -> Result<(), TableError> {
        write_atomic(path, &self.to_bytes()).map_err(|source| TableError::Io { path: path.display().to_string(), source })
    }
}

/// Whether `bytes` look like a shard file (magic, version 2, [`SHARD_FLAG`]); nothing else is
/// checked: use it to choose between [`Table::from_bytes`] and [`Shard::from_bytes`].
pub fn is_shard_file(bytes: &[u8]) -> bool {
    bytes.len() >= 16 && bytes[..8] == super::MAGIC && u32::from_le_bytes(bytes[8..12].try_into().unwrap()) == FORMAT_VERSION && u32::from_le_bytes(bytes[12..16].try_into().unwrap()) & SHARD_FLAG != 0
}

/// Joins shards, given in any order with the names errors use for them, into the whole table:
/// the same bytes ([`Table::to_bytes`]) as one bake of the whole mesh with the same parameters
/// and encoding.
///
/// # Errors
/// A [`MergeError`] when there are no shards, they come from different meshes, were baked with
/// different parameters or encodings, overlap, or leave vertices out.
pub fn merge(shards: &[(&str, &Shard)]) -> Result<Table, MergeError> {
    let (name0, first) = *shards.first().ok_or(MergeError::NoShards)?;
    let h0 = &first.table.header;
    // Same mesh, same bake
    for &(name, shard) in &shards[1..] {
        let h = &shard.table.header;
        if h.mesh_fingerprint != h0.mesh_fingerprint || shard.mesh_vertex_count != first.mesh_vertex_count || h.triangle_count != h0.triangle_count {
            return Err(MergeError::MeshMismatch {
                a: name0.to_string(),
                b: name.to_string(),
                fa: h0.mesh_fingerprint,
                fb: h.mesh_fingerprint,
                va: first.mesh_vertex_count,
                vb: shard.mesh_vertex_count,
            });
        }
        let mismatch = |what: &'static str, va: String, vb: String| MergeError::Mismatch { a: name0.to_string(), b: name.to_string(), what, va, vb };
        let (p0, p) = (&h0.params, &h.params);
        if p.layout != p0.layout {
            return Err(mismatch("sample layout", p0.layout.to_string(), p.layout.to_string()));
        }
        if p.max_bounces != p0.max_bounces {
            return Err(mismatch("K", p0.max_bounces.to_string(), p.max_bounces.to_string()));
        }
        if p.quantizer != p0.quantizer {
            return Err(mismatch("exit grid", format!("{:?}", p0.quantizer), format!("{:?}", p.quantizer)));
        }
        if p.offset_scale != p0.offset_scale {
            return Err(mismatch("offset scale", p0.offset_scale.to_string(), p.offset_scale.to_string()));
        }
        if h.encoding != h0.encoding {
            return Err(mismatch("encoding", h0.encoding().to_string(), h.encoding().to_string()));
        }
    }
    // The ranges tile 0..V exactly
    let mut order: Vec<usize> = (0..shards.len()).collect();
    order.sort_by_key(|&i| (shards[i].1.first_vertex, shards[i].1.table.header.vertex_count));
    let range = |i: usize| {
        let s = shards[i].1;
        s.first_vertex..s.first_vertex + s.table.header.vertex_count
    };
    let mesh_vertices = first.mesh_vertex_count;
    let mut next = 0u32;
    let mut previous: Option<usize> = None;
    for &i in &order {
        let r = range(i);
        if r.start < next {
            let p = previous.expect("only a shard after another can start before `next`");
            return Err(MergeError::Overlap { a: shards[p].0.to_string(), ra: range(p), b: shards[i].0.to_string(), rb: r });
        }
        if r.start > next {
            return Err(MergeError::Missing { missing: next..r.start, mesh_vertices });
        }
        next = r.end;
        previous = Some(i);
    }
    if next != mesh_vertices {
        return Err(MergeError::Missing { missing: next..mesh_vertices, mesh_vertices });
    }
    // Concatenate in vertex order
    let samples = mesh_vertices as usize * first.table.sample_count();
    let mut k = Vec::with_capacity(samples);
    let mut exit = Vec::with_capacity(samples);
    let mut rays_traced = 0u64;
    for &i in &order {
        let t = &shards[i].1.table;
        k.extend_from_slice(&t.k);
        exit.extend_from_slice(&t.exit);
        rays_traced += t.header.rays_traced;
    }
    let mut header = *h0;
    header.version = FORMAT_VERSION;
    header.vertex_count = mesh_vertices;
    header.rays_traced = rays_traced;
    Ok(Table { header, k, exit, masks: None })
}

impl Table {
    /// This table stored with `enc`: version 2 with `enc`'s word, and its exits dropped when
    /// `enc` is flag-only ([`Table::to_flag_only`]). What `mirrorbake bake --preset` writes.
    pub fn with_encoding(self, enc: Encoding) -> Table {
        let mut table = if enc.contents == super::Contents::FlagOnly { self.to_flag_only() } else { self };
        table.header.version = FORMAT_VERSION;
        table.header.encoding = Encoding { compression: enc.compression, ..if table.is_flag_only() { Encoding::FLAGS } else { enc } }.to_bits();
        table
    }
}
