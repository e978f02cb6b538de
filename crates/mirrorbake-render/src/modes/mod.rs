//! The rendering modes of SPEC "Modes every renderer offers", one per file. Each shades a camera
//! sample that hit the object; misses show the environment (in `film`).

pub mod envmap;
pub mod hybrid;
pub mod raytrace;
pub mod table_chain;
pub mod table_pixel;
pub mod table_vertex;

use mirrorbake_bake::{SurfacePoint, Tracer};
use mirrorbake_core::env::EnvMap;
use mirrorbake_core::frame::reflect;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::table::BakedMesh;

/// What every mode shades with.
pub struct Shading<'a> {
    pub tracer: Tracer<'a>,
    /// The environment, already rotated for this view.
    pub env: &'a EnvMap,
    pub baked: Option<&'a BakedMesh>,
    pub max_bounces: u8,
}

/// A camera sample on the object: the surface point (normals facing the camera), the incoming
/// direction and the mirror direction about the shading normal.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub sp: SurfacePoint,
    /// Camera ray direction (unit, toward the surface).
    pub d: Vec3,
    /// `reflect(d, n)`: the one-bounce mirror direction.
    pub r: Vec3,
    /// Whether the camera sees the back of the triangle (its winding faces away): the vertex
    /// tables cover the front hemisphere only.
    pub back_facing: bool,
}

impl SurfaceHit {
    /// The triangle's three vertex indices and their barycentric weights.
    #[inline]
    pub fn corners(&self, baked: &BakedMesh) -> [(usize, f32); 3] {
        let t = baked.mesh.triangles()[self.sp.hit.triangle as usize];
        let (b1, b2) = (self.sp.hit.b1, self.sp.hit.b2);
        [(t[0] as usize, 1.0 - b1 - b2), (t[1] as usize, b1), (t[2] as usize, b2)]
    }
}

impl Shading<'_> {
    /// Closest hit of the camera ray, with its mirror direction.
    #[inline]
    pub fn primary_hit(&self, origin: Vec3, d: Vec3) -> Option<SurfaceHit> {
        let sp = self.tracer.hit_point(origin, d)?;
        let back_facing = d.dot(self.tracer.mesh.face_normal(sp.hit.triangle as usize)) > 0.0;
        let r = reflect(d, sp.n).normalize();
        Some(SurfaceHit { sp, d, r, back_facing })
    }

    /// The ray-traced radiance of a camera hit: Whitted mirror recursion up to K reflections.
    #[inline]
    pub fn trace(&self, hit: &SurfaceHit, rays: &mut u64) -> Vec3 {
        let origin = self.tracer.offset_origin(hit.sp.p, hit.sp.ng, hit.r);
        match self.tracer.follow(origin, hit.r, self.max_bounces, rays) {
            mirrorbake_bake::PathEnd::Exit { dir, .. } => self.env.radiance(dir),
            mirrorbake_bake::PathEnd::Trapped => Vec3::ZERO,
        }
    }
}
