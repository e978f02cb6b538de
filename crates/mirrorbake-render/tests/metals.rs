//! Metals in the CPU renderer: every reflection on the object multiplies by the conductor's
//! Fresnel term at its own angle. Two parallel plates (every bounce at the same angle) must give
//! F(cos)^n exactly, n read off mirror renders at K = 1, 2, …; the gold teapot against the
//! independent renderer (Mitsuba 3); hybrid equals raytrace for a metal too; the mirror's
//! images are unchanged by the material code.

use mirrorbake_core::camera::Camera;
use mirrorbake_core::env::EnvMap;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::material::Material;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::view::View;
use mirrorbake_render::Scene;

mod common;
use common::downsample2;

/// Two 4 × 4 plates at y = 0 and y = 0.2 facing each other: every path between them keeps
/// |d · n| = |d_y|.
fn plates() -> Mesh {
    let (a, h) = (2.0f32, 0.2f32);
    let p = vec![
        Vec3::new(-a, 0.0, -a),
        Vec3::new(a, 0.0, -a),
        Vec3::new(a, 0.0, a),
        Vec3::new(-a, 0.0, a),
        Vec3::new(-a, h, -a),
        Vec3::new(a, h, -a),
        Vec3::new(a, h, a),
        Vec3::new(-a, h, a),
    ];
    let n = vec![Vec3::Y, Vec3::Y, Vec3::Y, Vec3::Y, -Vec3::Y, -Vec3::Y, -Vec3::Y, -Vec3::Y];
    let t = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]];
    Mesh::new("plates", p, Some(n), t).unwrap()
}

fn white_env() -> EnvMap {
    EnvMap::new("white", 8, 4, vec![Vec3::ONE; 32]).unwrap()
}

fn plates_view(max_bounces: u8) -> View {
    View {
        camera: Camera { origin: Vec3::new(-1.9, 0.1, 0.0), target: Vec3::new(0.0, 0.1, 0.0), up: Vec3::Y, fov_y_deg: 40.0 },
        width: 40,
        height: 40,
        spp: 1,
        max_bounces,
        exposure: 0.0,
        env_rotate_deg: 0.0,
    }
}

#[test]
fn parallel_plates_reflect_fresnel_to_the_power_of_the_bounce_count() {
    let gold = Material::preset("gold").unwrap();
    let mut scene = Scene::new(plates(), None, white_env()).unwrap();
    // n per pixel: the smallest K at which the mirror's path leaves (white), from mirror renders
    let kmax = 8u8;
    let mirror: Vec<_> = (1..=kmax).map(|k| scene.render(Mode::Raytrace, &plates_view(k)).unwrap()).collect();
    scene.material = gold;
    let metal = scene.render(Mode::Raytrace, &plates_view(kmax)).unwrap();
    let rays = plates_view(kmax).camera.try_build(40, 40).unwrap();
    let mut seen = [0u32; 9];
    for i in 0..40 * 40 {
        if mirror[0].mask[i] == 0.0 {
            assert_eq!(metal.image.pixels[i], Vec3::ONE, "pixel {i} misses the plates: the environment");
            continue;
        }
        let Some(n) = (1..=kmax).find(|&k| mirror[k as usize - 1].image.pixels[i] == Vec3::ONE) else {
            assert_eq!(metal.image.pixels[i], Vec3::ZERO, "pixel {i}: trapped past K is black");
            continue;
        };
        seen[n as usize] += 1;
        let d = rays.direction((i % 40) as f32 + 0.5, (i / 40) as f32 + 0.5);
        let expected = gold.reflectance(d.y.abs()).powf(n as f32);
        let got = metal.image.pixels[i];
        assert!((got - expected).abs().max_element() < 2e-5 * n as f32, "pixel {i}, {n} bounces at cos {}: {got} vs {expected}", d.y.abs());
    }
    assert!(seen[1] > 20 && seen[2..].iter().filter(|&&c| c > 0).count() >= 3, "the view must see several bounce counts: {seen:?}");
}

