//! The one error type of this crate. Every message starts with the file (or built-in name) it is
//! about, then says what is wrong, e.g. `bunny.ply: face 12 refers to vertex 900, but there are
//! only 800 vertices`.

use mirrorbake_core::env::EnvMapError;
use mirrorbake_core::mesh::MeshError;
use thiserror::Error;

/// Why a mesh, environment map or image could not be read or written.
#[derive(Debug, Error)]
pub enum AssetError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {source}")]
    Read { file: String, source: std::io::Error },
    /// The file (or its temporary sibling) could not be written.
    #[error("{file}: cannot write: {source}")]
    Write { file: String, source: std::io::Error },
    /// The extension names no format this crate reads or writes.
    #[error("{file}: unknown file type {extension:?}; expected one of {expected}")]
    UnknownFormat { file: String, extension: String, expected: &'static str },
    /// Not a file path and not a built-in name.
    #[error("{name}: no such file and no built-in of that name (built-ins: {known})")]
    NotFound { name: String, known: String },
    /// The file's contents are malformed; `reason` says where and how.
    #[error("{file}: {reason}")]
    Parse { file: String, reason: String },
    /// An image could not be encoded.
    #[error("{file}: cannot encode: {reason}")]
    Encode { file: String, reason: String },
    /// The geometry was read but is not a valid mesh (the message names the file).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The image was read but is not a valid environment map (the message names the file).
    #[error(transparent)]
    EnvMap(#[from] EnvMapError),
}

impl AssetError {
    pub(crate) fn parse(file: &str, reason: impl std::fmt::Display) -> AssetError {
        AssetError::Parse { file: file.to_string(), reason: reason.to_string() }
    }
    pub(crate) fn read(file: &str, source: std::io::Error) -> AssetError {
        AssetError::Read { file: file.to_string(), source }
    }
}

/// Reads a whole file, naming it in the error.
pub(crate) fn read_bytes(path: &std::path::Path) -> Result<Vec<u8>, AssetError> {
    std::fs::read(path).map_err(|e| AssetError::read(&path.display().to_string(), e))
}

/// The lower-cased extension of `path` ("" if none).
pub(crate) fn extension(path: &std::path::Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}
