//! `hybrid` with the conservative flag never misses: on generated meshes of several kinds (thin
//! fins, concave folds, a coarse and a fine tessellation of one surface, flat shading), every
//! camera sample the flag leaves untraced is traced anyway (`audit_misses`) and none reflects on
//! the object again; the image is then the ray-traced one. The table flag, audited the same way,
//! does miss on the same meshes, which shows the audit can fail.

use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::camera::Camera;
use mirrorbake_core::env::EnvMap;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::BakeParams;
use mirrorbake_core::view::View;
use mirrorbake_render::modes::hybrid::HybridFlag;
use mirrorbake_render::Scene;

/// A smooth environment with structure in every direction, so a wrong pixel shows.
fn env() -> EnvMap {
    let (w, h) = (64, 32);
    let texels = (0..h)
        .flat_map(|j| {
            (0..w).map(move |i| {
                Vec3::new(
                    1.0 + (i as f32 * 0.3).sin(),
                    1.0 + (j as f32 * 0.4).cos(),
                    0.5 + 0.01 * (i + j) as f32,
                )
            })
        })
        .collect();
    EnvMap::new("test", w, h, texels).unwrap()
}

/// z = a sin(k x) cos(k y) over [-1, 1]², an n × n grid: folds and saddles everywhere.
fn corrugated(n: usize, flat: bool) -> Mesh {
    let height = |x: f32, y: f32| 0.25 * (3.0 * x).sin() * (3.0 * y).cos();
    let p = |i: usize, j: usize| {
        let (x, y) = (
            2.0 * i as f32 / n as f32 - 1.0,
            2.0 * j as f32 / n as f32 - 1.0,
        );
        Vec3::new(x, height(x, y), y)
    };
    let (mut pos, mut tris) = (vec![], vec![]);
    if flat {
        // Every triangle its own three vertices: flat normals
        for j in 0..n {
            for i in 0..n {
                for t in [
                    [p(i, j), p(i, j + 1), p(i + 1, j)],
                    [p(i + 1, j), p(i, j + 1), p(i + 1, j + 1)],
                ] {
                    let b = pos.len() as u32;
                    pos.extend(t);
                    tris.push([b, b + 1, b + 2]);
                }
            }
        }
    } else {
        for j in 0..=n {
            for i in 0..=n {
                pos.push(p(i, j));
            }
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                tris.push([id(i, j), id(i, j + 1), id(i + 1, j)]);
                tris.push([id(i + 1, j), id(i, j + 1), id(i + 1, j + 1)]);
            }
        }
    }
    Mesh::new(
        if flat {
            "corrugated-flat"
        } else {
            "corrugated"
        },
        pos,
        None,
        tris,
    )
    .unwrap()
}

/// Thin fins standing on a floor: a comb of quads 0.02 apart in height order.
fn fins() -> Mesh {
    let (mut pos, mut tris) = (vec![], vec![]);
    let mut quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        let base = pos.len() as u32;
        pos.extend([a, b, c, d]);
        tris.push([base, base + 1, base + 2]);
        tris.push([base, base + 2, base + 3]);
    };
    quad(
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
    );
    for f in 0..6 {
        let x = -0.75 + 0.3 * f as f32;
        let h = 0.2 + 0.1 * f as f32;
        // Two faces 0.01 apart: a thin fin
        for dx in [0.0, 0.01] {
            quad(
                Vec3::new(x + dx, 0.0, -0.8),
                Vec3::new(x + dx, h, -0.8),
                Vec3::new(x + dx, h, 0.8),
                Vec3::new(x + dx, 0.0, 0.8),
            );
        }
    }
    Mesh::new("fins", pos, None, tris).unwrap()
}

