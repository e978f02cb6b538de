//! Convergence of the table lookup to the exact mirror path, at the teapot's own vertices.
//!
//! For a fixed, seeded set of (vertex, view direction) pairs, the exact answer is the path traced
//! from the vertex itself: `Tracer::follow(p + offset·n, reflect(−wo, n), K)`, which is what the
//! bake traces for each of its samples. The lookup interpolates between the 4 samples around
//! `wo`; as the sample grid gets finer, its dominant group (highest weight) must agree with the
//! exact path more often: same reflection count k and, for k ≥ 2, an exit direction within 2°.
//!
//! Also: at a sample direction itself the lookup has nothing to interpolate, so it must give the
//! traced path exactly, up to the exit quantizer's rounding.

use mirrorbake_bake::{bake, BakeOptions, Bvh, PathEnd, Tracer};
use mirrorbake_core::dirs::SampleLayout;
use mirrorbake_core::frame::{reflect, Frame};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, BakedMesh, TRAPPED};
use std::time::Instant;

/// Pairs drawn in all; pairs whose exact path self-reflects (k ≥ 2 or trapped) are scored
/// separately too, since every other pair is a k = 1 pair that only tests the k boundaries.
const PAIRS: usize = 6000;
/// Exit directions within this angle of the exact one count as converged.
const TOLERANCE_DEG: f32 = 2.0;

/// xorshift64*: a fixed, dependency-free sequence, so the pairs are the same on every run.
struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A (vertex, wo) pair with wo uniform over the vertex's upper hemisphere, and its exact path.
struct Pair {
    vertex: usize,
    wo: Vec3,
    exact: PathEnd,
}

fn exact_pairs(mesh: &Mesh, max_bounces: u8, count: usize) -> Vec<Pair> {
    let bvh = Bvh::build(mesh);
    let tracer = Tracer::new(mesh, &bvh);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut rays = 0u64;
    (0..count)
        .map(|_| {
            let vertex = (rng.next_u64() % mesh.vertex_count() as u64) as usize;
            let (p, n) = (mesh.positions()[vertex], mesh.normals()[vertex]);
            // Uniform on the hemisphere: cos θ uniform in [0, 1).
            let (z, phi) = (rng.f32(), rng.f32() * std::f32::consts::TAU);
            let s = (1.0 - z * z).max(0.0).sqrt();
            let wo = Frame::from_normal(n).to_world(Vec3::new(s * phi.cos(), s * phi.sin(), z)).normalize();
            let exact = tracer.follow(p + tracer.offset * n, reflect(-wo, n), max_bounces, &mut rays);
            Pair { vertex, wo, exact }
        })
        .collect()
}

/// Whether the lookup's dominant group stands for the exact path: the same k and, for a path
/// that leaves the object, an exit direction within `TOLERANCE_DEG`.
fn dominant_agrees(baked: &BakedMesh, pair: &Pair) -> bool {
    let lookup = baked.lookup(pair.vertex, pair.wo);
    let g = lookup.groups().iter().max_by(|a, b| a.weight.total_cmp(&b.weight)).expect("a lookup has at least one group");
    match pair.exact {
        PathEnd::Trapped => g.k == TRAPPED,
        PathEnd::Exit { k, dir } => g.k == k && g.dir_world.angle_between(dir).to_degrees() <= TOLERANCE_DEG,
    }
}

struct Score {
    samples: usize,
    all: f64,
    self_reflecting: f64,
}