/// The unit sphere in gold against its analytic image: every pixel ray meets the exact sphere,
/// reflects once about the exact normal (a convex object), and carries F(|d · n|) · L(r). The
/// renderer's tessellated sphere must agree; the same analytic image with F0 at every angle (a
/// wrong angle) must agree less, so the test sees where the Fresnel term is evaluated. The bound
/// is the mirror's own agreement with its analytic image (the tessellation's error), less 1 dB.
#[test]
fn a_gold_sphere_is_its_analytic_image() {
    let gold = Material::preset("gold").unwrap();
    let env = mirrorbake_assets::load_env("city").unwrap();
    let mut scene = Scene::new(mirrorbake_assets::builtin_mesh("sphere").unwrap(), None, env.clone()).unwrap();
    scene.material = gold;
    let view = View { camera: Camera { origin: Vec3::new(0.3, 0.8, 3.2), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 45.0 }, width: 96, height: 96, spp: 1, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 };
    let rays = view.camera.try_build(96, 96).unwrap();
    let blank = scene.render(Mode::Envmap, &view).unwrap().image;
    let (mut exact, mut f0_only, mut mirror) = (blank.clone(), blank.clone(), blank);
    let mut mask = vec![0.0f32; 96 * 96];
    for (i, m) in mask.iter_mut().enumerate() {
        let d = rays.direction((i % 96) as f32 + 0.5, (i / 96) as f32 + 0.5);
        let (o, b) = (rays.origin, rays.origin.dot(d));
        let disc = b * b - (o.length_squared() - 1.0);
        if disc <= 0.0 {
            continue;
        }
        let n = (o + (-b - disc.sqrt()) * d).normalize();
        let r = d - 2.0 * d.dot(n) * n;
        // Away from the silhouette, where the tessellation decides coverage
        *m = if d.dot(n).abs() > 0.05 { 1.0 } else { 0.0 };
        exact.pixels[i] = gold.reflectance(d.dot(n).abs()) * env.radiance(r);
        f0_only.pixels[i] = gold.f0() * env.radiance(r);
        mirror.pixels[i] = env.radiance(r);
    }
    let floor = {
        let out = scene.render_with(Mode::Envmap, &view, Material::Mirror).unwrap();
        mirrorbake_render::compare::compare(&out.image, &mirror, Some(&mask), 0.0).unwrap().psnr_masked_db.unwrap()
    };
    for mode in [Mode::Envmap, Mode::Raytrace, Mode::Hybrid] {
        let out = scene.render(mode, &view).unwrap();
        let good = mirrorbake_render::compare::compare(&out.image, &exact, Some(&mask), 0.0).unwrap().psnr_masked_db.unwrap();
        let wrong = mirrorbake_render::compare::compare(&out.image, &f0_only, Some(&mask), 0.0).unwrap().psnr_masked_db.unwrap();
        println!("gold sphere {mode:?}: {good:.2} dB against the analytic image, {wrong:.2} dB against F0 everywhere (the mirror: {floor:.2} dB)");
        assert!(good >= floor - 1.0 && good > wrong + 3.0, "{mode:?}: {good:.2} dB (F0 everywhere: {wrong:.2} dB, the mirror's floor {floor:.2} dB)");
    }
}

#[test]
fn hybrid_is_raytrace_and_the_mirror_is_unchanged() {
    let mesh = mirrorbake_assets::builtin_mesh("corner").unwrap();
    let env = mirrorbake_assets::load_env("city").unwrap();
    let table = mirrorbake_bake::bake(&mesh, &mirrorbake_core::table::BakeParams::try_new("coarse", 8).unwrap(), &Default::default()).unwrap().table;
    let mut scene = Scene::new(mesh.clone(), Some(table), env).unwrap();
    let view = View { camera: mirrorbake_render::auto_camera(&mesh, 40.0), width: 48, height: 48, spp: 2, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 };
    let mirror: Vec<_> = [Mode::Envmap, Mode::TablePixel, Mode::Raytrace].iter().map(|&m| scene.render(m, &view).unwrap().image).collect();
    scene.material = Material::preset("copper").unwrap();
    let h = scene.render(Mode::Hybrid, &view).unwrap();
    let r = scene.render(Mode::Raytrace, &view).unwrap();
    assert!(h.image.pixels == r.image.pixels, "hybrid with copper differs from raytrace");
    // The metal darkens and colours: every object pixel's green and blue fall below the mirror's
    let covered: Vec<usize> = (0..r.mask.len()).filter(|&i| r.mask[i] == 1.0 && mirror[2].pixels[i].max_element() > 0.05).collect();
    assert!(covered.len() > 200);
    for &i in &covered {
        let (m, c) = (mirror[2].pixels[i], r.image.pixels[i]);
        assert!(c.z < m.z && c.y < m.y && c.max_element() <= m.max_element() + 1e-6, "pixel {i}: mirror {m}, copper {c}");
    }
    // Back to the mirror: bit for bit what the mirror rendered before
    scene.material = Material::Mirror;
    for (j, &m) in [Mode::Envmap, Mode::TablePixel, Mode::Raytrace].iter().enumerate() {
        assert!(scene.render(m, &view).unwrap().image.pixels == mirror[j].pixels, "{m:?}");
    }
}

