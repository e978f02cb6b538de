//! For the chained-table experiment (`mirrorbake_render::modes::table_chain`): per vertex and
//! sample, the triangle the sample's reflected ray hits first, or [`NO_HIT`]. One ray per
//! sample, the same rays as the bake's first bounce.

use crate::trace::Tracer;
use mirrorbake_core::frame::{reflect, Frame};
use mirrorbake_core::table::BakeParams;
use rayon::prelude::*;

pub const NO_HIT: u32 = u32::MAX;

/// `first_hit[v * S + s]`: the first triangle hit by sample s of vertex v.
pub fn first_hits(tracer: &Tracer, params: &BakeParams) -> Vec<u32> {
    let s_count = params.layout.count();
    let dirs: Vec<_> = (0..s_count as u32).map(|i| params.layout.direction(i)).collect();
    let mesh = tracer.mesh;
    let mut out = vec![NO_HIT; mesh.vertex_count() * s_count];
    out.par_chunks_mut(s_count).enumerate().for_each(|(v, row)| {
        let n = mesh.normals()[v];
        let frame = Frame::from_normal(n);
        let origin = mesh.positions()[v] + tracer.offset * n;
        for (s, wo_local) in dirs.iter().enumerate() {
            let r = reflect(-frame.to_world(*wo_local), n);
            if let Some(sp) = tracer.hit_point(origin, r) {
                row[s] = sp.hit.triangle;
            }
        }
    });
    out
}
