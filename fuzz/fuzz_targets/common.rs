//! What every target shares: the small limits every target runs under (so an allocation past
//! them is a bug libFuzzer's -malloc_limit_mb catches), the temporary file that the path-based
//! public readers (`load_mesh`, `load_env`) read, and one function per reader target that feeds
//! it one input and checks what it returns (a panic or a failed assertion is the bug).
//!
//! The same file is compiled into three drivers: the cargo-fuzz targets here, the regression
//! replay (`crates/mirrorbake-assets/tests/fuzz_regressions.rs`) and the stable-Rust mutation
//! smoke test (`crates/mirrorbake-assets/tests/fuzz_smoke.rs`), so all three hold the readers
//! to the same invariants. It uses only `mirrorbake-core`, `mirrorbake-assets` and std.
#![allow(dead_code)] // each target uses its own part

use mirrorbake_assets::scene_file::{SceneFile, SceneFormat, ViewOverrides};
use mirrorbake_core::camera::Camera;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::limits::{self, Limits};
use mirrorbake_core::table::{ExitEncoding, Table, FLAGGED, TRAPPED};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Once;

/// The limits every target runs under.
pub const LIMITS: Limits = Limits { max_image_pixels: 1 << 20, max_mesh_vertices: 1 << 20, max_mesh_triangles: 1 << 20, max_table_samples: 1 << 22 };

pub fn init() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| limits::set(LIMITS));
}

/// Writes `data` to a file with extension `ext`, one per process and thread (the test drivers
/// run readers on several threads), and returns its path.
pub fn file_with(data: &[u8], ext: &str) -> PathBuf {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    thread_local!(static SLOT: usize = NEXT.fetch_add(1, Ordering::Relaxed));
    let dir = if std::path::Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
    let path = dir.join(format!("mirrorbake-fuzz-{}-{}.{ext}", std::process::id(), SLOT.with(|s| *s)));
    std::fs::write(&path, data).expect("the fuzz input can be written to a temporary file");
    path
}

/// The extension `load_mesh` is given for a `mesh_gltf` input.
pub fn gltf_ext(data: &[u8]) -> &'static str {
    if data.starts_with(b"glTF") {
        "glb"
    } else {
        "gltf"
    }
}

/// The extension `load_env` is given for an `env_image` input, by its magic.
pub fn env_ext(data: &[u8]) -> &'static str {
    if data.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        "exr"
    } else if data.starts_with(b"\x89PNG") {
        "png"
    } else if data.starts_with(&[0xff, 0xd8]) {
        "jpg"
    } else {
        "hdr"
    }
}

/// `load_mesh` on a file with extension `ext`: a mesh or an error.
pub fn mesh(data: &[u8], ext: &str) -> Result<String, String> {
    let path = file_with(data, ext);
    mirrorbake_assets::load_mesh(path.to_str().expect("a UTF-8 temporary path")).map(|m| format!("{} vertices", m.vertex_count())).map_err(|e| e.to_string())
}

/// `load_env` on a file with the extension its magic says: an environment map or an error.
pub fn env_image(data: &[u8]) -> Result<String, String> {
    let path = file_with(data, env_ext(data));
    mirrorbake_assets::load_env(path.to_str().expect("a UTF-8 temporary path")).map(|_| "an environment map".to_string()).map_err(|e| e.to_string())
}

/// `Table::from_bytes` (every version and encoding): a table or an error. A table it accepts
/// re-encodes to bytes that read back to the same k (and exits, lat-long16).
pub fn table(data: &[u8]) -> Result<String, String> {
    let table = Table::from_bytes("fuzz.mbt", data).map_err(|e| e.to_string())?;
    let again = Table::from_bytes("re-encoded", &table.to_bytes()).unwrap_or_else(|e| panic!("a table we read does not re-encode to a readable file: {e}"));
    assert_eq!(again.k, table.k, "the re-encoded table has other k");
    if !table.is_flag_only() && table.header.encoding().exits == ExitEncoding::LatLong16 {
        assert_eq!(again.exit, table.exit, "the re-encoded table has other exits");
    }
    Ok(format!("a table of {} samples", table.k.len()))
}

/// As [`table`], on the input with its length field and checksum made right
/// (`mirrorbake_core::table::reseal`), so mutations reach the fields and the payload.
pub fn table_crc(data: &[u8]) -> Result<String, String> {
    let mut bytes = data.to_vec();
    mirrorbake_core::table::reseal(&mut bytes);
    table(&bytes)
}

