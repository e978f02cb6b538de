//! Every file in `fuzz/regressions/<target>/` (crashes the fuzzers found, and the hostile
//! headers of issue 13) through the same public reader its fuzz target calls, under the same
//! limits (`fuzz/fuzz_targets/common.rs`), with the same invariants. A reader that panics,
//! aborts or breaks an invariant on one of them fails here, in the normal test suite, with no
//! nightly toolchain. `docs/hostile-input.md` says how a new crash gets here.

use mirrorbake_core::limits::{self, Limits};
use mirrorbake_core::table::{ExitEncoding, Table, FLAGGED, TRAPPED};
use std::path::{Path, PathBuf};

/// The limits every fuzz target runs under.
fn fuzz_limits() {
    limits::set(Limits {
        max_image_pixels: 1 << 20,
        max_mesh_vertices: 1 << 20,
        max_mesh_triangles: 1 << 20,
        max_table_samples: 1 << 22,
    });
}

fn files(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .collect();
    v.sort();
    assert!(!v.is_empty(), "{}: no regression files", dir.display());
    v
}

/// A copy of `data` with extension `ext` in `dir` (the path-based readers pick the format by it).
fn as_file(dir: &Path, data: &[u8], ext: &str) -> String {
    let p = dir.join(format!("input.{ext}"));
    std::fs::write(&p, data).unwrap();
    p.to_str().unwrap().to_string()
}

fn mesh_target(target: &str, ext_of: impl Fn(&[u8]) -> &'static str) {
    fuzz_limits();
    let dir = tempfile::tempdir().unwrap();
    for f in files(target) {
        let data = std::fs::read(&f).unwrap();
        let path = as_file(dir.path(), &data, ext_of(&data));
        // Ok or a clear error; reaching the next line means no panic
        let r = mirrorbake_assets::load_mesh(&path);
        eprintln!(
            "{}: {}",
            f.display(),
            r.as_ref()
                .map(|m| format!("{} vertices", m.vertex_count()))
                .unwrap_or_else(|e| e.to_string())
        );
    }
}

#[test]
fn mesh_obj() {
    mesh_target("mesh_obj", |_| "obj");
}

#[test]
fn mesh_ply() {
    mesh_target("mesh_ply", |_| "ply");
}

#[test]
fn mesh_stl() {
    mesh_target("mesh_stl", |_| "stl");
}

#[test]
fn mesh_gltf() {
    mesh_target("mesh_gltf", |d| {
        if d.starts_with(b"glTF") {
            "glb"
        } else {
            "gltf"
        }
    });
}

#[test]
fn env_image() {
    fuzz_limits();
    let dir = tempfile::tempdir().unwrap();
    for f in files("env_image") {
        let data = std::fs::read(&f).unwrap();
        let ext = if data.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
            "exr"
        } else if data.starts_with(b"\x89PNG") {
            "png"
        } else if data.starts_with(&[0xff, 0xd8]) {
            "jpg"
        } else {
            "hdr"
        };
        let r = mirrorbake_assets::load_env(&as_file(dir.path(), &data, ext));
        eprintln!(
            "{}: {}",
            f.display(),
            r.as_ref()
                .map(|_| "ok".to_string())
                .unwrap_or_else(|e| e.to_string())
        );
    }
}

#[test]
fn baked_glb() {
    fuzz_limits();
    for f in files("baked_glb") {
        let data = std::fs::read(&f).unwrap();
        if let Ok((mesh, table)) = mirrorbake_assets::baked_glb::read_baked_glb("fuzz.glb", &data) {
            let k_max = table.header.params.max_bounces;
            assert!(
                table
                    .k
                    .iter()
                    .all(|&k| k == TRAPPED || k == FLAGGED || k <= k_max),
                "{}",
                f.display()
            );
            assert_eq!(
                table.k.len(),
                mesh.vertex_count() * table.sample_count(),
                "{}",
                f.display()
            );
        }
    }
}

#[test]
fn table() {
    fuzz_limits();
    for f in files("table") {
        let data = std::fs::read(&f).unwrap();
        if let Ok(table) = Table::from_bytes("fuzz.mbt", &data) {
            let again = Table::from_bytes("re-encoded", &table.to_bytes())
                .unwrap_or_else(|e| panic!("{}: does not re-encode: {e}", f.display()));
            assert_eq!(again.k, table.k, "{}", f.display());
            if !table.is_flag_only() && table.header.encoding().exits == ExitEncoding::LatLong16 {
                assert_eq!(again.exit, table.exit, "{}", f.display());
            }
        }
    }
}
