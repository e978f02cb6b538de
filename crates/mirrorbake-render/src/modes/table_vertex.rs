//! `table-vertex`: the paper's evaluation. Once per vertex per frame, the lookup for the view
//! direction from the camera to that vertex; across each triangle either the three radiances
//! are blended (Gouraud, [`VertexInterp::Radiance`]) or, where the three vertices agree on one
//! bounce count, their exit directions are blended and the environment is read per pixel
//! ([`VertexInterp::Direction`]).

use super::{Shading, SurfaceHit};
use crate::film::{Counts, PixelShader};
use crate::scene::VertexInterp;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::table::Lookup;
use rayon::prelude::*;

pub struct TableVertex<'a> {
    s: &'a Shading<'a>,
    interp: VertexInterp,
    /// Per vertex: the lookup result and its radiance.
    lookups: Vec<Lookup>,
    radiance: Vec<Vec3>,
}

impl<'a> TableVertex<'a> {
    /// The per-vertex pass: one lookup per vertex for the camera at `eye`.
    pub fn prepare(s: &'a Shading<'a>, eye: Vec3, interp: VertexInterp) -> TableVertex<'a> {
        let baked = s.baked.expect("table-vertex renders need a table");
        let positions = baked.mesh.positions();
        let lookups: Vec<Lookup> = (0..positions.len())
            .into_par_iter()
            .map(|v| baked.lookup(v, (eye - positions[v]).normalize_or(baked.frame(v).n)))
            .collect();
        let radiance = lookups.par_iter().map(|l| l.radiance_with(|d| s.env.radiance(d), |k| s.later_reflectance(k))).collect();
        TableVertex { s, interp, lookups, radiance }
    }
}

impl PixelShader for TableVertex<'_> {
    #[inline]
    fn shade(&self, hit: &SurfaceHit, _: &mut Counts) -> Vec3 {
        let baked = self.s.baked.expect("table-vertex renders need a table");
        // The first reflection's Fresnel term is exact at the pixel; the table's later ones
        // (F0^(k − 1)) are in the per-vertex radiance
        let first = self.s.first_reflectance(hit);
        if hit.back_facing {
            return first * self.s.env.radiance(hit.r);
        }
        let corners = hit.corners(baked);
        if self.interp == VertexInterp::Direction {
            let groups = corners.map(|(v, _)| self.lookups[v].groups());
            let single = groups.iter().all(|g| g.len() == 1);
            if single && groups.iter().all(|g| g[0].k == groups[0][0].k) {
                return match groups[0][0].k {
                    // All three corners leave after one reflection: the exact per-pixel mirror.
                    1 => first * self.s.env.radiance(hit.r),
                    mirrorbake_core::table::TRAPPED => Vec3::ZERO,
                    k => {
                        let d: Vec3 = corners.iter().zip(&groups).map(|(&(_, w), g)| w * g[0].dir_world).sum();
                        first * self.s.later_reflectance(k) * self.s.env.radiance(d.normalize_or(hit.r))
                    }
                };
            }
        }
        first * corners.iter().map(|&(v, w)| w * self.radiance[v]).sum::<Vec3>()
    }
}
