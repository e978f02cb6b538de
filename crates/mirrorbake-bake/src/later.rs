//! The reflections after the first of every self-reflecting sample, for the table modes with a
//! metal (docs/metals.md, "The table modes' later bounces"). The table keeps a k ≥ 2 sample's
//! bounce count and exit direction but not the angles of its later reflections, which a
//! conductor's Fresnel term needs. This re-traces each such sample exactly as the bake does and
//! records what the candidate representations would store: the exact RGB throughput of the
//! later reflections for one material, and the mean cosine of those reflections (material
//! independent).

use crate::bvh::Bvh;
use crate::first_hit::FirstRays;
use crate::trace::{PathEnd, Tracer};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::material::Material;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::Table;
use rayon::prelude::*;

/// Per sample of the table (`v · S + s`); k < 2 and trapped samples hold `Vec3::ONE` and 1.
#[derive(Clone, Debug, Default)]
pub struct LaterBounces {
    /// Π F(cos θ_i) over the reflections 2..=k, per RGB channel, for the material given.
    pub throughput: Vec<Vec3>,
    /// The mean of cos θ_i = |d_i · n_i| over the reflections 2..=k.
    pub mean_cos: Vec<f32>,
}

/// Re-traces every k ≥ 2 sample of `table` (a whole table of `mesh`), with `material`'s Fresnel
/// term for the throughput. Deterministic: each sample's path is the bake's.
pub fn later_bounces(mesh: &Mesh, table: &Table, material: &Material) -> LaterBounces {
    let params = &table.header.params;
    let s = params.layout.count();
    let bvh = Bvh::build(mesh);
    let tracer = Tracer::with_offset_scale(mesh, &bvh, params.offset_scale);
    let sample_dirs: Vec<Vec3> = (0..s as u32).map(|i| params.layout.direction(i)).collect();
    let mut throughput = vec![Vec3::ONE; table.k.len()];
    let mut mean_cos = vec![1.0f32; table.k.len()];
    throughput.par_chunks_mut(s).zip(mean_cos.par_chunks_mut(s)).enumerate().for_each(|(v, (tv, cv))| {
        let k = table.k_of(v);
        if k.iter().all(|&ks| ks < 2) {
            return;
        }
        // The bake's origin, sample rays and first-ray walk (bake.rs, bake_tile)
        let mut first = FirstRays::default();
        first.prepare(&tracer, &sample_dirs, v);
        let mut rays = 0;
        for (si, &r) in first.dirs.iter().enumerate() {
            if k[si] < 2 {
                continue;
            }
            let (mut t, mut sum, mut count) = (Vec3::ONE, 0.0f32, 0u32);
            let end = tracer.follow_with(first.origin, r, params.max_bounces, &mut rays, &first.skip, |sp, dir| {
                let c = dir.dot(sp.n).abs();
                t *= material.reflectance(c);
                sum += c;
                count += 1;
            });
            debug_assert!(matches!(end, PathEnd::Exit { k, .. } if k == table.k_of(v)[si]), "the re-trace must follow the bake's path");
            tv[si] = t;
            cv[si] = if count > 0 { sum / count as f32 } else { 1.0 };
        }
    });
    LaterBounces { throughput, mean_cos }
}