/// `raytrace` with gold against Mitsuba 3 (4096 spp) on teapot_gold_city_k8, as the mirror
/// scenes are checked (`reference.rs`: half resolution, 64 spp, 2 × 2 box), and every CPU mode's
/// figure printed for docs/metals.md.
#[test]
fn gold_raytrace_matches_the_independent_reference() {
    let Some(root) = common::shared("metal_scenes.json") else { return };
    let scenes: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root.join("reference/metal_scenes.json")).unwrap()).unwrap();
    for s in scenes["scenes"].as_array().unwrap() {
        let v3 = |v: &serde_json::Value| Vec3::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32, v[2].as_f64().unwrap() as f32);
        let cam = &s["camera"];
        let camera = Camera { origin: v3(&cam["origin"]), target: v3(&cam["target"]), up: v3(&cam["up"]), fov_y_deg: cam["vfov"].as_f64().unwrap() as f32 };
        let (w, h) = (s["width"].as_u64().unwrap() as u32, s["height"].as_u64().unwrap() as u32);
        let view = View { camera, width: w / 2, height: h / 2, spp: 64, max_bounces: s["max_reflections"].as_u64().unwrap() as u8, exposure: 0.0, env_rotate_deg: 0.0 };
        let mesh = mirrorbake_assets::load_mesh(root.join(s["mesh"].as_str().unwrap()).to_str().unwrap()).unwrap();
        let env = mirrorbake_assets::load_env(root.join(s["env"].as_str().unwrap()).to_str().unwrap()).unwrap();
        let mut scene = Scene::new(mesh, None, env).unwrap();
        scene.material = Material::conductor(v3(&s["metal"]["eta"]), v3(&s["metal"]["k"])).unwrap();
        let out = scene.render(Mode::Raytrace, &view).unwrap();
        let reference = mirrorbake_assets::read_image(&root.join(s["image"].as_str().unwrap())).unwrap();
        let reference = downsample2(&reference);
        let (_, _, mask) = mirrorbake_assets::read_mask(&root.join(s["mask"].as_str().unwrap())).unwrap();
        let mask_img = mirrorbake_core::image::RgbImage { width: w, height: h, pixels: mask.iter().map(|&m| Vec3::splat(m)).collect() };
        let mask: Vec<f32> = downsample2(&mask_img).pixels.iter().map(|p| p.x).collect();
        let m = mirrorbake_render::compare::compare(&out.image, &reference, Some(&mask), 0.0).unwrap();
        let psnr = m.psnr_masked_db.unwrap();
        // The mirror teapot × city scenes reach 46 dB (bound 43) at this sampling; gold is darker
        // and smoother, so the same bound holds
        println!("{}: gold raytrace masked PSNR {psnr:.2} dB, FLIP {:.4}", s["name"], m.flip_masked.unwrap());
        assert!(psnr >= 43.0, "{}: {psnr:.2} dB", s["name"]);
        // A mirror render of the same view is far from the gold reference: the test can fail
        scene.material = Material::Mirror;
        let mirror = scene.render(Mode::Raytrace, &View { spp: 4, ..view }).unwrap();
        let mm = mirrorbake_render::compare::compare(&mirror.image, &reference, Some(&mask), 0.0).unwrap();
        assert!(mm.psnr_masked_db.unwrap() < psnr - 10.0, "mirror {:.2} dB", mm.psnr_masked_db.unwrap());
    }
}

