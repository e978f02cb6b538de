//! `raytrace` against an independent renderer: every scene of `../shared/reference/scenes.json`
//! (Mitsuba 3, ≥ 4096 spp, the same conventions). We render at half resolution with 64 spp and
//! compare with the reference box-downsampled 2 × 2, which is the same box filter over the same
//! pixel area; without `../shared` the test is skipped with a message naming the path.

use mirrorbake_core::camera::Camera;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::image::RgbImage;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::view::View;
use mirrorbake_render::{compare::compare, Scene};
use std::path::PathBuf;

mod common;
use common::downsample2;

/// One scene of `scenes.json`: its name, mesh, environment and camera at `width` × `height`.
struct RefScene {
    name: String,
    mesh: mirrorbake_core::mesh::Mesh,
    env: mirrorbake_core::env::EnvMap,
    camera: Camera,
    width: u32,
    height: u32,
    max_bounces: u8,
    image: PathBuf,
    mask: PathBuf,
}

fn reference_scenes(root: &std::path::Path) -> Vec<RefScene> {
    let scenes: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root.join("reference/scenes.json")).unwrap()).unwrap();
    scenes["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let v3 = |k: &str| {
                let a = s["camera"][k].as_array().unwrap();
                Vec3::new(a[0].as_f64().unwrap() as f32, a[1].as_f64().unwrap() as f32, a[2].as_f64().unwrap() as f32)
            };
            RefScene {
                name: s["name"].as_str().unwrap().to_string(),
                mesh: mirrorbake_assets::load_mesh(root.join(s["mesh"].as_str().unwrap()).to_str().unwrap()).unwrap(),
                env: mirrorbake_assets::load_env(root.join(s["env"].as_str().unwrap()).to_str().unwrap()).unwrap(),
                camera: Camera { origin: v3("origin"), target: v3("target"), up: v3("up"), fov_y_deg: s["camera"]["vfov"].as_f64().unwrap() as f32 },
                width: s["width"].as_u64().unwrap() as u32,
                height: s["height"].as_u64().unwrap() as u32,
                max_bounces: s["max_reflections"].as_u64().unwrap() as u8,
                image: root.join(s["image"].as_str().unwrap()),
                mask: root.join(s["mask"].as_str().unwrap()),
            }
        })
        .collect()
}

#[test]
fn raytrace_matches_the_independent_reference_renders() {
    let Some(root) = common::shared("scenes.json") else { return };
    let mut failures = vec![];
    for s in reference_scenes(&root) {
        let name = s.name.as_str();
        let (w, h) = (s.width, s.height);
        let view = View { camera: s.camera, width: w / 2, height: h / 2, spp: 64, max_bounces: s.max_bounces, exposure: 0.0, env_rotate_deg: 0.0 };
        let scene = Scene::new(s.mesh, None, s.env).unwrap();
        let out = scene.render(Mode::Raytrace, &view).unwrap();
        let reference = downsample2(&mirrorbake_assets::read_image(&s.image).unwrap());
        let (_, _, mask) = mirrorbake_assets::read_mask(&s.mask).unwrap();
        let mask_img = RgbImage { width: w, height: h, pixels: mask.iter().map(|&m| Vec3::splat(m)).collect() };
        let mask: Vec<f32> = downsample2(&mask_img).pixels.iter().map(|p| p.x).collect();
        let m = compare(&out.image, &reference, Some(&mask), 0.0).unwrap();
        let psnr = m.psnr_masked_db.unwrap();
        // Our own mask must agree with the reference's coverage.
        let coverage_err = out.mask.iter().zip(&mask).map(|(a, b)| (a - b).abs() as f64).sum::<f64>() / mask.iter().map(|&b| b as f64).sum::<f64>();
        // Bounds: the SPEC's noise figures at 256 spp (≈ 34 dB on teapot × studio K = 8, ≈ 50 dB on
        // the others) less ~6 dB for 64 spp, less a ~3 dB margin. Measured here (2026-12-13):
        // studio_k1 41.4, studio_k8 29.0, spout_city 46.2, bunny_k1 52.2, bunny_k8 48.4 dB.
        // Studio's tiny, very bright lights make its scenes the noisiest.
        let bound = match name {
            "teapot_studio_k8" => 26.0,
            "teapot_studio_k1" => 38.0,
            _ => 43.0,
        };
        println!("{name}: masked PSNR {psnr:.2} dB (bound {bound}), FLIP {:.4}, coverage error {:.4}: {}", m.flip_masked.unwrap(), coverage_err, if psnr >= bound { "PASS" } else { "FAIL" });
        if psnr < bound || coverage_err > 0.01 {
            failures.push(name.to_string());
        }
    }
    assert!(failures.is_empty(), "failed: {failures:?}");
}

/// Hybrid (the conservative flag, its masks computed from the mesh) against `raytrace` with the
/// same samples on every K ≥ 2 scene: it must miss nothing (every untraced sample is traced
/// anyway and checked), so the images agree to rounding (≥ 60 dB), while tracing at most 35 % of
/// the object's samples on the teapot.
#[test]
fn hybrid_matches_raytrace_on_the_reference_scenes() {
    let Some(root) = common::shared("scenes.json") else { return };
    let mut failures = vec![];
    for s in reference_scenes(&root).into_iter().filter(|s| s.max_bounces >= 2) {
        let view = View { camera: s.camera, width: s.width / 4, height: s.height / 4, spp: 2, max_bounces: s.max_bounces, exposure: 0.0, env_rotate_deg: 0.0 };
        let mut scene = Scene::new(s.mesh, None, s.env).unwrap();
        scene.audit_misses = true;
        let hybrid = scene.render(Mode::Hybrid, &view).unwrap();
        let raytrace = scene.render(Mode::Raytrace, &view).unwrap();
        let m = compare(&hybrid.image, &raytrace.image, Some(&raytrace.mask), 0.0).unwrap();
        let psnr = m.psnr_masked_db.unwrap_or(f64::INFINITY);
        let st = &hybrid.stats;
        let traced = st.traced_samples as f64 / st.object_samples as f64;
        let missed = st.missed_samples.unwrap();
        let max_traced = if s.name.starts_with("teapot") { 0.35 } else { 1.0 };
        println!("{}: hybrid traced {:.1} % of {} object samples, missed {missed}, {psnr:.1} dB vs raytrace", s.name, 100.0 * traced, st.object_samples);
        if missed != 0 || psnr < 60.0 || traced > max_traced || st.object_samples < 1000 {
            failures.push(s.name);
        }
    }
    assert!(failures.is_empty(), "failed: {failures:?}");
}
