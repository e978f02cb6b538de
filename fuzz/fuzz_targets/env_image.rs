//! `load_env` on EXR, Radiance HDR and PNG files (the magic bytes pick the extension, so one
//! corpus holds all three): an environment map or an error, never a panic, an abort or an
//! allocation past the image limit.
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let ext = if data.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        "exr"
    } else if data.starts_with(b"\x89PNG") {
        "png"
    } else if data.starts_with(&[0xff, 0xd8]) {
        "jpg"
    } else {
        "hdr"
    };
    let path = common::file_with(data, ext);
    let _ = mirrorbake_assets::load_env(path.to_str().unwrap());
});