/// A V-shaped fold: two planes meeting at 70°.
fn fold() -> Mesh {
    let a = 35f32.to_radians();
    let (s, c) = (a.sin(), a.cos());
    let pos = vec![
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(-s, c, 1.0),
        Vec3::new(-s, c, -1.0),
        Vec3::new(s, c, 1.0),
        Vec3::new(s, c, -1.0),
    ];
    Mesh::new(
        "fold",
        pos,
        None,
        vec![[0, 1, 2], [0, 2, 3], [0, 4, 1], [0, 5, 4]],
    )
    .unwrap()
}

fn views() -> Vec<View> {
    let cams = [
        ([0.0, 2.5, 1.8], [0.0, 0.0, 0.0]),
        ([2.2, 1.0, 0.6], [0.0, 0.1, 0.0]),
        ([-1.2, 0.6, 2.4], [0.0, 0.2, 0.0]),
    ];
    cams.iter()
        .map(|&(o, t)| View {
            camera: Camera {
                origin: Vec3::from(o),
                target: Vec3::from(t),
                up: Vec3::Y,
                fov_y_deg: 40.0,
            },
            width: 48,
            height: 48,
            spp: 2,
            max_bounces: 8,
            exposure: 0.0,
            env_rotate_deg: 0.0,
        })
        .collect()
}

/// (samples on the object, traced, missed) over the views, and the worst PSNR against raytrace.
fn audit(mesh: &Mesh, flag: HybridFlag) -> (u64, u64, u64, f64) {
    let table = match flag {
        HybridFlag::Conservative => None,
        HybridFlag::TableSamples { .. } => Some(
            bake(
                mesh,
                &BakeParams::try_new("coarse", 8).unwrap(),
                &BakeOptions::default(),
            )
            .unwrap()
            .table,
        ),
    };
    let mut scene = Scene::new(mesh.clone(), table, env()).unwrap();
    scene.audit_misses = true;
    scene.hybrid_flag = flag;
    let (mut object, mut traced, mut missed, mut worst) = (0, 0, 0, f64::INFINITY);
    for view in views() {
        let h = scene.render(Mode::Hybrid, &view).unwrap();
        let r = scene.render(Mode::Raytrace, &view).unwrap();
        object += h.stats.object_samples;
        traced += h.stats.traced_samples;
        missed += h.stats.missed_samples.unwrap();
        let m =
            mirrorbake_render::compare::compare(&h.image, &r.image, Some(&r.mask), 0.0).unwrap();
        worst = worst.min(m.psnr_masked_db.unwrap_or(f64::INFINITY));
    }
    (object, traced, missed, worst)
}

#[test]
fn the_conservative_flag_misses_nothing_on_generated_meshes() {
    let (mut all_object, mut all_traced) = (0, 0);
    for mesh in [
        corrugated(10, false),
        corrugated(30, false),
        corrugated(12, true),
        fins(),
        fold(),
    ] {
        let (object, traced, missed, worst) = audit(&mesh, HybridFlag::Conservative);
        eprintln!("{}: {} triangles, traced {:.1} % of {object} samples, missed {missed}, {worst:.1} dB vs raytrace", mesh.source(), mesh.triangles().len(), 100.0 * traced as f64 / object as f64);
        assert!(
            object > 1000,
            "{}: the views must see the mesh",
            mesh.source()
        );
        assert_eq!(
            missed,
            0,
            "{}: the conservative flag missed {missed} self-reflecting samples",
            mesh.source()
        );
        (all_object, all_traced) = (all_object + object, all_traced + traced);
        assert!(
            worst >= 60.0,
            "{}: hybrid {worst:.1} dB against raytrace",
            mesh.source()
        );
    }
    assert!(
        all_traced < all_object * 95 / 100,
        "the flag must leave samples untraced for the test to mean anything"
    );
}

#[test]
fn the_table_flag_does_miss_so_the_audit_can_fail() {
    let missed: u64 = [corrugated(10, false), fins()]
        .iter()
        .map(|m| audit(m, HybridFlag::TableSamples).2)
        .sum();
    assert!(
        missed > 0,
        "the coarse table flag should miss some self-reflection on these meshes"
    );
}
