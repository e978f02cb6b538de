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

fn shared() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared");
    if p.join("reference/scenes.json").exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found (the shared reference renders)", p.join("reference/scenes.json").display());
        None
    }
}

fn downsample2(img: &RgbImage) -> RgbImage {
    let mut out = RgbImage::new(img.width / 2, img.height / 2);
    for y in 0..out.height {
        for x in 0..out.width {
            let s = img.get(2 * x, 2 * y) + img.get(2 * x + 1, 2 * y) + img.get(2 * x, 2 * y + 1) + img.get(2 * x + 1, 2 * y + 1);
            out.set(x, y, s * 0.25);
        }
    }
    out
}

#[test]
fn raytrace_matches_the_independent_reference_renders() {
    let Some(root) = shared() else { return };
    let scenes: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root.join("reference/scenes.json")).unwrap()).unwrap();
    let mut failures = vec![];
    for s in scenes["scenes"].as_array().unwrap() {
        let name = s["name"].as_str().unwrap();
        let v3 = |k: &str| {
            let a = s["camera"][k].as_array().unwrap();
            Vec3::new(a[0].as_f64().unwrap() as f32, a[1].as_f64().unwrap() as f32, a[2].as_f64().unwrap() as f32)
        };
        let camera = Camera { origin: v3("origin"), target: v3("target"), up: v3("up"), fov_y_deg: s["camera"]["vfov"].as_f64().unwrap() as f32 };
        let (w, h) = (s["width"].as_u64().unwrap() as u32, s["height"].as_u64().unwrap() as u32);
        let view = View { camera, width: w / 2, height: h / 2, spp: 64, max_bounces: s["max_reflections"].as_u64().unwrap() as u8, exposure: 0.0, env_rotate_deg: 0.0 };
        let mesh = mirrorbake_assets::load_mesh(root.join(s["mesh"].as_str().unwrap()).to_str().unwrap()).unwrap();
        let env = mirrorbake_assets::load_env(root.join(s["env"].as_str().unwrap()).to_str().unwrap()).unwrap();
        let scene = Scene::new(mesh, None, env).unwrap();
        let out = scene.render(Mode::Raytrace, &view).unwrap();
        let reference = downsample2(&mirrorbake_assets::read_image(&root.join(s["image"].as_str().unwrap())).unwrap());
        let (_, _, mask) = mirrorbake_assets::read_mask(&root.join(s["mask"].as_str().unwrap())).unwrap();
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
