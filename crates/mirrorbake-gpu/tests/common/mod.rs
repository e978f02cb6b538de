//! Shared test support: the adapter-or-skip rule, small scenes whose answer the CPU can give,
//! a brute-force CPU reference renderer built from mirrorbake-core alone, and image metrics.
#![allow(dead_code)]

use mirrorbake_core::{
    camera::Camera,
    dirs::{ExitQuantizer, SampleLayout},
    env::EnvMap,
    frame::{reflect, Frame},
    glam::Vec3,
    image::RgbImage,
    mesh::Mesh,
    mode::Mode,
    table::{BakeParams, BakedMesh, Table, TableHeader, TRAPPED},
    view::View,
};
use mirrorbake_gpu::{GpuError, GpuRenderer};
use std::path::PathBuf;

/// Opens the renderer, or returns `None` (after printing why) when this machine has no adapter.
/// Under `CI=true` a missing adapter fails the test instead (wgpu's FailureCase spirit: CI must
/// have lavapipe).
pub fn renderer_or_skip(test: &str, mesh: &Mesh, table: Option<&Table>, env: &EnvMap) -> Option<GpuRenderer> {
    or_skip(test, GpuRenderer::new(mesh, table, env))
}

/// A headless device, or `None` (after printing why) when this machine has no adapter; under
/// `CI=true` a missing adapter fails the test, as [`renderer_or_skip`].
pub fn context_or_skip(test: &str) -> Option<mirrorbake_gpu::GpuContext> {
    or_skip(test, mirrorbake_gpu::GpuContext::new_headless())
}

/// The adapter-or-skip rule for any result of opening the GPU.
fn or_skip<T>(test: &str, opened: Result<T, GpuError>) -> Option<T> {
    match opened {
        Ok(r) => Some(r),
        Err(e @ (GpuError::NoAdapter { .. } | GpuError::AdapterNotFound { .. })) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("{test}: CI=true but no GPU adapter: {e}");
            }
            eprintln!("SKIP {test}: {e}");
            None
        }
        Err(e) => panic!("{test}: {e}"),
    }
}

/// A UV sphere of radius `r` at `centre` with exact normals.
pub fn uv_sphere(centre: Vec3, r: f32, rings: u32, segments: u32) -> (Vec<Vec3>, Vec<Vec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    let mut n = Vec::new();
    let mut t = Vec::new();
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let phi = std::f32::consts::TAU * j as f32 / segments as f32;
            let d = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            p.push(centre + r * d);
            n.push(d);
        }
    }
    let idx = |i: u32, j: u32| i * segments + j % segments;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            // Counter-clockwise seen from outside (normal = (b − a) × (c − a) points out)
            if i > 0 {
                t.push([a, b, c]);
            }
            if i + 1 < rings {
                t.push([b, d, c]);
            }
        }
    }
    (p, n, t)
}

/// Two spheres side by side: they reflect each other, so real tables have k ≥ 2 regions.
pub fn two_spheres() -> Mesh {
    let (mut p, mut n, mut t) = uv_sphere(Vec3::new(-0.55, 0.0, 0.0), 0.5, 12, 24);
    let (p2, n2, t2) = uv_sphere(Vec3::new(0.55, 0.1, 0.0), 0.45, 12, 24);
    let base = p.len() as u32;
    p.extend(p2);
    n.extend(n2);
    t.extend(t2.into_iter().map(|tri| tri.map(|i| i + base)));
    // Flip the winding to match the normals' side (outward): the spheres are built clockwise
    // from outside with this parametrisation, so reverse each triangle if needed.
    let mesh = Mesh::new("two-spheres", p.clone(), Some(n.clone()), t.clone()).expect("valid mesh");
    let outward = (0..mesh.triangle_count()).filter(|&i| {
        let [a, _, _] = mesh.triangles()[i];
        mesh.face_normal(i).dot(mesh.normals()[a as usize]) > 0.0
    });
    if outward.count() * 2 < mesh.triangle_count() {
        let t: Vec<[u32; 3]> = t.into_iter().map(|[a, b, c]| [a, c, b]).collect();
        return Mesh::new("two-spheres", p, Some(n), t).expect("valid mesh");
    }
    mesh
}

