//! The WGSL lookup (`table_lookup.wgsl`, run by a compute pass) against the core's
//! `BakedMesh::lookup_with_k1` on many random (vertex, wo) pairs: the same groups (k, W_g, d_g)
//! and the same radiance.

mod common;

use mirrorbake_core::{glam::Vec3, table::BakedMesh};
use mirrorbake_gpu::uniforms::ProbeQuery;

/// xorshift64*: deterministic randoms without a dependency.
struct Rng(u64);
impl Rng {
    fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32) / (1u64 << 24) as f32
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.next_f32(), self.next_f32(), self.next_f32()) * 2.0 - 1.0;
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

#[test]
fn wgsl_lookup_forms_the_same_groups_as_the_core() {
    let mesh = common::two_spheres();
    let table = common::synthetic_table(&mesh);
    let env = common::test_env(256);
    let Some(renderer) = common::renderer_or_skip("wgsl_lookup_forms_the_same_groups_as_the_core", &mesh, Some(&table), &env) else {
        return;
    };
    let baked = BakedMesh::new(mesh.clone(), table, "synthetic").expect("table fits mesh");

    // Random queries: wo mostly above the vertex's horizon (some below, to pin the clamp);
    // k1 the exact reflection, as the renderers pass it
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let queries: Vec<ProbeQuery> = (0..20_000)
        .map(|i| {
            let vertex = (rng.next_f32() * mesh.vertex_count() as f32) as u32 % mesh.vertex_count() as u32;
            let n = mesh.normals()[vertex as usize];
            let mut wo = rng.unit();
            if i % 10 != 0 && wo.dot(n) < 0.0 {
                wo = mirrorbake_core::frame::reflect(wo, n);
            }
            let k1 = mirrorbake_core::frame::reflect(-wo, n);
            ProbeQuery { wo_world: wo.to_array(), vertex, k1_dir_world: k1.to_array(), _pad: 0 }
        })
        .collect();
    let results = renderer.probe_lookup(&queries, 0.0).expect("probe");

    // Compare per bounce count: W_g within 1e-4; d_g within 1e-4 where the group weighs enough
    // for its direction to be defined (GPU acos/atan2 differ from the CPU's by ~1e-6 rad)
    let (mut worst_w, mut worst_d, mut worst_l, mut multi) = (0.0f32, 0.0f32, 0.0f32, 0usize);
    let mut failures = Vec::new();
    for (q, r) in queries.iter().zip(&results) {
        let cpu = baked.lookup_with_k1(q.vertex as usize, Vec3::from_array(q.wo_world), Vec3::from_array(q.k1_dir_world));
        if cpu.groups().len() > 1 {
            multi += 1;
        }
        let gpu_groups: Vec<(u8, f32, Vec3)> =
            (0..r.len as usize).map(|g| (r.k[g] as u8, r.weight[g], Vec3::new(r.dir_world[g][0], r.dir_world[g][1], r.dir_world[g][2]))).collect();
        for k in 0..=8u8 {
            let c = cpu.groups().iter().find(|g| g.k == k);
            let g = gpu_groups.iter().find(|g| g.0 == k);
            let (cw, gw) = (c.map_or(0.0, |c| c.weight), g.map_or(0.0, |g| g.1));
            worst_w = worst_w.max((cw - gw).abs());
            if (cw - gw).abs() > 1e-4 {
                failures.push(format!("vertex {} wo {:?}: k = {k}: W cpu {cw} gpu {gw}", q.vertex, q.wo_world));
            }
            if let (Some(c), Some(g)) = (c, g) {
                if c.weight > 1e-3 {
                    let e = (c.dir_world - g.2).length();
                    worst_d = worst_d.max(e);
                    if e > 1e-4 {
                        failures.push(format!("vertex {} wo {:?}: k = {k}: d cpu {} gpu {}", q.vertex, q.wo_world, c.dir_world, g.2));
                    }
                }
            }
        }
        let l_cpu = cpu.radiance(|d| env.radiance(d));
        let l_gpu = Vec3::new(r.radiance[0], r.radiance[1], r.radiance[2]);
        worst_l = worst_l.max((l_cpu - l_gpu).abs().max_element() / l_cpu.max_element().max(0.05));
    }
    println!("{} queries ({multi} with several groups): worst |ΔW| {worst_w:.2e}, |Δd| {worst_d:.2e}, relative ΔL {worst_l:.2e}", queries.len());
    assert!(multi > 1000, "the synthetic table should give many multi-group lookups, got {multi}");
    assert!(failures.is_empty(), "{} mismatches, first: {:#?}", failures.len(), &failures[..failures.len().min(10)]);
    // Radiance: bilinear texture filtering on the GPU vs the CPU's; bounded by lavapipe at 2e-3
    assert!(worst_l < 2e-3, "relative radiance error {worst_l}");
}
