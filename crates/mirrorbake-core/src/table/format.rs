//! Table file format, version 1 (documented in `docs/table-format.md`). Little-endian:
//! a 96-byte header, the payload its encoding names, and a CRC-32 of everything before it.
//! Written to a temporary file beside the target and renamed, so a failed write never leaves a
//! half-written table. Read back only after magic, version, length and checksum all check out.

use super::{BakeParams, Table, TRAPPED};
use crate::dirs::{ExitQuantizer, SampleLayout};
use std::io::Write;
use std::path::Path;

pub const MAGIC: [u8; 8] = *b"MIRRBAKE";
pub const FORMAT_VERSION: u32 = 1;
/// Encoding 0: dense. `k` as V × S bytes, zero padding to an even offset, then the exit
/// indices as V × S little-endian u16.
pub const ENCODING_DENSE: u32 = 0;
const LAYOUT_LATLONG: u32 = 0;
pub const HEADER_BYTES: usize = 96;

/// The table header: what the table was baked from and with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableHeader {
    pub version: u32,
    pub encoding: u32,
    pub mesh_fingerprint: u64,
    pub vertex_count: u32,
    pub triangle_count: u32,
    pub params: BakeParams,
    /// Rays traced by the bake (a statistic; deterministic).
    pub rays_traced: u64,
}

/// Why a table could not be read or used.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: not a mirrorbake table (magic bytes {found:?}, expected \"MIRRBAKE\")")]
    BadMagic { path: String, found: [u8; 8] },
    #[error("{path}: table format version {found} is not supported (this build reads version {FORMAT_VERSION})")]
    Version { path: String, found: u32 },
    #[error("{path}: truncated: {len} bytes, but {expected} are needed")]
    Truncated { path: String, len: u64, expected: u64 },
    #[error("{path}: checksum mismatch (stored {stored:08x}, computed {computed:08x}): the file is corrupt")]
    Checksum { path: String, stored: u32, computed: u32 },
    #[error("{path}: bad header field {field}: {reason}")]
    BadField { path: String, field: &'static str, reason: String },
    #[error("{path}: vertex {vertex} sample {sample}: {reason}")]
    BadSample { path: String, vertex: usize, sample: usize, reason: String },
    #[error("table {path} was baked from another mesh (fingerprint {table:016x}, {table_vertices} vertices) than {mesh} (fingerprint {mesh_fp:016x}, {mesh_vertices} vertices)")]
    MeshMismatch { path: String, mesh: String, table: u64, mesh_fp: u64, table_vertices: u32, mesh_vertices: usize },
}

impl Table {
    /// Serialises the table to bytes (header, payload, checksum).
    pub fn to_bytes(&self) -> Vec<u8> {
        let h = &self.header;
        let n = self.k.len();
        let pad = n % 2;
        let payload_len = n + pad + 2 * n;
        let mut out = Vec::with_capacity(HEADER_BYTES + payload_len + 4);
        let SampleLayout::LatLong { azimuths, rings } = h.params.layout;
        // Header
        out.extend_from_slice(&MAGIC);
        for v in [FORMAT_VERSION, ENCODING_DENSE] {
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
        out.extend_from_slice(&(payload_len as u64).to_le_bytes());
        out.extend_from_slice(&h.rays_traced.to_le_bytes());
        out.resize(HEADER_BYTES, 0);
        // Payload
        out.extend_from_slice(&self.k);
        out.resize(out.len() + pad, 0);
        for &e in &self.exit {
            out.extend_from_slice(&e.to_le_bytes());
        }
        // Checksum
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Parses a table from bytes; `path` names it in errors.
    ///
    /// # Errors
    /// [`TableError`] for a wrong magic or version, a short file, a checksum mismatch, or fields
    /// and samples out of range.
    pub fn from_bytes(path: &str, bytes: &[u8]) -> Result<Table, TableError> {
        let path_s = || path.to_string();
        let len = bytes.len() as u64;
        if bytes.len() < 8 + 4 {
            return Err(TableError::Truncated { path: path_s(), len, expected: (HEADER_BYTES + 4) as u64 });
        }
        let mut magic = [0u8; 8];
        magic.copy_from_slice(&bytes[..8]);
        if magic != MAGIC {
            return Err(TableError::BadMagic { path: path_s(), found: magic });
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(TableError::Version { path: path_s(), found: version });
        }
        if bytes.len() < HEADER_BYTES + 4 {
            return Err(TableError::Truncated { path: path_s(), len, expected: (HEADER_BYTES + 4) as u64 });
        }
        let payload_len = u64_at(64);
        let expected = (HEADER_BYTES as u64).saturating_add(payload_len).saturating_add(4);
        if len < expected {
            return Err(TableError::Truncated { path: path_s(), len, expected });
        }
        if len > expected {
            return Err(TableError::BadField { path: path_s(), field: "payload_bytes", reason: format!("{} bytes follow the checksum", len - expected) });
        }
        let body = &bytes[..bytes.len() - 4];
        let stored = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().unwrap());
        let computed = crc32fast::hash(body);
        if stored != computed {
            return Err(TableError::Checksum { path: path_s(), stored, computed });
        }
        // Fields
        let bad = |field: &'static str, reason: String| TableError::BadField { path: path_s(), field, reason };
        let encoding = u32_at(12);
        if encoding != ENCODING_DENSE {
            return Err(bad("encoding", format!("{encoding} is not a known encoding (0 = dense)")));
        }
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
        // Payload
        let n = vertex_count as usize * layout.count();
        let pad = n % 2;
        if payload_len != (n + pad + 2 * n) as u64 {
            return Err(bad("payload_bytes", format!("{payload_len} bytes, but {vertex_count} vertices × {} samples need {}", layout.count(), 3 * n + pad)));
        }
        let payload = &bytes[HEADER_BYTES..HEADER_BYTES + payload_len as usize];
        let k = payload[..n].to_vec();
        let exit: Vec<u16> = payload[n + pad..].chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
        let s = layout.count();
        for (i, (&ki, &ei)) in k.iter().zip(&exit).enumerate() {
            if ki != TRAPPED && ki as u32 > max_bounces {
                return Err(TableError::BadSample { path: path_s(), vertex: i / s, sample: i % s, reason: format!("k = {ki} exceeds K = {max_bounces}") });
            }
            if ki >= 2 && ei as u32 >= quantizer.count() {
                return Err(TableError::BadSample { path: path_s(), vertex: i / s, sample: i % s, reason: format!("exit index {ei} ≥ {}", quantizer.count()) });
            }
        }
        let params = BakeParams { layout, max_bounces: max_bounces as u8, quantizer, offset_scale };
        let header = TableHeader { version, encoding, mesh_fingerprint, vertex_count, triangle_count, params, rays_traced };
        Ok(Table { header, k, exit })
    }

    /// Writes the table atomically: to a temporary file in the same folder, then renamed over `path`.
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
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| TableError::Io { path: name.clone(), source })?;
        Table::from_bytes(&name, &bytes)
    }
}

/// Writes `bytes` to `path` through a temporary sibling file and a rename, so readers see the
/// old file or the new one, never half of one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{file_name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
