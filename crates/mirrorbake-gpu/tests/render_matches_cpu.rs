//! Headless GPU renders against a CPU reference, masked PSNR per mode (SPEC: ≥ 40 dB), at 128².

mod common;

use mirrorbake_core::{mode::Mode, table::BakedMesh};

fn check_mode(mode: Mode, spp: u32, min_masked_db: f64) {
    let name = format!("render_matches_cpu_{}_{spp}spp", mode.name().replace('-', "_"));
    let mesh = common::two_spheres();
    let table = common::synthetic_table(&mesh);
    let env = common::test_env(256);
    let Some(renderer) = common::renderer_or_skip(&name, &mesh, Some(&table), &env) else {
        return;
    };
    let baked = BakedMesh::new(mesh.clone(), table, "synthetic").expect("table fits mesh");
    let view = common::test_view(&mesh, 128, 128, spp);
    let gpu = renderer.render(mode, &view).expect("render");
    let (cpu, mask) = common::cpu_reference(&mesh, Some(&baked), &env, mode, &view);
    let masked = common::psnr_db(&gpu, &cpu, Some(&mask), 0.0);
    let whole = common::psnr_db(&gpu, &cpu, None, 0.0);
    let covered = mask.iter().filter(|&&m| m > 0.0).count();
    let pass = masked >= min_masked_db && whole >= min_masked_db - 5.0;
    println!("{name}: masked PSNR {masked:.1} dB over {covered} px, whole {whole:.1} dB: {}", if pass { "PASS" } else { "FAIL" });
    if !pass {
        common::write_failure_images(&name, &gpu, &cpu);
    }
    assert!(covered > 2000, "the object should cover much of the image");
    assert!(pass, "{name}: masked {masked:.1} dB, whole {whole:.1} dB (need {min_masked_db} dB masked)");
}

// Thresholds: the SPEC's 40 dB (masked), 35 dB over the whole image.
#[test]
fn envmap_matches_cpu_reference() {
    check_mode(Mode::Envmap, 1, 40.0);
}

#[test]
fn table_vertex_matches_cpu_reference() {
    check_mode(Mode::TableVertex, 1, 40.0);
}

#[test]
fn table_pixel_matches_cpu_reference() {
    check_mode(Mode::TablePixel, 1, 40.0);
}

#[test]
fn modes_without_a_table_are_refused_with_a_message() {
    let mesh = common::two_spheres();
    let env = common::test_env(64);
    let Some(renderer) = common::renderer_or_skip("modes_without_a_table_are_refused_with_a_message", &mesh, None, &env) else {
        return;
    };
    let view = common::test_view(&mesh, 32, 32, 1);
    let e = renderer.render(Mode::TablePixel, &view).unwrap_err().to_string();
    assert!(e.contains("table-pixel") && e.contains("table"), "{e}");
    let e = renderer.render(Mode::Hybrid, &view).unwrap_err().to_string();
    assert!(e.contains("hybrid") && e.contains("table") && e.contains("masks"), "{e}");
    // raytrace needs no table
    assert!(renderer.render(Mode::Envmap, &view).is_ok());
    assert!(renderer.render(Mode::Raytrace, &view).is_ok());
}

#[test]
fn spp_averages_stratified_passes_like_the_cpu() {
    check_mode(Mode::Envmap, 4, 40.0);
}
