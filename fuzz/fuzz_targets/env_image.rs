//! `load_env` on an `.exr`, `.png`, `.jpg` or `.hdr` file, by magic: an environment map or an error.
//! The reader call and its invariants are `common::env_image`, shared with the regression replay
//! and the smoke test (`crates/mirrorbake-assets/tests/`).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let _ = common::env_image(data);
});
