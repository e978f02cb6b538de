//! Headless GPU renders against mirrorbake-render's CPU renderer (`Scene::render`) on the
//! built-in teapot with a real bake and the built-in `city` environment, rotated: masked PSNR
//! (mirrorbake-render's `compare`, tone-mapped 8-bit) ≥ 40 dB per GPU mode, the SPEC's bar;
//! hybrid with both flags, and the WGSL direction-mask test against the CPU's query by query.

mod common;

use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::{dirs::SampleLayout, env::EnvMap, glam::Vec3, mesh::Mesh, mode::Mode, table::BakeParams, table::Table, view::View, visibility::DirectionMasks};
use mirrorbake_core::material::Material;
use mirrorbake_render::modes::hybrid::HybridFlag;
use std::sync::OnceLock;

/// The teapot baked once per test binary. A coarse 8 × 8 sample layout keeps the bake to
/// seconds; the lookup code paths are the same as with the paper's 16 × 16.
fn scene() -> &'static (Mesh, Table, EnvMap) {
    static SCENE: OnceLock<(Mesh, Table, EnvMap)> = OnceLock::new();
    SCENE.get_or_init(|| {
        let mesh = mirrorbake_assets::builtin_mesh("teapot").expect("built-in teapot");
        let params = BakeParams { layout: SampleLayout::LatLong { azimuths: 8, rings: 8 }, ..BakeParams::paper() };
        let table = bake(&mesh, &params, &BakeOptions::default()).expect("bake").table;
        let env = mirrorbake_assets::load_env("city").expect("built-in city");
        (mesh, table, env)
    })
}

/// The teapot's direction masks, computed once by the CPU (mirrorbake-bake's visibility pass).
fn masks() -> &'static DirectionMasks {
    static MASKS: OnceLock<DirectionMasks> = OnceLock::new();
    MASKS.get_or_init(|| {
        let (mesh, _, env) = scene();
        mirrorbake_render::Scene::new(mesh.clone(), None, env.clone()).expect("scene").direction_masks().clone()
    })
}

fn check(mode: Mode, spp: u32) {
    check_flag(mode, spp, HybridFlag::Conservative);
}

/// `flag` picks hybrid's flag on both renderers: the GPU one is handed the CPU's masks for the
/// conservative flag, none for the table flag (it then reads the table).
fn check_flag(mode: Mode, spp: u32, flag: HybridFlag) {
    check_with(mode, spp, flag, Material::Mirror);
}

/// As [`check_flag`], the object `material` on both renderers (docs/metals.md).
fn check_with(mode: Mode, spp: u32, flag: HybridFlag, material: Material) {
    let flag_name = if flag == HybridFlag::TableSamples { "_table_flag" } else { "" };
    let metal = if material.is_mirror() { String::new() } else { format!("_{material}") };
    let name = format!("teapot_{}{flag_name}{metal}_{spp}spp_matches_cpu_renderer", mode.name().replace('-', "_"));
    let (mesh, table, env) = scene();
    let Some(mut gpu) = common::renderer_or_skip(&name, mesh, Some(table), env) else {
        return;
    };
    let mut cpu = mirrorbake_render::Scene::new(mesh.clone(), Some(table.clone()), env.clone()).expect("scene");
    cpu.hybrid_flag = flag;
    cpu.material = material;
    gpu.material = material;
    if mode == Mode::Hybrid && flag == HybridFlag::Conservative {
        gpu.set_direction_masks(masks()).expect("masks fit the mesh");
    }
    let view = View {
        camera: mirrorbake_render::auto_camera(mesh, 40.0),
        width: 128,
        height: 128,
        spp,
        max_bounces: table.header.params.max_bounces,
        exposure: 0.0,
        env_rotate_deg: 30.0,
    };
    let reference = cpu.render(mode, &view).expect("cpu render");
    let (image, counts) = gpu.render_counted(mode, &view).expect("gpu render");
    if mirrorbake_gpu::hybrid::traces(mode) {
        // The GPU counts what the CPU counts: samples on the object, traced, and their rays
        // (rasterization and ray casting may disagree on a few silhouette and edge pixels)
        let cpu = &reference.stats;
        println!("{name}: GPU {counts:?}, CPU object {} traced {} rays {}", cpu.object_samples, cpu.traced_samples, cpu.secondary_rays);
        let close = |g: u64, c: u64| (g as f64 - c as f64).abs() <= 0.01 * c as f64 + 2.0;
        assert!(cpu.traced_samples > 100, "the view should trace some pixels");
        if mode == Mode::Raytrace {
            assert_eq!(counts.traced_samples, counts.object_samples, "raytrace traces every object sample");
        }
        assert!(close(counts.object_samples, cpu.object_samples), "object samples: GPU {counts:?}, CPU {}", cpu.object_samples);
        assert!(close(counts.traced_samples, cpu.traced_samples), "traced samples: GPU {counts:?}, CPU {}", cpu.traced_samples);
        assert!(close(counts.secondary_rays, cpu.secondary_rays), "secondary rays: GPU {counts:?}, CPU {}", cpu.secondary_rays);
    } else {
        assert_eq!(counts, mirrorbake_gpu::TraceCounts::default(), "only hybrid and raytrace trace");
    }
    let metrics = mirrorbake_render::compare::compare(&image, &reference.image, Some(&reference.mask), view.exposure).expect("compare");
    let masked = metrics.psnr_masked_db.expect("the teapot covers pixels");
    let pass = masked >= 40.0;
    println!("{name}: masked PSNR {masked:.1} dB, whole {:.1} dB: {}", metrics.psnr_db, if pass { "PASS" } else { "FAIL" });
    if !pass {
        common::write_failure_images(&name, &image, &reference.image);
    }
    assert!(pass, "{name}: masked PSNR {masked:.1} dB < 40 dB");
}

