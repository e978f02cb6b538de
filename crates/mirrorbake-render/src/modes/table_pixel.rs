//! `table-pixel` (our extension of the paper): the lookup at the pixel's own view direction
//! against each of the triangle's three vertex tables, blended barycentrically. Groups with
//! k = 1 use the pixel's own `reflect(view, n)`, so where no corner self-reflects the result is
//! exactly `envmap`.

use super::{Shading, SurfaceHit};
use crate::film::{Counts, PixelShader};
use mirrorbake_core::glam::Vec3;

pub struct TablePixel<'a> {
    pub s: &'a Shading<'a>,
}

impl PixelShader for TablePixel<'_> {
    #[inline]
    fn shade(&self, hit: &SurfaceHit, _: &mut Counts) -> Vec3 {
        let baked = self.s.baked.expect("table-pixel renders need a table");
        if hit.back_facing {
            // The tables hold the front hemisphere only: the back of a surface gets envmap.
            return self.s.first_reflectance(hit) * self.s.env.radiance(hit.r);
        }
        self.s.first_reflectance(hit) * baked.blend_radiance_with(&hit.corners(baked), -hit.d, hit.r, |d| self.s.env.radiance(d), |k| self.s.later_reflectance(k))
    }
}
