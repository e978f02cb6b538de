//! Closed forms for the renderer: the conventions pinned by hand-computed pixels, a sphere on
//! which every mode agrees, and a mirror plane that matches the analytic reflection.

use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::camera::Camera;
use mirrorbake_core::env::EnvMap;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::BakeParams;
use mirrorbake_core::view::View;
use mirrorbake_render::Scene;

/// An 8 × 4 map whose texel (i, j) holds (i, j, 1): any lookup says where it read.
fn coordinate_env() -> EnvMap {
    EnvMap::new("coords", 8, 4, (0..4).flat_map(|j| (0..8).map(move |i| Vec3::new(i as f32, j as f32, 1.0))).collect()).unwrap()
}

/// A smooth, everywhere-different environment: radiance is a function of direction.
fn smooth_env() -> EnvMap {
    let (w, h) = (256, 128);
    let texels = (0..h)
        .flat_map(|j| {
            (0..w).map(move |i| {
                let d = mirrorbake_core::env::uv_to_dir(mirrorbake_core::glam::Vec2::new((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32));
                Vec3::new(0.5 + 0.5 * d.x, 0.5 + 0.5 * d.y, 0.5 + 0.5 * d.z) * (1.0 + (3.0 * d.x).sin().abs())
            })
        })
        .collect();
    EnvMap::new("smooth", w, h, texels).unwrap()
}

fn view(camera: Camera, w: u32, h: u32) -> View {
    View { camera, width: w, height: h, spp: 1, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 }
}

fn far_triangle() -> Mesh {
    // Out of sight behind the camera: every pixel shows the environment.
    Mesh::new("far", vec![Vec3::new(0.0, 0.0, 100.0), Vec3::new(1.0, 0.0, 100.0), Vec3::new(0.0, 1.0, 100.0)], None, vec![[0, 1, 2]]).unwrap()
}

#[test]
fn background_pixels_read_the_environment_where_the_conventions_say() {
    // Camera on +Z looking at the origin, 90° vertical fov, 3 × 3 pixels.
    let scene = Scene::new(far_triangle(), None, coordinate_env()).unwrap();
    let cam = Camera { origin: Vec3::new(0.0, 0.0, 5.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 90.0 };
    let img = scene.render(Mode::Envmap, &view(cam, 3, 3)).unwrap().image;
    // Centre pixel looks down −Z: u = 0 (the map's left/right edge), v = 0.5 → x = −0.5 wraps
    // between columns 7 and 0 (mean 3.5), y = 1.5.
    assert!((img.get(1, 1) - Vec3::new(3.5, 1.5, 1.0)).length() < 1e-4, "{}", img.get(1, 1));
    // Right-centre pixel: d ∝ (2/3, 0, −1), u = atan2(2/3, 1) / 2π = 0.09358 → x = 0.2487.
    assert!((img.get(2, 1) - Vec3::new(0.2487, 1.5, 1.0)).length() < 1e-3, "{}", img.get(2, 1));
    // So world +X is on the right: the left pixel reads u = 1 − 0.09358 → x = 7.5 − 0.2487 − 0.5...
    // i.e. between columns 6 and 7 (x = 6.7513).
    assert!((img.get(0, 1) - Vec3::new(6.7513, 1.5, 1.0)).length() < 1e-3, "{}", img.get(0, 1));
    // Top row looks up: v < 0.5, so y < 1.5 (+Y at the top of the map).
    assert!(img.get(1, 0).y < 1.5 && img.get(1, 2).y > 1.5);
}

#[test]
fn env_rotation_turns_the_background() {
    let scene = Scene::new(far_triangle(), None, smooth_env()).unwrap();
    let cam = Camera { origin: Vec3::ZERO, target: Vec3::NEG_Z, up: Vec3::Y, fov_y_deg: 10.0 };
    let mut v = view(cam, 1, 1);
    v.env_rotate_deg = 90.0;
    let rotated = scene.render(Mode::Envmap, &v).unwrap().image.get(0, 0);
    // The map turned +90° about Y: what −Z sees now is what +X saw before (R_y(−90°)·(−Z) = +X).
    let expected = smooth_env().radiance(Vec3::X);
    assert!((rotated - expected).length() < 1e-3, "{rotated} vs {expected}");
}

/// The built-in icosphere: radius 1, exact radial normals.
fn sphere() -> Mesh {
    mirrorbake_assets::builtin_mesh("sphere").unwrap()
}

#[test]
fn on_a_sphere_every_mode_gives_the_same_image() {
    let mesh = sphere();
    let table = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap().table;
    let scene = Scene::new(mesh, Some(table), smooth_env()).unwrap();
    let cam = Camera { origin: Vec3::new(1.0, 1.5, 3.5), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 40.0 };
    let v = view(cam, 48, 48);
    let reference = scene.render(Mode::Envmap, &v).unwrap();
    assert!(reference.mask.iter().filter(|&&m| m > 0.0).count() > 500);
    for mode in [Mode::TablePixel, Mode::TableVertex, Mode::Raytrace, Mode::Hybrid] {
        let img = scene.render(mode, &v).unwrap().image;
        let worst = img.pixels.iter().zip(&reference.image.pixels).map(|(a, b)| (*a - *b).abs().max_element()).fold(0.0, f32::max);
        assert!(worst < 1e-5, "{mode}: max difference {worst}");
    }
    // table-vertex with Gouraud radiance blurs the reflection across triangles: close, not exact.
    let mut scene = scene;
    scene.vertex_interp = mirrorbake_render::VertexInterp::Radiance;
    let img = scene.render(Mode::TableVertex, &v).unwrap().image;
    let mean = img.pixels.iter().zip(&reference.image.pixels).map(|(a, b)| (*a - *b).abs().max_element()).sum::<f32>() / img.pixels.len() as f32;
    assert!(mean < 0.02, "table-vertex mean difference {mean}");
    // raytrace with K = 1 equals envmap on a convex object.
    let mut k1 = v;
    k1.max_bounces = 1;
    let img = scene.render(Mode::Raytrace, &k1).unwrap().image;
    assert_eq!(img, reference.image);
}

#[test]
fn mirror_plane_matches_the_analytic_reflection() {
    // The square [−10, 10]² at y = 0 facing +Y, seen from above at an angle.
    let p = vec![Vec3::new(-10.0, 0.0, -10.0), Vec3::new(10.0, 0.0, -10.0), Vec3::new(10.0, 0.0, 10.0), Vec3::new(-10.0, 0.0, 10.0)];
    let mesh = Mesh::new("plane", p, None, vec![[0, 2, 1], [0, 3, 2]]).unwrap();
    let env = smooth_env();
    let scene = Scene::new(mesh, None, env.clone()).unwrap();
    let cam = Camera { origin: Vec3::new(0.5, 2.0, 4.0), target: Vec3::new(0.0, 0.0, -1.0), up: Vec3::Y, fov_y_deg: 50.0 };
    let v = view(cam, 32, 32);
    let out = scene.render(Mode::Raytrace, &v).unwrap();
    let rays = cam.try_build(32, 32).unwrap();
    let mut checked = 0;
    for y in 0..32 {
        for x in 0..32 {
            let d = rays.direction(x as f32 + 0.5, y as f32 + 0.5);
            let expected = if d.y < 0.0 && {
                let t = -cam.origin.y / d.y;
                let q = cam.origin + t * d;
                q.x.abs() < 10.0 && q.z.abs() < 10.0
            } {
                checked += 1;
                env.radiance(Vec3::new(d.x, -d.y, d.z))
            } else {
                env.radiance(d)
            };
            let got = out.image.get(x, y);
            assert!((got - expected).length() < 1e-3, "pixel ({x}, {y}): {got} vs {expected}");
        }
    }
    assert!(checked > 300);
}

#[test]
fn bad_views_and_tables_are_refused() {
    let mesh = sphere();
    let table = bake(&mesh, &BakeParams { max_bounces: 4, ..BakeParams::paper() }, &BakeOptions::default()).unwrap().table;
    let scene = Scene::new(mesh.clone(), Some(table.clone()), smooth_env()).unwrap();
    let cam = Camera { origin: Vec3::new(0.0, 0.0, 3.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 40.0 };
    // K differs from the table's
    let err = scene.render(Mode::TablePixel, &view(cam, 8, 8)).err().unwrap().to_string();
    assert!(err.contains("K = 4") && err.contains("K = 8"), "{err}");
    // No table
    let bare = Scene::new(mesh, None, smooth_env()).unwrap();
    assert!(bare.render(Mode::TableVertex, &view(cam, 8, 8)).is_err());
    // Zero-size image, degenerate cameras
    assert!(bare.render(Mode::Envmap, &view(cam, 0, 8)).is_err());
    let mut c = cam;
    c.target = c.origin;
    assert!(bare.render(Mode::Envmap, &view(c, 8, 8)).is_err());
    let mut c = cam;
    c.up = Vec3::Z;
    assert!(bare.render(Mode::Envmap, &view(c, 8, 8)).is_err());
    // Another mesh's table
    let other = Mesh::new("tri", vec![Vec3::ZERO, Vec3::X, Vec3::Y], None, vec![[0, 1, 2]]).unwrap();
    assert!(Scene::with_table_name(other, Some(table), smooth_env(), "sphere.mbt").err().unwrap().to_string().contains("sphere.mbt"));
}

#[test]
fn images_are_identical_at_any_thread_count() {
    let mesh = sphere();
    let table = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap().table;
    let mut scene = Scene::new(mesh, Some(table), smooth_env()).unwrap();
    let cam = Camera { origin: Vec3::new(1.0, 1.5, 3.5), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 40.0 };
    let mut v = view(cam, 32, 24);
    v.spp = 4;
    scene.threads = Some(1);
    let one = scene.render(Mode::TablePixel, &v).unwrap().image;
    scene.threads = Some(3);
    let three = scene.render(Mode::TablePixel, &v).unwrap().image;
    assert_eq!(one, three);
}