#[test]
fn envmap_matches_cpu_renderer_on_the_teapot() {
    check(Mode::Envmap, 1);
}

#[test]
fn table_vertex_matches_cpu_renderer_on_the_teapot() {
    check(Mode::TableVertex, 1);
}

#[test]
fn table_pixel_matches_cpu_renderer_on_the_teapot() {
    check(Mode::TablePixel, 1);
}

#[test]
fn table_pixel_with_3_spp_matches_cpu_renderer_on_the_teapot() {
    // 3 spp: a partial last row of strata (View::pixel_offsets)
    check(Mode::TablePixel, 3);
}

#[test]
fn hybrid_matches_cpu_renderer_on_the_teapot() {
    // The conservative flag (the triangle side's direction mask at the mirror direction) and
    // the mirror paths through the WGSL BVH against mirrorbake-render's Hybrid, and the same
    // share traced
    check(Mode::Hybrid, 1);
}

#[test]
fn hybrid_with_the_table_flag_matches_cpu_renderer_on_the_teapot() {
    // Round one's flag (back face, r below the triangle, any corner cell with k ≠ 1)
    check_flag(Mode::Hybrid, 1, HybridFlag::TableSamples);
}

#[test]
fn the_wgsl_direction_mask_test_equals_the_cpu_query_for_query() {
    // The flag itself, away from rasterization: 40,000 (triangle, side, direction) queries,
    // directions spread over the sphere and concentrated in each side's hemisphere, where the
    // masks have their partial cells. GPU and CPU must agree on every one.
    let (mesh, table, env) = scene();
    let Some(mut gpu) = common::renderer_or_skip("the_wgsl_direction_mask_test_equals_the_cpu_query_for_query", mesh, Some(table), env) else {
        return;
    };
    assert!(!gpu.has_direction_masks());
    gpu.set_direction_masks(masks()).expect("masks fit the mesh");
    assert!(gpu.has_direction_masks() && gpu.direction_mask_bytes() as usize == masks().bytes());
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut unit = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let queries: Vec<(usize, usize, Vec3)> = (0..40_000)
        .map(|_| {
            let t = (unit() * mesh.triangle_count() as f64) as usize;
            let side = (unit() * 2.0) as usize;
            let n = mesh.face_normal(t) * if side == 1 { -1.0 } else { 1.0 };
            let z = 2.0 * unit() - 1.0;
            let phi = std::f64::consts::TAU * unit();
            let s = (1.0 - z * z).sqrt();
            let d = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32);
            // Half the queries into the side's hemisphere
            let d = if unit() < 0.5 && d.dot(n) < 0.0 { d - 2.0 * d.dot(n) * n } else { d };
            (t, side, d.normalize())
        })
        .collect();
    let on_gpu = gpu.probe_direction_masks(mesh, &queries).expect("probe");
    let on_cpu: Vec<bool> = queries.iter().map(|&(t, side, r)| masks().may_hit(mesh, t, side, r)).collect();
    let hits = on_cpu.iter().filter(|&&h| h).count();
    let differ: Vec<usize> = (0..queries.len()).filter(|&i| on_gpu[i] != on_cpu[i]).collect();
    println!("mask probe: {} queries, {hits} may hit on the CPU, {} differ", queries.len(), differ.len());
    assert!(hits > 2_000 && hits < 38_000, "the queries must exercise both answers: {hits}");
    assert!(differ.is_empty(), "{} queries differ, first: {:?}", differ.len(), differ.iter().take(5).map(|&i| (queries[i], on_cpu[i])).collect::<Vec<_>>());
}

#[test]
fn raytrace_matches_cpu_renderer_on_the_teapot() {
    // hybrid's passes with every pixel flagged against mirrorbake-render's Raytrace
    check(Mode::Raytrace, 1);
}

