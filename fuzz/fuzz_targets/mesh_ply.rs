//! `load_mesh` on a `.ply` file: a mesh or an error.
//! The reader call and its invariants are `common::mesh_ply`, shared with the regression replay
//! and the smoke test (`crates/mirrorbake-assets/tests/`).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let _ = common::mesh_ply(data);
});