#[test]
fn lookup_approaches_the_exact_path_as_the_sample_count_rises() {
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let k_max = BakeParams::paper().max_bounces;
    let pairs = exact_pairs(&mesh, k_max, PAIRS);
    let reflecting: Vec<&Pair> = pairs.iter().filter(|p| !matches!(p.exact, PathEnd::Exit { k: 1, .. })).collect();
    // The teapot self-reflects on a few percent of its (vertex, direction) pairs; too few here
    // would make the self-reflecting share a coin toss.
    assert!(reflecting.len() >= 200, "only {} of {PAIRS} pairs self-reflect", reflecting.len());

    let mut scores = Vec::new();
    for (azimuths, rings) in [(8, 8), (16, 16), (32, 32)] {
        let params = BakeParams { layout: SampleLayout::LatLong { azimuths, rings }, ..BakeParams::paper() };
        let start = Instant::now();
        let out = bake(&mesh, &params, &BakeOptions::default()).unwrap();
        let bake_secs = start.elapsed().as_secs_f64();
        let baked = BakedMesh::new(mesh.clone(), out.table, "teapot").unwrap();
        let all = pairs.iter().filter(|p| dominant_agrees(&baked, p)).count() as f64 / pairs.len() as f64;
        let self_reflecting = reflecting.iter().filter(|p| dominant_agrees(&baked, p)).count() as f64 / reflecting.len() as f64;
        let samples = params.layout.count();
        println!(
            "S = {samples:4}: {:.2} % of {} pairs and {:.2} % of the {} self-reflecting ones agree within {TOLERANCE_DEG}° (bake {bake_secs:.1} s)",
            100.0 * all,
            pairs.len(),
            100.0 * self_reflecting,
            reflecting.len()
        );
        scores.push(Score { samples, all, self_reflecting });
    }
    for w in scores.windows(2) {
        assert!(w[1].all > w[0].all, "all pairs: S = {} gives {:.4}, not more than S = {}'s {:.4}", w[1].samples, w[1].all, w[0].samples, w[0].all);
        assert!(
            w[1].self_reflecting > w[0].self_reflecting,
            "self-reflecting pairs: S = {} gives {:.4}, not more than S = {}'s {:.4}",
            w[1].samples,
            w[1].self_reflecting,
            w[0].samples,
            w[0].self_reflecting
        );
    }
}

#[test]
fn lookup_at_a_sample_direction_reproduces_the_traced_path() {
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let params = BakeParams { layout: SampleLayout::LatLong { azimuths: 8, rings: 8 }, ..BakeParams::paper() };
    let out = bake(&mesh, &params, &BakeOptions::default()).unwrap();
    let baked = BakedMesh::new(mesh.clone(), out.table, "teapot").unwrap();
    let bvh = Bvh::build(&mesh);
    let tracer = Tracer::new(&mesh, &bvh);
    // The quantizer rounds to the nearest grid direction: at most max_error_rad away (plus f32 slack).
    let max_err_deg = params.quantizer.max_error_rad().to_degrees() + 0.01;
    let mut rng = Rng(42);
    let (mut checked, mut reflecting, mut rays) = (0, 0, 0u64);
    for _ in 0..3000 {
        let v = (rng.next_u64() % mesh.vertex_count() as u64) as usize;
        // Skip the zenith and horizon ring: both are exactly representable, but the interior rings
        // are the ones whose bilinear weights must collapse onto a single sample.
        let s = 1 + 8 + (rng.next_u64() % (8 * 6)) as u32;
        let (p, n) = (mesh.positions()[v], mesh.normals()[v]);
        let wo = baked.frame(v).to_world(params.layout.direction(s));
        let exact = tracer.follow(p + tracer.offset * n, reflect(-wo, n), params.max_bounces, &mut rays);
        let lookup = baked.lookup(v, wo);
        let g = lookup.groups().iter().max_by(|a, b| a.weight.total_cmp(&b.weight)).unwrap();
        assert!(g.weight > 0.999, "vertex {v}, sample {s}: the lookup spreads over {:?}", lookup.groups());
        match exact {
            PathEnd::Trapped => assert_eq!(g.k, TRAPPED, "vertex {v}, sample {s}"),
            PathEnd::Exit { k, dir } => {
                assert_eq!(g.k, k, "vertex {v}, sample {s}");
                let err = g.dir_world.angle_between(dir).to_degrees();
                assert!(err <= max_err_deg, "vertex {v}, sample {s}, k = {k}: exit {err:.3}° off (quantizer max {max_err_deg:.3}°)");
            }
        }
        reflecting += usize::from(!matches!(exact, PathEnd::Exit { k: 1, .. }));
        checked += 1;
    }
    println!("{checked} sample directions checked, {reflecting} of them self-reflecting");
    assert!(reflecting > 20, "too few self-reflecting samples ({reflecting}) for the check to mean anything");
}