#[test]
fn hybrid_with_4_spp_matches_cpu_renderer_on_the_teapot() {
    // Sub-pixel passes: the trace pass rebuilds each pass's camera ray from its offset
    check(Mode::Hybrid, 4);
}

#[test]
fn real_table_lookup_matches_the_core() {
    // The WGSL lookup on the real bake: every group and its radiance, at random views
    let (mesh, table, env) = scene();
    let Some(gpu) = common::renderer_or_skip("real_table_lookup_matches_the_core", mesh, Some(table), env) else {
        return;
    };
    let baked = mirrorbake_core::table::BakedMesh::new(mesh.clone(), table.clone(), "teapot bake").expect("fits");
    let stats = common::compare_lookups(&gpu, &baked, env, 20_000, 0x5eed);
    println!("real table: {stats}");
    assert!(stats.self_reflecting > 100, "the teapot must self-reflect somewhere: {stats}");
    assert!(stats.failures.is_empty(), "{} mismatches, first: {:#?}", stats.failures.len(), &stats.failures[..stats.failures.len().min(10)]);
    assert!(stats.worst_radiance < 2e-3, "{stats}");
}

#[test]
fn a_flag_only_table_drives_hybrid_alone() {
    // The 1-bit table flags exactly where the full one does: the same hybrid image, bit for bit;
    // the table modes, which need exit directions, are refused with a message
    let (mesh, table, env) = scene();
    let flags = table.to_flag_only();
    let (Some(full), Some(flag_only)) = (
        common::renderer_or_skip("a_flag_only_table_drives_hybrid_alone", mesh, Some(table), env),
        common::renderer_or_skip("a_flag_only_table_drives_hybrid_alone", mesh, Some(&flags), env),
    ) else {
        return;
    };
    let view = View { camera: mirrorbake_render::auto_camera(mesh, 40.0), width: 96, height: 96, spp: 1, max_bounces: table.header.params.max_bounces, exposure: 0.0, env_rotate_deg: 0.0 };
    let (a, ca) = full.render_counted(Mode::Hybrid, &view).expect("hybrid, full table");
    let (b, cb) = flag_only.render_counted(Mode::Hybrid, &view).expect("hybrid, flag-only table");
    assert_eq!(ca, cb, "the same pixels traced");
    assert!(ca.traced_samples > 0);
    assert!(a.pixels == b.pixels, "hybrid differs between the full and the flag-only table");
    for mode in [Mode::TableVertex, Mode::TablePixel] {
        let e = flag_only.render(mode, &view).unwrap_err().to_string();
        assert!(e.contains("flag-only") && e.contains(mode.name()), "{e}");
    }
}

#[test]
fn every_mode_with_gold_matches_cpu_renderer_on_the_teapot() {
    // The Fresnel term in every pass: envmap's one reflection, the table modes' first at the
    // fragment and F0^(k − 1) after it, every reflection of hybrid's and raytrace's paths
    let gold = Material::preset("gold").unwrap();
    for mode in [Mode::Envmap, Mode::TableVertex, Mode::TablePixel, Mode::Hybrid, Mode::Raytrace] {
        check_with(mode, 1, HybridFlag::Conservative, gold);
    }
}

#[test]
fn the_material_changes_between_frames() {
    // One renderer, the material switched live: copper, then the mirror again, bit for bit
    let (mesh, table, env) = scene();
    let Some(mut gpu) = common::renderer_or_skip("the_material_changes_between_frames", mesh, Some(table), env) else {
        return;
    };
    let view = View { camera: mirrorbake_render::auto_camera(mesh, 40.0), width: 64, height: 64, spp: 1, max_bounces: table.header.params.max_bounces, exposure: 0.0, env_rotate_deg: 0.0 };
    let mirror = gpu.render(Mode::TablePixel, &view).unwrap();
    gpu.material = Material::preset("copper").unwrap();
    let copper = gpu.render(Mode::TablePixel, &view).unwrap();
    gpu.material = Material::Mirror;
    let again = gpu.render(Mode::TablePixel, &view).unwrap();
    assert!(mirror.pixels == again.pixels && mirror.pixels != copper.pixels);
    // A reflectance in [0, 1] per channel: no pixel brightens; the object's pixels darken, blue
    // (copper's lowest reflectance) most
    let (mut darker, mut blue_ratio) = (0, 0.0f64);
    for (m, c) in mirror.pixels.iter().zip(&copper.pixels) {
        assert!(c.cmple(*m + 1e-5).all(), "mirror {m}, copper {c}");
        if c.max_element() < m.max_element() - 1e-4 {
            darker += 1;
            blue_ratio += (c.z / m.z.max(1e-6)) as f64;
        }
    }
    assert!(darker > 300, "{darker} object pixels darkened");
    assert!(blue_ratio / (darker as f64) < 0.75, "blue keeps {:.2} of the mirror's", blue_ratio / darker as f64);
}