/// A deterministic synthetic table: every vertex has k = 1 except a band of samples with k = 2
/// (exit: the sample's reflection turned toward −Y, quantized) and a few trapped ones. It pins
/// the lookup arithmetic, not physics.
pub fn synthetic_table(mesh: &Mesh) -> Table {
    let params = BakeParams::paper();
    let layout = params.layout;
    let q = params.quantizer;
    let s_count = layout.count();
    let mut k = Vec::with_capacity(mesh.vertex_count() * s_count);
    let mut exit = Vec::with_capacity(mesh.vertex_count() * s_count);
    for (v, &n) in mesh.normals().iter().enumerate() {
        let frame = Frame::from_normal(n);
        for s in 0..s_count as u32 {
            let wo_local = layout.direction(s);
            let wo = frame.to_world(wo_local);
            let r = reflect(-wo, n);
            let band = wo_local.x > 0.2 && wo_local.z < 0.8;
            let trapped = band && (v + s as usize).is_multiple_of(17);
            if trapped {
                k.push(TRAPPED);
                exit.push(0);
            } else if band {
                k.push(2 + (s % 2) as u8);
                exit.push(q.encode((r - Vec3::new(0.0, 1.2, 0.3)).normalize()) as u16);
            } else {
                k.push(1);
                exit.push(0);
            }
        }
    }
    let header = TableHeader {
        version: mirrorbake_core::table::FORMAT_VERSION,
        encoding: mirrorbake_core::table::ENCODING_DENSE,
        mesh_fingerprint: mesh.fingerprint(),
        vertex_count: mesh.vertex_count() as u32,
        triangle_count: mesh.triangle_count() as u32,
        params,
        rays_traced: 0,
    };
    let _ = (ExitQuantizer::PAPER, SampleLayout::PAPER);
    Table { header, k, exit, masks: None }
}

/// A smooth, varied, HDR-ish equirectangular environment (2:1), linear RGB.
pub fn test_env(width: usize) -> EnvMap {
    let height = width / 2;
    let mut texels = Vec::with_capacity(width * height);
    for j in 0..height {
        for i in 0..width {
            let u = (i as f32 + 0.5) / width as f32;
            let v = (j as f32 + 0.5) / height as f32;
            let d = mirrorbake_core::env::uv_to_dir(mirrorbake_core::glam::Vec2::new(u, v));
            let sky = Vec3::new(0.3, 0.5, 0.9) * (0.5 + 0.5 * d.y.max(0.0));
            let ground = Vec3::new(0.35, 0.25, 0.15) * (1.0 + 0.5 * (8.0 * u * std::f32::consts::TAU).sin());
            let base = if d.y >= 0.0 { sky } else { ground };
            let stripes = 0.25 * (1.0 + (3.0 * u * std::f32::consts::TAU).cos()) * Vec3::new(1.0, 0.8, 0.6);
            let sun = Vec3::splat(4.0) * d.dot(Vec3::new(0.5, 0.6, 0.62).normalize()).max(0.0).powf(40.0);
            texels.push(base + stripes * 0.5 + sun);
        }
    }
    EnvMap::new("test-env", width, height, texels).expect("2:1")
}

/// A view of `mesh` from the front-right.
pub fn test_view(mesh: &Mesh, width: u32, height: u32, spp: u32) -> View {
    let (lo, hi) = mesh.bounds();
    let centre = (lo + hi) * 0.5;
    let radius = (hi - lo).length() * 0.5;
    let camera = Camera { origin: centre + Vec3::new(0.6, 0.5, 2.2).normalize() * radius * 2.6, target: centre, up: Vec3::Y, fov_y_deg: 45.0 };
    View { camera, width, height, spp, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 }
}

/// Möller–Trumbore: t and barycentrics (b1, b2) of the closest hit.
fn intersect(mesh: &Mesh, o: Vec3, d: Vec3) -> Option<(usize, f32, f32)> {
    let p = mesh.positions();
    let mut best: Option<(f32, usize, f32, f32)> = None;
    for (i, tri) in mesh.triangles().iter().enumerate() {
        let [a, b, c] = tri.map(|k| p[k as usize]);
        let e1 = b - a;
        let e2 = c - a;
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / det;
        let tv = o - a;
        let u = tv.dot(pv) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let qv = tv.cross(e1);
        let v = d.dot(qv) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = e2.dot(qv) * inv;
        if t > 1e-6 && best.is_none_or(|(bt, ..)| t < bt) {
            best = Some((t, i, u, v));
        }
    }
    best.map(|(_, i, u, v)| (i, u, v))
}

