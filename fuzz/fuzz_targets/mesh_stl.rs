//! `load_mesh` on a .stl file: any bytes give a mesh or an error, never a panic, an abort or
//! an allocation past the limits.
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let path = common::file_with(data, "stl");
    let _ = mirrorbake_assets::load_mesh(path.to_str().unwrap());
});