/// The table modes' later reflections with gold, three ways (docs/metals.md): (a) the exact RGB
/// throughput per k ≥ 2 sample (rebaked per material), (b) the material-independent mean cosine
/// of the later reflections (one byte per k ≥ 2 sample), (c) F0^(k − 1) (no data), each in
/// `table-pixel` against Mitsuba 3's gold teapot. Prints the figures of docs/metals.md:
/// `cargo test -p mirrorbake-render --test metals -- --nocapture later`.
#[test]
fn later_bounce_representations_on_the_gold_teapot() {
    use mirrorbake_render::modes::LaterBounces;
    let Some(root) = common::shared("metal_scenes.json") else { return };
    let scenes: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root.join("reference/metal_scenes.json")).unwrap()).unwrap();
    let s = &scenes["scenes"][0];
    let v3 = |v: &serde_json::Value| Vec3::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32, v[2].as_f64().unwrap() as f32);
    let cam = &s["camera"];
    let camera = Camera { origin: v3(&cam["origin"]), target: v3(&cam["target"]), up: v3(&cam["up"]), fov_y_deg: cam["vfov"].as_f64().unwrap() as f32 };
    let (w, h) = (s["width"].as_u64().unwrap() as u32, s["height"].as_u64().unwrap() as u32);
    let view = View { camera, width: w / 2, height: h / 2, spp: 16, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 };
    let mesh = mirrorbake_assets::load_mesh(root.join(s["mesh"].as_str().unwrap()).to_str().unwrap()).unwrap();
    let env = mirrorbake_assets::load_env(root.join(s["env"].as_str().unwrap()).to_str().unwrap()).unwrap();
    let gold = Material::conductor(v3(&s["metal"]["eta"]), v3(&s["metal"]["k"])).unwrap();
    let table = mirrorbake_bake::bake(&mesh, &mirrorbake_core::table::BakeParams::paper(), &Default::default()).unwrap().table;
    let later = mirrorbake_bake::later::later_bounces(&mesh, &table, &gold);
    let compact = table.encode(mirrorbake_core::table::Encoding::COMPACT).len();
    let mut scene = Scene::new(mesh, Some(table.clone()), env).unwrap();
    scene.material = gold;
    let reference = downsample2(&mirrorbake_assets::read_image(&root.join(s["image"].as_str().unwrap())).unwrap());
    let (_, _, mask) = mirrorbake_assets::read_mask(&root.join(s["mask"].as_str().unwrap())).unwrap();
    let mask_img = mirrorbake_core::image::RgbImage { width: w, height: h, pixels: mask.iter().map(|&m| Vec3::splat(m)).collect() };
    let mask: Vec<f32> = downsample2(&mask_img).pixels.iter().map(|p| p.x).collect();
    let db = |scene: &Scene, mode: Mode| {
        let out = scene.render(mode, &view).unwrap();
        let m = mirrorbake_render::compare::compare(&out.image, &reference, Some(&mask), 0.0).unwrap();
        (m.psnr_masked_db.unwrap(), m.flip_masked.unwrap(), out.image)
    };
    let envmap = db(&scene, Mode::Envmap).0;
    // The bytes (b) adds: one per k ≥ 2 sample, in sample order, zstd level 9 as the table's sections
    let kept: Vec<u8> = table.k.iter().zip(&later.mean_cos).filter(|(&k, _)| k >= 2).map(|(_, &c)| (c.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
    let b_bytes = zstd::encode_all(&kept[..], 9).unwrap().len();
    let mut results = vec![];
    for (name, model) in [
        ("(a) exact throughput", LaterBounces::Throughput(std::sync::Arc::new(later.throughput.clone()))),
        ("(b) mean cosine", LaterBounces::mean_cosine(&later.mean_cos)),
        ("(c) F0^(k-1)", LaterBounces::F0Power),
    ] {
        scene.later_bounces = model;
        let (psnr, flip, image) = db(&scene, Mode::TablePixel);
        println!("gold table-pixel {name}: masked PSNR {psnr:.2} dB, FLIP {flip:.4}");
        results.push((psnr, image));
    }
    println!("gold envmap {envmap:.2} dB; compact table {compact} bytes; (a) 6 bytes (3 × f16) per k ≥ 2 sample per material = {} raw; (b) {} bytes raw, {b_bytes} zstd (+{:.1} %)", 6 * kept.len(), kept.len(), 100.0 * b_bytes as f64 / compact as f64);
    // Each against (a) itself: the error of the throughput alone, the lookup's shared
    for (name, i) in [("(b)", 1), ("(c)", 2)] {
        let m = mirrorbake_render::compare::compare(&results[i].1, &results[0].1, Some(&mask), 0.0).unwrap();
        println!("gold table-pixel {name} against (a): masked PSNR {:.2} dB, FLIP {:.4}", m.psnr_masked_db.unwrap(), m.flip_masked.unwrap());
    }
    // Every representation beats environment mapping; the exact one differs from the others
    for (psnr, _) in &results {
        assert!(*psnr > envmap + 3.0, "{psnr:.2} vs envmap {envmap:.2}");
    }
    assert!(results[0].1.pixels != results[2].1.pixels);
    // The goal that picked the default: F0^(k − 1), material independent and free, within
    // 0.5 dB of the exact throughput against the reference
    assert!(results[2].0 >= results[0].0 - 0.5, "(c) {:.2} dB vs (a) {:.2} dB", results[2].0, results[0].0);
}