/// A CPU reference from mirrorbake-core alone: `view.spp` stratified samples per pixel
/// (`View::pixel_offsets`), box-filtered; the image and the coverage mask (the share of a
/// pixel's samples that hit the object).
pub fn cpu_reference(mesh: &Mesh, baked: Option<&BakedMesh>, env: &EnvMap, mode: Mode, view: &View) -> (RgbImage, Vec<f32>) {
    let rays = view.camera.try_build(view.width, view.height).expect("camera");
    let env = env.clone().with_rotation_deg(view.env_rotate_deg);
    let l = |d: Vec3| env.radiance(d);
    let offsets = View::pixel_offsets(view.spp);
    let weight = 1.0 / offsets.len() as f32;
    let mut image = RgbImage::new(view.width, view.height);
    let mut mask = vec![0.0; (view.width * view.height) as usize];
    for y in 0..view.height {
        for x in 0..view.width {
            let mut sum = Vec3::ZERO;
            for &(ox, oy) in &offsets {
                let d = rays.direction(x as f32 + ox, y as f32 + oy);
                let Some((t, b1, b2)) = intersect(mesh, rays.origin, d) else {
                    sum += l(d);
                    continue;
                };
                mask[(y * view.width + x) as usize] += weight;
                let mut n = mesh.shading_normal(t, b1, b2);
                let back_facing = mesh.face_normal(t).dot(d) > 0.0;
                if back_facing {
                    n = -n;
                }
                let r = reflect(d, n).normalize();
                let ids = mesh.triangles()[t];
                let bary = [1.0 - b1 - b2, b1, b2];
                sum += match mode {
                    // The tables hold the front hemisphere only: back faces get envmap
                    Mode::Envmap => l(r),
                    Mode::TablePixel | Mode::TableVertex if back_facing => l(r),
                    Mode::TablePixel => {
                        let baked = baked.expect("table");
                        (0..3).map(|j| bary[j] * baked.lookup_with_k1(ids[j] as usize, -d, r).radiance(l)).sum()
                    }
                    Mode::TableVertex => {
                        // VertexInterp::Direction (mirrorbake-render's default)
                        let baked = baked.expect("table");
                        let lookups = ids.map(|v| {
                            let v = v as usize;
                            baked.lookup(v, (rays.origin - mesh.positions()[v]).normalize_or(baked.frame(v).n))
                        });
                        let groups = lookups.map(|l| l.groups().to_vec());
                        if groups.iter().all(|g| g.len() == 1 && g[0].k == groups[0][0].k) {
                            match groups[0][0].k {
                                1 => l(r),
                                TRAPPED => Vec3::ZERO,
                                _ => l((0..3).map(|j| bary[j] * groups[j][0].dir_world).sum::<Vec3>().normalize_or(r)),
                            }
                        } else {
                            (0..3).map(|j| bary[j] * lookups[j].radiance(l)).sum()
                        }
                    }
                    _ => unimplemented!("{mode}"),
                };
            }
            image.set(x, y, sum * weight);
        }
    }
    (image, mask)
}

/// PSNR (dB) of `test` against `reference` after tone mapping's clamp (linear × 2^exposure,
/// clamped to [0, 1]), over the pixels whose mask weight is positive (all pixels when `None`).
pub fn psnr_db(test: &RgbImage, reference: &RgbImage, mask: Option<&[f32]>, exposure: f32) -> f64 {
    let scale = exposure.exp2();
    let (mut se, mut count) = (0.0f64, 0.0f64);
    for (i, (a, b)) in test.pixels.iter().zip(&reference.pixels).enumerate() {
        let w = mask.map_or(1.0, |m| m[i]) as f64;
        if w <= 0.0 {
            continue;
        }
        let a = (*a * scale).clamp(Vec3::ZERO, Vec3::ONE);
        let b = (*b * scale).clamp(Vec3::ZERO, Vec3::ONE);
        se += w * ((a - b).length_squared() as f64 / 3.0);
        count += w;
    }
    if count == 0.0 {
        return f64::NAN;
    }
    let mse = se / count;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (1.0 / mse).log10()
    }
}

/// `target/test-output/` beside the workspace's target (or CARGO_TARGET_DIR's).
pub fn output_dir() -> PathBuf {
    let base = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target"));
    let dir = base.join("test-output");
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// Writes `<name>-actual.png`, `-reference.png` and `-diff.png` (|a − b| × 8) for a failing test.
pub fn write_failure_images(name: &str, actual: &RgbImage, reference: &RgbImage) {
    let dir = output_dir();
    let save = |suffix: &str, img: &RgbImage| {
        let path = dir.join(format!("{name}-{suffix}.png"));
        let _ = image::save_buffer(&path, &img.to_srgb8(0.0), img.width, img.height, image::ColorType::Rgb8);
        path
    };
    let diff = RgbImage {
        width: actual.width,
        height: actual.height,
        pixels: actual.pixels.iter().zip(&reference.pixels).map(|(a, b)| (*a - *b).abs() * 8.0).collect(),
    };
    let p = save("actual", actual);
    save("reference", reference);
    save("diff", &diff);
    eprintln!("wrote {} (and -reference, -diff)", p.display());
}

/// xorshift64*: deterministic randoms without a dependency.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32) / (1u64 << 24) as f32
    }
    pub fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.next_f32(), self.next_f32(), self.next_f32()) * 2.0 - 1.0;
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

