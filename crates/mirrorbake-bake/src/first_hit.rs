//! The first rays of the bake: per vertex, its S sample rays reflected about the vertex normal,
//! all leaving one point, and the triangle each hits first, or [`NO_HIT`]. `bench bake` times
//! these alone (they are the rays `../shared/bench/embree_rays.py` gives Embree); the
//! chained-table experiment (`mirrorbake_render::modes::table_chain`) keeps the triangles.

use crate::bvh::{EscapeCut, LeafSkip};
use crate::trace::Tracer;
use mirrorbake_core::frame::{reflect, Frame};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::table::BakeParams;
use rayon::prelude::*;

pub const NO_HIT: u32 = u32::MAX;

/// One vertex's first rays, ready to trace (the bake's and [`first_hits`]'s): their origin and
/// directions, the leaves around the vertex they cannot hit, and the escape cut that proves
/// most of those that leave the object at once (`bvh/escape.rs`). Kept from vertex to vertex
/// so that its buffers are reused.
#[derive(Default)]
pub struct FirstRays {
    /// The vertex offset along its normal: every sample's reflected ray lies in the normal's
    /// hemisphere, so that is the side it leaves from.
    pub origin: Vec3,
    /// Sample s's ray, the view direction reflected about the vertex normal.
    pub dirs: Vec<Vec3>,
    /// What the rays' walks skip: the leaves wholly below the tangent plane that they would
    /// test ([`crate::Bvh::leaves_below`]) and the tree outside the escape cut.
    pub skip: LeafSkip,
    cut: EscapeCut,
}

impl FirstRays {
    /// The first rays of vertex `v` for the view directions `sample_dirs` (in the vertex frame).
    pub fn prepare(&mut self, tracer: &Tracer, sample_dirs: &[Vec3], v: usize) {
        let (p, n) = (tracer.mesh.positions()[v], tracer.mesh.normals()[v]);
        let frame = Frame::from_normal(n);
        self.origin = p + tracer.offset * n;
        // Every first ray r has r · n ≥ 0 (up to round-off on the horizon ring) and starts
        // `offset` above the tangent plane: leaves wholly below the plane halfway up can be
        // skipped, and most rays that leave at once need no walk
        tracer.bvh.leaves_below(self.origin, n, p.dot(n) + 0.5 * tracer.offset, &mut self.skip);
        self.dirs.clear();
        self.dirs.extend(sample_dirs.iter().map(|wo_local| reflect(-frame.to_world(*wo_local), n)));
        tracer.bvh.escape_cut(self.origin, n, tracer.bvh.escape_plane(p, n, tracer.offset), &mut self.cut, &mut self.skip);
        tracer.bvh.mark_escaping(&mut self.cut, &self.dirs);
    }

    /// Whether ray `s` is proven to leave the object without a walk (it hits nothing).
    #[inline]
    pub fn escapes(&self, s: usize) -> bool {
        self.cut.escapes(s)
    }
}

/// `first_hit[v * S + s]`: the first triangle hit by sample s of vertex v. Runs in the current
/// rayon pool.
pub fn first_hits(tracer: &Tracer, params: &BakeParams) -> Vec<u32> {
    let s_count = params.layout.count();
    let dirs: Vec<_> = (0..s_count as u32).map(|i| params.layout.direction(i)).collect();
    let mut out = vec![NO_HIT; tracer.mesh.vertex_count() * s_count];
    const CHUNK: usize = 64;
    out.par_chunks_mut(s_count * CHUNK).enumerate().for_each(|(chunk, rows)| {
        let mut first = FirstRays::default();
        for (i, row) in rows.chunks_mut(s_count).enumerate() {
            first.prepare(tracer, &dirs, chunk * CHUNK + i);
            for (s, (slot, &r)) in row.iter_mut().zip(&first.dirs).enumerate() {
                if first.escapes(s) {
                    continue;
                }
                if let Some(hit) = tracer.bvh.intersect_skipping(first.origin, r, f32::INFINITY, &first.skip) {
                    *slot = hit.triangle;
                }
            }
        }
    });
    out
}