/// `read_baked_glb`: a mesh and table or an error; a table it returns has every k trapped,
/// flagged or at most K, and vertices × samples entries.
pub fn baked_glb(data: &[u8]) -> Result<String, String> {
    let (mesh, table) = mirrorbake_assets::baked_glb::read_baked_glb("fuzz.glb", data).map_err(|e| e.to_string())?;
    let k_max = table.header.params.max_bounces;
    assert!(table.k.iter().all(|&k| k == TRAPPED || k == FLAGGED || k <= k_max), "a k past K = {k_max}");
    assert_eq!(table.k.len(), mesh.vertex_count() * table.sample_count(), "the table's size is not vertices × samples");
    assert_eq!(table.exit.len(), table.k.len(), "exits and k differ in length");
    Ok(format!("{} vertices, {} samples", mesh.vertex_count(), table.k.len()))
}

/// As [`baked_glb`], on the input with its GLB lengths, checksums and mesh fingerprint made
/// right (`mirrorbake_assets::baked_glb::reseal_baked_glb`), so mutations reach the table's
/// decoding.
pub fn baked_glb_crc(data: &[u8]) -> Result<String, String> {
    match mirrorbake_assets::baked_glb::reseal_baked_glb(data) {
        Some(sealed) => baked_glb(&sealed),
        None => baked_glb(data),
    }
}

/// A scene file, as JSON and as TOML (`SceneFile::parse`), and the view it resolves to
/// (`SceneFile::view`) with no flags over it: a view or an error. A view it returns can be
/// rendered: 1..=16384 pixels a side, spp ≥ 1, K in 1..=255, finite numbers, a camera that
/// builds.
pub fn scene_file(data: &[u8]) -> Result<String, String> {
    let text = std::str::from_utf8(data).map_err(|e| format!("not UTF-8: {e}"))?;
    let auto = |fov: f32| Camera { origin: Vec3::new(0.5, 0.35, 0.8) * 4.0, target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: fov };
    let mut results = Vec::new();
    for format in [SceneFormat::Json, SceneFormat::Toml] {
        let r = SceneFile::parse("fuzz.scene", text, format).map_err(|e| format!("{e}: {}", std::error::Error::source(&e).map(|s| s.to_string()).unwrap_or_default())).and_then(|file| {
            if let Some(mode) = &file.mode {
                let _ = mode.parse::<mirrorbake_core::mode::Mode>();
            }
            file.view(&ViewOverrides::default(), auto).map_err(|e| e.to_string())
        });
        if let Ok(view) = &r {
            assert!((1..=16384).contains(&view.width) && (1..=16384).contains(&view.height), "a view of {}x{}", view.width, view.height);
            assert!(view.spp >= 1 && view.max_bounces >= 1, "spp {} K {}", view.spp, view.max_bounces);
            assert!(view.exposure.is_finite() && view.env_rotate_deg.is_finite(), "exposure {} rotation {}", view.exposure, view.env_rotate_deg);
            assert!(view.camera.try_build(view.width, view.height).is_ok(), "a view whose camera does not build: {:?}", view.camera);
        }
        results.push(r.map(|v| format!("{:?} {}x{}", format, v.width, v.height)));
    }
    match results.iter().find(|r| r.is_ok()) {
        Some(ok) => ok.clone(),
        None => Err(results.into_iter().filter_map(Result::err).collect::<Vec<_>>().join("; ")),
    }
}

pub fn mesh_obj(data: &[u8]) -> Result<String, String> {
    mesh(data, "obj")
}
pub fn mesh_ply(data: &[u8]) -> Result<String, String> {
    mesh(data, "ply")
}
pub fn mesh_stl(data: &[u8]) -> Result<String, String> {
    mesh(data, "stl")
}
pub fn mesh_gltf(data: &[u8]) -> Result<String, String> {
    mesh(data, gltf_ext(data))
}

/// A reader target's function: one input in, what it read or why not out.
pub type Reader = fn(&[u8]) -> Result<String, String>;

/// Every reader target, by name (`bake_render`, structure-aware, is apart).
pub const TARGETS: [(&str, Reader); 10] = [
    ("mesh_obj", mesh_obj),
    ("mesh_ply", mesh_ply),
    ("mesh_stl", mesh_stl),
    ("mesh_gltf", mesh_gltf),
    ("baked_glb", baked_glb),
    ("baked_glb_crc", baked_glb_crc),
    ("table", table),
    ("table_crc", table_crc),
    ("env_image", env_image),
    ("scene_file", scene_file),
];
