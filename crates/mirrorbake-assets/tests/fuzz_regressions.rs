//! Every file in `fuzz/regressions/<target>/` (crashes the fuzzers found, and the hostile
//! headers of issue 13) through the same public reader its fuzz target calls, under the same
//! limits, with the same invariants: both come from `fuzz/fuzz_targets/common.rs`, compiled in
//! here. A reader that panics, aborts or breaks an invariant on one of them fails here, in the
//! normal test suite, with no nightly toolchain. `docs/hostile-input.md` says how a new crash
//! gets here.

#[path = "../../../fuzz/fuzz_targets/common.rs"]
mod common;

use std::path::{Path, PathBuf};

fn files(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/regressions").join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).flatten().map(|e| e.path()).collect();
    v.sort();
    assert!(!v.is_empty(), "{}: no regression files", dir.display());
    v
}

/// Every regression file of `target` through its reader; reaching the end means no panic and
/// no broken invariant.
fn replay(target: &str) {
    common::init();
    let reader = common::TARGETS.iter().find(|(name, _)| *name == target).unwrap_or_else(|| panic!("no target {target}")).1;
    for f in files(target) {
        let data = std::fs::read(&f).unwrap();
        let r = std::panic::catch_unwind(|| reader(&data)).unwrap_or_else(|p| {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
            panic!("{target}: {} panics: {msg}", f.display())
        });
        eprintln!("{}: {}", f.display(), r.unwrap_or_else(|e| e));
    }
}

#[test]
fn every_reader_target_has_a_regression_folder() {
    for (target, _) in common::TARGETS {
        assert!(!files(target).is_empty());
    }
}

#[test]
fn mesh_obj() {
    replay("mesh_obj");
}

#[test]
fn mesh_ply() {
    replay("mesh_ply");
}

#[test]
fn mesh_stl() {
    replay("mesh_stl");
}

#[test]
fn mesh_gltf() {
    replay("mesh_gltf");
}

#[test]
fn env_image() {
    replay("env_image");
}

#[test]
fn baked_glb() {
    replay("baked_glb");
}

#[test]
fn baked_glb_crc() {
    replay("baked_glb_crc");
}

#[test]
fn table() {
    replay("table");
}

#[test]
fn table_crc() {
    replay("table_crc");
}

#[test]
fn scene_file() {
    replay("scene_file");
}
