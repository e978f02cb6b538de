//! What every target shares: the small limits every target runs under (so an allocation past
//! them is a bug libFuzzer's -malloc_limit_mb catches), and the temporary file that the
//! path-based public readers (`load_mesh`, `load_env`) read.

use mirrorbake_core::limits::{self, Limits};
use std::path::PathBuf;
use std::sync::Once;

pub fn init() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| limits::set(Limits { max_image_pixels: 1 << 20, max_mesh_vertices: 1 << 20, max_mesh_triangles: 1 << 20, max_table_samples: 1 << 22 }));
}

/// Writes `data` to a per-process file with extension `ext` and returns its path.
#[allow(dead_code)] // not every target reads a file
pub fn file_with(data: &[u8], ext: &str) -> PathBuf {
    let dir = if std::path::Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
    let path = dir.join(format!("mirrorbake-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&path, data).expect("the fuzz input can be written to a temporary file");
    path
}
