//! A `--scene` file (`mirrorbake_assets::scene_file`), parsed as JSON and as TOML and resolved to a
//! view with no flags over it: a view that can be rendered, or an error.
//! The reader call and its invariants are `common::scene_file`, shared with the regression replay
//! and the smoke test (`crates/mirrorbake-assets/tests/`).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let _ = common::scene_file(data);
});
