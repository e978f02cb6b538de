//! `envmap`: Blinn–Newell environment mapping. One reflection about the shading normal, the
//! object never occludes itself.

use super::{Shading, SurfaceHit};
use crate::film::{Counts, PixelShader};
use mirrorbake_core::glam::Vec3;

pub struct Envmap<'a> {
    pub s: &'a Shading<'a>,
}

impl PixelShader for Envmap<'_> {
    #[inline]
    fn shade(&self, hit: &SurfaceHit, _: &mut Counts) -> Vec3 {
        self.s.first_reflectance(hit) * self.s.env.radiance(hit.r)
    }
}
