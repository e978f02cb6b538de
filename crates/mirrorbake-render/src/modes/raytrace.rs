//! `raytrace`: Whitted mirror recursion against the same mesh, up to K reflections; a path still
//! on the object after its K-th reflection is black. The ground truth of every comparison.

use super::{Shading, SurfaceHit};
use crate::film::{Counts, PixelShader};
use mirrorbake_core::glam::Vec3;

pub struct Raytrace<'a> {
    pub s: &'a Shading<'a>,
}

impl PixelShader for Raytrace<'_> {
    #[inline]
    fn shade(&self, hit: &SurfaceHit, counts: &mut Counts) -> Vec3 {
        counts.traced_samples += 1;
        self.s.trace(hit, &mut counts.secondary_rays)
    }
}