/// How the WGSL lookup compared with the core's on random queries.
pub struct LookupStats {
    pub queries: usize,
    /// Lookups with more than one group.
    pub multi_group: usize,
    /// Lookups with a k ≠ 1 group.
    pub self_reflecting: usize,
    pub worst_weight: f32,
    pub worst_dir: f32,
    /// Worst |ΔL| relative to max(L, 0.05).
    pub worst_radiance: f32,
    pub failures: Vec<String>,
}

impl std::fmt::Display for LookupStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} queries ({} multi-group, {} self-reflecting): worst |ΔW| {:.2e}, |Δd| {:.2e}, relative ΔL {:.2e}, {} mismatches",
            self.queries,
            self.multi_group,
            self.self_reflecting,
            self.worst_weight,
            self.worst_dir,
            self.worst_radiance,
            self.failures.len()
        )
    }
}

/// Runs `n` random (vertex, wo) lookups on the GPU (`probe_lookup`) and on the CPU
/// (`BakedMesh::lookup_with_k1`, k1 the exact reflection) and compares them per bounce count:
/// W_g within 1e-4, d_g within 1e-4 where W_g > 1e-3 (a lighter group's direction is ill-defined
/// only in float round-off). One query in ten keeps wo below the vertex's horizon (the clamp).
pub fn compare_lookups(renderer: &GpuRenderer, baked: &BakedMesh, env: &EnvMap, n: usize, seed: u64) -> LookupStats {
    use mirrorbake_gpu::uniforms::ProbeQuery;
    let mesh = &baked.mesh;
    let mut rng = Rng(seed);
    let queries: Vec<ProbeQuery> = (0..n)
        .map(|i| {
            let vertex = (rng.next_f32() * mesh.vertex_count() as f32) as u32 % mesh.vertex_count() as u32;
            let normal = baked.frame(vertex as usize).n;
            let mut wo = rng.unit();
            if i % 10 != 0 && wo.dot(normal) < 0.0 {
                wo = reflect(wo, normal);
            }
            let k1 = reflect(-wo, normal);
            ProbeQuery { wo_world: wo.to_array(), vertex, k1_dir_world: k1.to_array(), _pad: 0 }
        })
        .collect();
    let results = renderer.probe_lookup(&queries, 0.0).expect("probe");
    let max_k = baked.table.header.params.max_bounces;
    let mut s = LookupStats { queries: n, multi_group: 0, self_reflecting: 0, worst_weight: 0.0, worst_dir: 0.0, worst_radiance: 0.0, failures: Vec::new() };
    for (q, r) in queries.iter().zip(&results) {
        let cpu = baked.lookup_with_k1(q.vertex as usize, Vec3::from_array(q.wo_world), Vec3::from_array(q.k1_dir_world));
        s.multi_group += (cpu.groups().len() > 1) as usize;
        s.self_reflecting += cpu.is_self_reflecting() as usize;
        let gpu: Vec<(u8, f32, Vec3)> =
            (0..r.len as usize).map(|g| (r.k[g] as u8, r.weight[g], Vec3::new(r.dir_world[g][0], r.dir_world[g][1], r.dir_world[g][2]))).collect();
        for k in 0..=max_k {
            let c = cpu.groups().iter().find(|g| g.k == k);
            let g = gpu.iter().find(|g| g.0 == k);
            let (cw, gw) = (c.map_or(0.0, |c| c.weight), g.map_or(0.0, |g| g.1));
            s.worst_weight = s.worst_weight.max((cw - gw).abs());
            if (cw - gw).abs() > 1e-4 {
                s.failures.push(format!("vertex {} wo {:?}: k = {k}: W cpu {cw} gpu {gw}", q.vertex, q.wo_world));
            }
            if let (Some(c), Some(g)) = (c, g) {
                if c.weight > 1e-3 {
                    let e = (c.dir_world - g.2).length();
                    s.worst_dir = s.worst_dir.max(e);
                    if e > 1e-4 {
                        s.failures.push(format!("vertex {} wo {:?}: k = {k}: d cpu {} gpu {}", q.vertex, q.wo_world, c.dir_world, g.2));
                    }
                }
            }
        }
        let l_cpu = cpu.radiance(|d| env.radiance(d));
        let l_gpu = Vec3::new(r.radiance[0], r.radiance[1], r.radiance[2]);
        s.worst_radiance = s.worst_radiance.max((l_cpu - l_gpu).abs().max_element() / l_cpu.max_element().max(0.05));
    }
    s
}
