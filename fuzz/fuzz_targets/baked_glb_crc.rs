//! `baked_glb` with the checksums made right: the GLB and chunk lengths, `dataCrc32`, `meshCrc32`
//! and `meshFingerprint` recomputed (`mirrorbake_assets::baked_glb::reseal_baked_glb`) before
//! `read_baked_glb`, so a mutation of the mask, offsets, entries or mesh reaches the decoding.
//! The reader call and its invariants are `common::baked_glb_crc`, shared with the regression replay
//! and the smoke test (`crates/mirrorbake-assets/tests/`).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let _ = common::baked_glb_crc(data);
});
