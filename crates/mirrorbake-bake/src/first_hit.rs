//! The first rays of the bake: per vertex, its S sample rays reflected about the vertex normal,
//! all leaving one point, and the triangle each hits first, or [`NO_HIT`]. `bench bake` times
//! these alone (they are the rays `../shared/bench/embree_rays.py` gives Embree); the
//! chained-table experiment (`mirrorbake_render::modes::table_chain`) keeps the triangles.

use crate::bvh::LeafSkip;
use crate::trace::Tracer;
use mirrorbake_core::frame::{reflect, Frame};
use mirrorbake_core::table::BakeParams;
use rayon::prelude::*;

pub const NO_HIT: u32 = u32::MAX;

/// `first_hit[v * S + s]`: the first triangle hit by sample s of vertex v. Runs in the current
/// rayon pool.
pub fn first_hits(tracer: &Tracer, params: &BakeParams) -> Vec<u32> {
    let s_count = params.layout.count();
    let dirs: Vec<_> = (0..s_count as u32).map(|i| params.layout.direction(i)).collect();
    let mesh = tracer.mesh;
    let mut out = vec![NO_HIT; mesh.vertex_count() * s_count];
    const CHUNK: usize = 64;
    out.par_chunks_mut(s_count * CHUNK).enumerate().for_each(|(chunk, rows)| {
        let mut skip = LeafSkip::default();
        for (i, row) in rows.chunks_mut(s_count).enumerate() {
            let v = chunk * CHUNK + i;
            let (p, n) = (mesh.positions()[v], mesh.normals()[v]);
            let frame = Frame::from_normal(n);
            // As the bake: one origin, and the leaves below the tangent plane skipped
            let origin = p + tracer.offset * n;
            tracer.bvh.leaves_below(origin, n, p.dot(n) + 0.5 * tracer.offset, &mut skip);
            for (slot, wo_local) in row.iter_mut().zip(&dirs) {
                let r = reflect(-frame.to_world(*wo_local), n);
                if let Some(hit) = tracer.bvh.intersect_skipping(origin, r, f32::INFINITY, &skip) {
                    *slot = hit.triangle;
                }
            }
        }
    });
    out
}
