//! Golden images: the demo view of the built-in teapot under the built-in `city` map, 128 × 128
//! at 4 spp, in every mode, compared with `tests/golden/<mode>.png` as masked PSNR (never bytes:
//! another machine's libm or FMA may move a few pixels by one level).
//!
//! `MIRRORBAKE_BLESS=1 cargo test -p mirrorbake-render --test golden` rewrites the references
//! (see `tests/golden/README.md`). On a failure the test writes
//! `target/test-output/<mode>-actual.png` and `<mode>-diff.png` (FLIP heatmap) and prints each
//! metric with PASS/FAIL.
//!
//! Independently of the references, the modes must rank as the method says against this run's
//! own `raytrace`: `hybrid` (traces wherever the table flags self-reflection) is far closer than
//! `table-pixel`, and `table-pixel` (shows self-reflection) closer than `envmap` (cannot).

use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::camera::Camera;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::image::RgbImage;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::BakeParams;
use mirrorbake_core::view::View;
use mirrorbake_render::compare::{compare, flip_heatmap, Metrics};
use mirrorbake_render::{RenderOutput, Scene};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Minimum masked PSNR against each reference, dB. All five were set on the blessing machine
/// (see tests/golden/README.md), where every mode reproduces its reference exactly (the PSNR cap):
/// the renderer is deterministic at any thread count. 40 dB is the floor the project asks of two
/// renderers that should agree (SPEC's GPU-vs-CPU bar): it admits one-level 8-bit differences on a
/// few percent of the pixels (a different libm or FMA moving a sample across a sample-cell or
/// silhouette edge) but fails any change to what a mode computes. The table modes sit at the same
/// floor as the others because the table is baked in the test, so a bake change shows up here too.
const TOLERANCE_DB: [(Mode, f64); 5] = [
    (Mode::Envmap, 40.0),      // set by: exact match on the blessing machine; floor from the brief
    (Mode::TableVertex, 40.0), // set by: exact match on the blessing machine; floor from the brief
    (Mode::TablePixel, 40.0),  // set by: exact match on the blessing machine; floor from the brief
    (Mode::Raytrace, 40.0),    // set by: exact match on the blessing machine; floor from the brief
    (Mode::Hybrid, 40.0),      // set by: exact match on the blessing machine; floor from the brief
];

/// The demo camera (`mirrorbake demo`, crates/mirrorbake-cli/src/cmd/demo.rs).
fn demo_view() -> View {
    let camera = Camera { origin: Vec3::new(1.6, 1.5, 3.3), target: Vec3::new(0.15, 0.1, 0.0), up: Vec3::Y, fov_y_deg: 35.0 };
    View { camera, width: 128, height: 128, spp: 4, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 }
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// `<target>/test-output`, where `<target>` honours CARGO_TARGET_DIR.
fn output_dir() -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    tmp.parent().unwrap_or(tmp).join("test-output")
}

/// Every mode's render of the demo view, made once for both tests.
fn render_all() -> &'static HashMap<Mode, RenderOutput> {
    static RENDERS: OnceLock<HashMap<Mode, RenderOutput>> = OnceLock::new();
    RENDERS.get_or_init(render_modes)
}

fn render_modes() -> HashMap<Mode, RenderOutput> {
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let env = mirrorbake_assets::load_env("city").unwrap();
    let table = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap().table;
    let scene = Scene::new(mesh, Some(table), env).unwrap();
    let view = demo_view();
    Mode::ALL.into_iter().map(|m| (m, scene.render(m, &view).unwrap())).collect()
}

fn masked_psnr(test: &RgbImage, reference: &RgbImage, mask: &[f32]) -> f64 {
    compare(test, reference, Some(mask), 0.0).unwrap().psnr_masked_db.expect("the demo view sees the teapot")
}

fn print_metrics(name: &str, m: &Metrics, min_db: f64, pass: bool) {
    println!(
        "{} {name:<13} masked PSNR {:6.2} dB (min {min_db:.1})  PSNR {:6.2} dB  SSIM {:.4}  FLIP {:.4}  masked px {:.0}",
        if pass { "PASS" } else { "FAIL" },
        m.psnr_masked_db.unwrap_or(f64::NAN),
        m.psnr_db,
        m.ssim,
        m.flip,
        m.masked_pixels.unwrap_or(0.0)
    );
}

#[test]
fn every_mode_matches_its_golden_image() {
    let renders = render_all();
    let bless = std::env::var("MIRRORBAKE_BLESS").is_ok_and(|v| v == "1");
    let mut failures = Vec::new();
    for (mode, min_db) in TOLERANCE_DB {
        let out = &renders[&mode];
        let path = golden_dir().join(format!("{}.png", mode.name()));
        if bless {
            std::fs::create_dir_all(golden_dir()).unwrap();
            mirrorbake_assets::write_image(&path, &out.image, 0.0).unwrap();
            println!("BLESSED {}", path.display());
            continue;
        }
        let reference = match mirrorbake_assets::read_image(&path) {
            Ok(r) => r,
            Err(e) => panic!("{e}: run with MIRRORBAKE_BLESS=1 to create the references"),
        };
        let m = compare(&out.image, &reference, Some(&out.mask), 0.0).unwrap();
        let psnr = m.psnr_masked_db.expect("the demo view sees the teapot");
        let pass = psnr >= min_db;
        print_metrics(mode.name(), &m, min_db, pass);
        if !pass {
            let dir = output_dir();
            std::fs::create_dir_all(&dir).unwrap();
            let actual = dir.join(format!("{}-actual.png", mode.name()));
            let diff = dir.join(format!("{}-diff.png", mode.name()));
            mirrorbake_assets::write_image(&actual, &out.image, 0.0).unwrap();
            let heat = flip_heatmap(&out.image, &reference, 0.0).unwrap();
            mirrorbake_assets::write_png_rgb8(&diff, heat.width, heat.height, &heat.data).unwrap();
            println!("     wrote {} and {}", actual.display(), diff.display());
            failures.push(format!("{}: {psnr:.2} dB < {min_db} dB", mode.name()));
        }
    }
    assert!(failures.is_empty(), "golden images differ: {}", failures.join("; "));
}

#[test]
fn modes_rank_against_raytrace_as_the_method_says() {
    let renders = render_all();
    let truth = &renders[&Mode::Raytrace];
    let mask = &truth.mask;
    // Every mode sees the same object: the coverage masks are equal.
    for (mode, out) in renders.iter() {
        assert_eq!(&out.mask, mask, "{mode}'s coverage mask differs from raytrace's");
    }
    let psnr = |m: Mode| masked_psnr(&renders[&m].image, &truth.image, mask);
    let (envmap, vertex, pixel, hybrid) = (psnr(Mode::Envmap), psnr(Mode::TableVertex), psnr(Mode::TablePixel), psnr(Mode::Hybrid));
    println!("masked PSNR vs raytrace: envmap {envmap:.2} dB, table-vertex {vertex:.2} dB, table-pixel {pixel:.2} dB, hybrid {hybrid:.2} dB");
    assert!(pixel > envmap, "table-pixel ({pixel:.2} dB) is not closer to raytrace than envmap ({envmap:.2} dB)");
    // "Much closer": hybrid traces every flagged sample, so it differs from raytrace only where
    // the table misses self-reflection; 10 dB is a tenth of table-pixel's squared error.
    assert!(hybrid > pixel + 10.0, "hybrid ({hybrid:.2} dB) is not much closer to raytrace than table-pixel ({pixel:.2} dB)");
}
