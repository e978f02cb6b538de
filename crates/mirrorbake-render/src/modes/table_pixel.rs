//! `table-pixel` (our extension of the paper): the lookup at the pixel's own view direction
//! against each of the triangle's three vertex tables, blended barycentrically. Groups with
//! k = 1 use the pixel's own `reflect(view, n)`, so where no corner self-reflects the result is
//! exactly `envmap`.

use super::{LaterBounces, Shading, SurfaceHit};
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
        let env = |d| self.s.env.radiance(d);
        let corners = hit.corners(baked);
        let light = match self.s.later {
            _ if self.s.material.is_mirror() => baked.blend_radiance(&corners, -hit.d, hit.r, env),
            LaterBounces::F0Power => baked.blend_radiance_with(&corners, -hit.d, hit.r, env, |k| self.s.later_reflectance(k)),
            LaterBounces::Throughput(t) => baked.blend_radiance_per_sample(&corners, -hit.d, hit.r, env, |i| t[i]),
            LaterBounces::MeanCosine(c) => baked.blend_radiance_per_sample(&corners, -hit.d, hit.r, env, |i| {
                let k = baked.table.k[i];
                if k < 2 {
                    return Vec3::ONE;
                }
                self.s.material.reflectance(f32::from(c[i]) / 255.0).powf(f32::from(k - 1))
            }),
        };
        self.s.first_reflectance(hit) * light
    }
}
