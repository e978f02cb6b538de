//! The WGSL BVH walk and mirror paths (`trace.wgsl`, run by a compute probe) against
//! mirrorbake-bake's `Bvh::intersect` and `Tracer::follow` on the built-in teapot: rays from
//! outside toward the object and mirror rays leaving its surface, which bounce inside the spout
//! and against the body. Same closest triangle and distance for nearly every ray, and the same
//! path end for nearly every mirror path (a ray grazing a shared edge may pick either triangle,
//! and paths that hit there may part).

mod common;

use mirrorbake_bake::{Bvh, PathEnd, Tracer};
use mirrorbake_core::{frame::reflect, glam::Vec3};

/// A small xorshift: deterministic rays without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - Vec3::ONE;
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

#[test]
fn wgsl_traversal_and_paths_match_the_cpu_tracer() {
    let name = "wgsl_traversal_and_paths_match_the_cpu_tracer";
    let mesh = mirrorbake_assets::builtin_mesh("teapot").expect("built-in teapot");
    let env = common::test_env(64);
    let Some(gpu) = common::renderer_or_skip(name, &mesh, None, &env) else {
        return;
    };
    let bvh = Bvh::build(&mesh);
    let tracer = Tracer::new(&mesh, &bvh);
    let (lo, hi) = mesh.bounds();
    let (centre, radius) = ((lo + hi) * 0.5, (hi - lo).length() * 0.5);
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut rays = Vec::new();
    // From a sphere around the object toward random points in its box: hits and misses
    for _ in 0..4000 {
        let o = centre + 2.0 * radius * rng.unit();
        let target = lo + (hi - lo) * Vec3::new(rng.next(), rng.next(), rng.next());
        rays.push((o, (target - o).normalize()));
    }
    // Mirror rays leaving the surface where those rays hit it (the first reflection of hybrid)
    let outside = rays.clone();
    for &(o, d) in &outside {
        if let Some(sp) = tracer.hit_point(o, d) {
            let r = reflect(d, sp.n).normalize();
            rays.push((tracer.offset_origin(sp.p, sp.ng, r), r));
        }
    }
    // Rays leaving random surface points in random directions above the triangle: spout,
    // handle and lid send many of them back into the object
    for _ in 0..3000 {
        let t = ((rng.next() * mesh.triangle_count() as f32) as usize).min(mesh.triangle_count() - 1);
        let [a, b, c] = mesh.triangles()[t].map(|i| mesh.positions()[i as usize]);
        let (u, v) = (rng.next(), rng.next());
        let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
        let p = a + (b - a) * u + (c - a) * v;
        let ng = mesh.face_normal(t);
        let d = rng.unit();
        let d = if d.dot(ng) < 0.0 { -d } else { d };
        rays.push((tracer.offset_origin(p, ng, d), d));
    }
    let max_bounces = 8;
    let gpu_results = gpu.probe_trace(&rays, max_bounces).expect("trace probe");
    assert_eq!(gpu_results.len(), rays.len());
    // Surface rays that hit the object again: the self-reflections hybrid traces
    let (mut hits, mut hit_mismatch, mut path_mismatch, mut rebounds) = (0usize, Vec::new(), Vec::new(), 0usize);
    for (i, (&(o, d), g)) in rays.iter().zip(&gpu_results).enumerate() {
        let cpu_hit = bvh.intersect(o, d, f32::INFINITY);
        match cpu_hit {
            Some(h) => {
                hits += 1;
                if i >= outside.len() {
                    rebounds += 1;
                }
                if g.triangle != h.triangle || (g.t - h.t).abs() > 1e-4 * h.t.max(1.0) {
                    hit_mismatch.push((i, Some((h.triangle, h.t)), (g.triangle, g.t)));
                }
            }
            None => {
                if g.triangle != u32::MAX {
                    hit_mismatch.push((i, None, (g.triangle, g.t)));
                }
            }
        }
        let mut n = 0;
        let cpu_end = tracer.follow(o, d, max_bounces, &mut n);
        let same = match cpu_end {
            PathEnd::Exit { k, dir } => g.k == k as u32 && Vec3::from(g.exit_dir).dot(dir) > 1.0 - 1e-4,
            PathEnd::Trapped => g.k == 0,
        };
        if !same {
            path_mismatch.push((i, cpu_end, g.k, g.exit_dir));
        }
    }
    println!(
        "{name}: {} rays, {hits} hit, {rebounds} surface rays hit the object again; {} hit mismatches, {} path mismatches",
        rays.len(),
        hit_mismatch.len(),
        path_mismatch.len()
    );
    assert!(hits > 2000 && rebounds > 300, "the rays should exercise hits and bounces: {hits} hits, {rebounds} rebounds");
    // Edge grazes aside, the walk must find the CPU's triangle: at most 0.2 % may differ
    let allowed = rays.len() / 500;
    assert!(hit_mismatch.len() <= allowed, "{} hit mismatches (> {allowed}), first: {:?}", hit_mismatch.len(), &hit_mismatch[..hit_mismatch.len().min(8)]);
    assert!(path_mismatch.len() <= allowed, "{} path mismatches (> {allowed}), first: {:?}", path_mismatch.len(), &path_mismatch[..path_mismatch.len().min(8)]);
}
