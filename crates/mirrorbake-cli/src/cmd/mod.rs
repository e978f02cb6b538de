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

/// Writes a text file with [`mirrorbake_core::output::write_output`] (atomic for files).
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    mirrorbake_core::output::write_output(path, text.as_bytes()).with_context(|| format!("{}: cannot write", path.display()))
}

/// Prints a command's report: to standard output, or to standard error when the command's
/// output file is standard output (`-o -`), so that stream carries the file alone.
pub fn report(output: &Path, text: &str) {
    if mirrorbake_core::output::is_stdout(output) {
        eprintln!("{text}");
    } else {
        println!("{text}");
    }
}
