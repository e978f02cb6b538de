//! `load_mesh` on a .glb or .gltf file (the first byte picks which, so one corpus holds both):
//! a mesh or an error, never a panic, an abort or an allocation past the limits.
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let ext = if data.starts_with(b"glTF") { "glb" } else { "gltf" };
    let path = common::file_with(data, ext);
    let _ = mirrorbake_assets::load_mesh(path.to_str().unwrap());
});
