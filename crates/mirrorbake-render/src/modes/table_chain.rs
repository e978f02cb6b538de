//! `table-pixel` with chained tables: an experiment on the paper's measured weakness (exit
//! directions interpolated across space). Besides k and the exit direction, each sample with
//! k ≥ 2 keeps the triangle its reflected ray hits first. At render time every such corner
//! sample re-derives the first reflection exactly: the pixel's own reflected ray is met with
//! that triangle's plane, the shading normal there reflects it, and the rest of the path is
//! looked up in the tables of that triangle's vertices (recursively, [`CHAIN_DEPTH`] levels;
//! deeper, the tables' exit directions). A two-bounce path whose first hit lies on the stored
//! triangle becomes exact. Not a default: `mirrorbake study --chain` measures it.

use super::{Shading, SurfaceHit};
use crate::film::{Counts, PixelShader};
use mirrorbake_bake::first_hit::NO_HIT;
use mirrorbake_core::frame::reflect;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::table::{BakedMesh, TRAPPED};

/// Levels of re-derived reflections before the tables' own exit directions take over.
pub const CHAIN_DEPTH: u32 = 2;

pub struct TableChain<'a> {
    pub s: &'a Shading<'a>,
    /// `first_hit[v * S + s]`, from `mirrorbake_bake::first_hit::first_hits`.
    pub first_hit: &'a [u32],
}

impl TableChain<'_> {
    /// Radiance along a path at surface point `p` (on a triangle with barycentric corners
    /// `corners`), arriving along `d`, leaving along the exact `r`, after `depth` reflections.
    fn blend(&self, baked: &BakedMesh, corners: &[(usize, f32); 3], p: Vec3, d: Vec3, r: Vec3, depth: u32) -> Vec3 {
        let layout = baked.table.header.params.layout;
        let s_count = layout.count();
        let wo = -d;
        let mut k1_weight = 0.0;
        let mut sum = Vec3::ZERO;
        for &(v, w) in corners {
            if w <= 0.0 {
                continue;
            }
            let cell = layout.cell(baked.frame(v).to_local(wo));
            for (s, ws) in cell {
                if ws <= 0.0 {
                    continue;
                }
                let i = v * s_count + s as usize;
                match baked.table.k[i] {
                    1 => k1_weight += w * ws,
                    TRAPPED => {}
                    _ => sum += (w * ws) * self.follow(baked, i, p, r, depth),
                }
            }
        }
        sum + k1_weight * self.s.env.radiance(r)
    }

    /// Sample `i` says the ray from `p` along `r` hits the object: re-derive that hit on the
    /// sample's stored first triangle, or use the sample's exit direction past CHAIN_DEPTH.
    fn follow(&self, baked: &BakedMesh, i: usize, p: Vec3, r: Vec3, depth: u32) -> Vec3 {
        let tri = self.first_hit[i];
        let exit = || self.s.env.radiance(baked.table.header.params.quantizer.decode(baked.table.exit[i] as u32));
        if depth >= CHAIN_DEPTH || tri == NO_HIT {
            return exit();
        }
        let mesh = &baked.mesh;
        let t = mesh.triangles()[tri as usize];
        let [a, b, c] = t.map(|j| mesh.positions()[j as usize]);
        let ng = (b - a).cross(c - a);
        let denom = ng.dot(r);
        if denom.abs() < 1e-12 {
            return exit();
        }
        let dist = ng.dot(a - p) / denom;
        if dist <= 0.0 {
            return exit();
        }
        // The hit on the triangle's plane, barycentrics clamped onto the triangle
        let q = p + dist * r;
        let (b1, b2) = clamped_barycentrics(a, b, c, q);
        let q = a * (1.0 - b1 - b2) + b * b1 + c * b2;
        let mut n = mesh.shading_normal(tri as usize, b1, b2);
        if r.dot(ng) > 0.0 {
            n = -n;
        }
        let r2 = reflect(r, n).normalize();
        if depth + 1 >= self.s.max_bounces as u32 {
            return Vec3::ZERO;
        }
        let corners = [(t[0] as usize, 1.0 - b1 - b2), (t[1] as usize, b1), (t[2] as usize, b2)];
        self.blend(baked, &corners, q, r, r2, depth + 1)
    }
}

/// Barycentrics (of b, c) of the point of triangle abc nearest to `q`'s projection.
fn clamped_barycentrics(a: Vec3, b: Vec3, c: Vec3, q: Vec3) -> (f32, f32) {
    let (e1, e2, d) = (b - a, c - a, q - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let det = d11 * d22 - d12 * d12;
    if det <= 0.0 {
        return (1.0 / 3.0, 1.0 / 3.0);
    }
    let mut b1 = (d22 * d1 - d12 * d2) / det;
    let mut b2 = (d11 * d2 - d12 * d1) / det;
    b1 = b1.max(0.0);
    b2 = b2.max(0.0);
    let s = b1 + b2;
    if s > 1.0 {
        b1 /= s;
        b2 /= s;
    }
    (b1, b2)
}

impl PixelShader for TableChain<'_> {
    fn shade(&self, hit: &SurfaceHit, _: &mut Counts) -> Vec3 {
        let baked = self.s.baked.expect("table-chain renders need a table");
        if hit.back_facing {
            return self.s.env.radiance(hit.r);
        }
        self.blend(baked, &hit.corners(baked), hit.sp.p, hit.d, hit.r, 0)
    }
}
