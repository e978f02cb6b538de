//! Rust errors → Python exceptions, with the Rust message (which names the file or element):
//! bad arrays and values `ValueError`, corrupt tables `mirrorbake.TableError` (a `ValueError`),
//! files by their I/O error (`FileNotFoundError`, `PermissionError`, …, else `OSError`).

use mirrorbake_assets::AssetError;
use mirrorbake_bake::{BakeError, MergeError};
use mirrorbake_core::table::TableError as CoreTableError;
use mirrorbake_render::RenderError;
use pyo3::exceptions::{PyFileNotFoundError, PyIsADirectoryError, PyKeyboardInterrupt, PyNotADirectoryError, PyOSError, PyPermissionError, PyRuntimeError, PyValueError};
use pyo3::PyErr;

pyo3::create_exception!(
    mirrorbake,
    TableError,
    PyValueError,
    "A table file that is not a valid mirrorbake table (bad magic, version, checksum, field or section), or a shard where a whole table is needed. A ValueError; the message names the file."
);

/// An I/O error as the matching `OSError` subclass.
pub fn io_error(e: &std::io::Error, msg: String) -> PyErr {
    use std::io::ErrorKind::*;
    match e.kind() {
        NotFound => PyFileNotFoundError::new_err(msg),
        PermissionDenied => PyPermissionError::new_err(msg),
        IsADirectory => PyIsADirectoryError::new_err(msg),
        NotADirectory => PyNotADirectoryError::new_err(msg),
        _ => PyOSError::new_err(msg),
    }
}

pub fn asset(e: AssetError) -> PyErr {
    let msg = e.to_string();
    match &e {
        AssetError::Read { source, .. } | AssetError::Write { source, .. } => io_error(source, msg),
        AssetError::NotFound { .. } => PyFileNotFoundError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

pub fn table(e: CoreTableError) -> PyErr {
    let msg = e.to_string();
    match &e {
        CoreTableError::Io { source, .. } => io_error(source, msg),
        _ => TableError::new_err(msg),
    }
}

pub fn merge(e: MergeError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub fn bake(e: BakeError) -> PyErr {
    match e {
        BakeError::Cancelled => PyKeyboardInterrupt::new_err("the bake was cancelled"),
        BakeError::Threads { .. } => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

pub fn render(e: RenderError) -> PyErr {
    match e {
        RenderError::Table(t) => table(t),
        _ => PyValueError::new_err(e.to_string()),
    }
}

pub fn value(msg: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(msg.to_string())
}
