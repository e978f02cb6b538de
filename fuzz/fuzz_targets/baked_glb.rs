//! `read_baked_glb` (the MIRRORBAKE_self_reflection GLB that `mirrorbake export` writes): a mesh
//! and table or an error; a table it returns passes `validate`-level checks (k ≤ K).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    if let Ok((mesh, table)) = mirrorbake_assets::baked_glb::read_baked_glb("fuzz.glb", data) {
        let k_max = table.header.params.max_bounces;
        assert!(table.k.iter().all(|&k| k == mirrorbake_core::table::TRAPPED || k == mirrorbake_core::table::FLAGGED || k <= k_max));
        assert_eq!(table.k.len(), mesh.vertex_count() * table.sample_count());
    }
});
