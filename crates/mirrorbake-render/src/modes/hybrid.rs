//! `hybrid` (beyond the paper): ray trace only the samples whose mirror ray may hit the object
//! again; everything else is exact environment mapping. Two flags decide which ([`HybridFlag`]):
//! the triangle's direction mask (the default: `mirrorbake_core::visibility`, computed by
//! `mirrorbake_bake::visibility`), conservative by construction: a cell is clear only where no
//! ray leaving the triangle in that cell's directions can reach the mesh, so an untraced sample
//! is the ray-traced result exactly (docs/hybrid.md); or round one's table flag, the tables'
//! k ≠ 1 samples, kept to measure what the masks fixed. Rays that dip below the triangle are
//! traced by both.

use super::{Shading, SurfaceHit};
use crate::film::{Counts, PixelShader};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::visibility::DirectionMasks;

/// Which flag decides what is traced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HybridFlag {
    /// The direction masks: conservative by construction, never misses. A table baked with
    /// them (`bake --masks`, the `flags` preset) carries them; otherwise they are computed from
    /// the mesh when first needed, which costs seconds on a 25 k-triangle mesh (docs/hybrid.md).
    #[default]
    Conservative,
    /// Round one's flag: a sample is traced when a corner vertex's table has k ≠ 1 in the
    /// sample cell around the view direction, or the ray is grazing or back-facing. It misses
    /// self-reflections between samples and between vertices; `mirrorbake study` and
    /// `render --audit-misses` measure how many.
    TableSamples,
}

pub struct Hybrid<'a> {
    pub s: &'a Shading<'a>,
    pub masks: &'a DirectionMasks,
    pub flag: HybridFlag,
    /// Also trace the untraced samples and count those that reflect on the object (the study's
    /// "missed" column); the image stays the hybrid's.
    pub audit: bool,
}

impl PixelShader for Hybrid<'_> {
    #[inline]
    fn shade(&self, hit: &SurfaceHit, counts: &mut Counts) -> Vec3 {
        let flagged = match self.flag {
            HybridFlag::Conservative => self.masks.may_hit(
                self.s.tracer.mesh,
                hit.sp.hit.triangle as usize,
                usize::from(hit.back_facing),
                hit.r,
            ),
            HybridFlag::TableSamples => {
                let baked = self.s.baked.expect("the table-sample flag needs a table");
                hit.back_facing
                    || hit.r.dot(hit.sp.ng) < 0.0
                    || hit
                        .corners(baked)
                        .iter()
                        .any(|&(v, _)| baked.may_self_reflect_dilated(v, -hit.d, 0))
            }
        };
        if flagged {
            counts.traced_samples += 1;
            return self.s.trace(hit, &mut counts.secondary_rays);
        }
        if self.audit {
            let origin = self.s.tracer.offset_origin(hit.sp.p, hit.sp.ng, hit.r);
            let mut rays = 0;
            if !matches!(
                self.s
                    .tracer
                    .follow(origin, hit.r, self.s.max_bounces, &mut rays),
                mirrorbake_bake::PathEnd::Exit { k: 1, .. }
            ) {
                counts.missed_samples += 1;
            }
        }
        self.s.first_reflectance(hit) * self.s.env.radiance(hit.r)
    }
}
