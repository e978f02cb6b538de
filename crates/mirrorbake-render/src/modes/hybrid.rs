//! `hybrid` (beyond the paper): the tables only say *where* self-reflection can happen. A sample
//! is ray traced when any corner table of its triangle has a sample with k ≠ 1 in the cell
//! around the view direction (or, with dilation d, in the cells up to d steps around it, to
//! stay conservative between samples); everything else is exact environment mapping.

use super::{Shading, SurfaceHit};
use crate::film::{Counts, PixelShader};
use mirrorbake_core::glam::Vec3;

/// Rays leaving within this cosine of the triangle's own plane are traced (see `shade`).
pub const GRAZING_COS: f32 = 0.0;

pub struct Hybrid<'a> {
    pub s: &'a Shading<'a>,
    pub dilation: u32,
}

impl PixelShader for Hybrid<'_> {
    #[inline]
    fn shade(&self, hit: &SurfaceHit, counts: &mut Counts) -> Vec3 {
        let baked = self.s.baked.expect("hybrid renders need a table");
        let wo = -hit.d;
        // The mirror direction about the interpolated normal can dip below the triangle itself
        // (smooth normals on coarse meshes): such rays hit the neighbouring triangles, which no
        // vertex table can know, so they are traced too.
        let grazing = hit.r.dot(hit.sp.ng) < GRAZING_COS;
        let flagged = hit.back_facing || grazing || hit.corners(baked).iter().any(|&(v, _)| baked.may_self_reflect_dilated(v, wo, self.dilation));
        if flagged {
            counts.traced_samples += 1;
            self.s.trace(hit, &mut counts.secondary_rays)
        } else {
            self.s.env.radiance(hit.r)
        }
    }
}
