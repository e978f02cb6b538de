//! One module per subcommand, plus the input handling they share.

pub mod bake;
pub mod bench;
pub mod compare;
pub mod demo;
pub mod export;
pub mod info;
pub mod inputs;
pub mod merge;
pub mod render;
pub mod study;
pub mod view;

use anyhow::{Context, Result};
use std::path::Path;

/// Writes a text file atomically (temp file, then rename).
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    mirrorbake_core::table::format::write_atomic(path, text.as_bytes()).with_context(|| format!("{}: cannot write", path.display()))
}
