//! `read_baked_glb` (the MIRRORBAKE_self_reflection GLB that `mirrorbake export` writes): a mesh
//! and table or an error; a table it returns passes `validate`-level checks (k ≤ K).
//! The reader call and its invariants are `common::baked_glb`, shared with the regression replay
//! and the smoke test (`crates/mirrorbake-assets/tests/`).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let _ = common::baked_glb(data);
});
