//! Structure-aware: a tiny mesh built from the input (degenerate, duplicate and collinear
//! triangles, huge and tiny coordinates) is baked and rendered in every mode. Invariants:
//! every k is trapped or in 1..=K, the image has no NaN or infinity, and a second bake gives
//! the same bytes (determinism). Any of the library's errors is fine; a panic is not.
#![no_main]
#[path = "common.rs"]
mod common;
use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::dirs::SampleLayout;
use mirrorbake_core::env::EnvMap;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::{BakeParams, TRAPPED};
use mirrorbake_core::view::View;
use mirrorbake_render::{auto_camera, Scene};

/// A coordinate: mostly small integers (so duplicates and collinear points are common), with
/// the extremes that break careless arithmetic.
#[derive(Arbitrary, Debug)]
enum Coord {
    Small(i8),
    Scaled(i8, u8),
    Huge(bool),
    Tiny(bool),
    Raw(f32),
}

impl Coord {
    fn value(&self) -> f32 {
        match *self {
            Coord::Small(i) => i as f32 / 4.0,
            Coord::Scaled(i, e) => i as f32 * 2f32.powi(e as i32 % 64 - 32),
            Coord::Huge(neg) => if neg { -1e30 } else { 1e30 },
            Coord::Tiny(neg) => if neg { -1e-30 } else { 1e-30 },
            Coord::Raw(f) => f,
        }
    }
}

#[derive(Arbitrary, Debug)]
struct Input {
    vertices: Vec<[Coord; 3]>,
    normals: Option<Vec<[Coord; 3]>>,
    triangles: Vec<[u8; 3]>,
    azimuths: u8,
    rings: u8,
    max_bounces: u8,
}

fuzz_target!(|input: Input| {
    common::init();
    // Bound the work per input: ≤ 16 vertices, ≤ 24 triangles, ≤ 8 × 8 + 1 samples, K ≤ 6
    let positions: Vec<Vec3> = input.vertices.iter().take(16).map(|c| Vec3::new(c[0].value(), c[1].value(), c[2].value())).collect();
    if positions.is_empty() {
        return;
    }
    let n = positions.len();
    let normals = input.normals.map(|ns| ns.iter().cycle().take(n).map(|c| Vec3::new(c[0].value(), c[1].value(), c[2].value())).collect::<Vec<_>>());
    let triangles: Vec<[u32; 3]> = input.triangles.iter().take(24).map(|t| t.map(|i| i as u32 % n as u32)).collect();
    let Ok(mesh) = Mesh::new("fuzz", positions, normals.filter(|v| v.len() == n), triangles) else { return };
    let params = BakeParams {
        layout: SampleLayout::LatLong { azimuths: 1 + input.azimuths as u32 % 8, rings: 1 + input.rings as u32 % 8 },
        max_bounces: 1 + input.max_bounces % 6,
        ..BakeParams::paper()
    };
    let options = BakeOptions { threads: Some(1), ..Default::default() };
    let Ok(first) = bake(&mesh, &params, &options) else { return };
    let table = first.table;
    assert!(table.k.iter().all(|&k| k == TRAPPED || (1..=params.max_bounces).contains(&k)), "k outside 1..=K");
    let second = bake(&mesh, &params, &options).expect("the same bake succeeds twice");
    assert!(second.table.to_bytes() == table.to_bytes(), "the bake is not deterministic");

    // Render every mode at 8 × 8 under a small synthetic environment
    let texels: Vec<Vec3> = (0..32).map(|i| Vec3::new(i as f32 / 31.0, 0.5, 1.0 - i as f32 / 31.0)).collect();
    let env = EnvMap::new("fuzz-env", 8, 4, texels).unwrap();
    let camera = auto_camera(&mesh, 40.0);
    let view = View { camera, width: 8, height: 8, spp: 1, max_bounces: params.max_bounces, exposure: 0.0, env_rotate_deg: 0.0 };
    let Ok(mut scene) = Scene::new(mesh, Some(table), env) else { return };
    scene.threads = Some(1);
    for mode in Mode::ALL {
        if let Ok(out) = scene.render(mode, &view) {
            assert!(out.image.pixels.iter().all(|p| p.is_finite()), "{mode:?}: a NaN or infinite pixel");
        }
    }
});
