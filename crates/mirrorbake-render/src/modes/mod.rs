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
use mirrorbake_core::material::Material;
use mirrorbake_core::table::BakedMesh;

/// How the table modes weigh a metal's reflections after the first, whose angles the table
/// does not keep (docs/metals.md compares them).
#[derive(Clone, Debug, Default)]
pub enum LaterBounces {
    /// F0^(k − 1): the reflectance at normal incidence per later reflection. No data, any
    /// material: the default.
    #[default]
    F0Power,
    /// The exact RGB throughput of the later reflections per table sample (`v · S + s`), for
    /// the one material it was computed with (`mirrorbake_bake::later`).
    Throughput(std::sync::Arc<Vec<Vec3>>),
    /// The mean cosine of the later reflections per table sample, quantised to a byte
    /// (c̄ = q / 255): F(c̄)^(k − 1), for any material.
    MeanCosine(std::sync::Arc<Vec<u8>>),
}

impl LaterBounces {
    /// The byte per sample of [`LaterBounces::MeanCosine`], from the re-traced cosines.
    pub fn mean_cosine(mean_cos: &[f32]) -> LaterBounces {
        LaterBounces::MeanCosine(std::sync::Arc::new(mean_cos.iter().map(|&c| (c.clamp(0.0, 1.0) * 255.0).round() as u8).collect()))
    }
}

/// What every mode shades with.
pub struct Shading<'a> {
    pub tracer: Tracer<'a>,
    /// The environment, already rotated for this view.
    pub env: &'a EnvMap,
    pub baked: Option<&'a BakedMesh>,
    pub max_bounces: u8,
    /// The object's material: its Fresnel term multiplies every reflection on the object.
    pub material: Material,
    /// The table modes' model of a metal's later reflections.
    pub later: &'a LaterBounces,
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

    /// The ray-traced radiance of a camera hit: Whitted mirror recursion up to K reflections,
    /// each reflection's Fresnel term exact (at its own angle) for a metal.
    #[inline]
    pub fn trace(&self, hit: &SurfaceHit, rays: &mut u64) -> Vec3 {
        let origin = self.tracer.offset_origin(hit.sp.p, hit.sp.ng, hit.r);
        if self.material.is_mirror() {
            return match self.tracer.follow(origin, hit.r, self.max_bounces, rays) {
                mirrorbake_bake::PathEnd::Exit { dir, .. } => self.env.radiance(dir),
                mirrorbake_bake::PathEnd::Trapped => Vec3::ZERO,
            };
        }
        let mut throughput = self.first_reflectance(hit);
        let end = self.tracer.follow_with(origin, hit.r, self.max_bounces, rays, &Default::default(), |sp, dir| {
            throughput *= self.material.reflectance(dir.dot(sp.n).abs());
        });
        match end {
            mirrorbake_bake::PathEnd::Exit { dir, .. } => throughput * self.env.radiance(dir),
            mirrorbake_bake::PathEnd::Trapped => Vec3::ZERO,
        }
    }

    /// The material's reflectance at the camera hit (the first reflection), exact per pixel.
    #[inline]
    pub fn first_reflectance(&self, hit: &SurfaceHit) -> Vec3 {
        self.material.reflectance(hit.d.dot(hit.sp.n).abs())
    }

    /// The throughput the table modes give the reflections after the first of a k-bounce
    /// sample, whose angles the table does not keep: F0^(k − 1) (reflectance at normal
    /// incidence; exact for the mirror, 1). docs/metals.md compares it with the exact one.
    #[inline]
    pub fn later_reflectance(&self, k: u8) -> Vec3 {
        if self.material.is_mirror() || k <= 1 {
            return Vec3::ONE;
        }
        self.material.f0().powf(f32::from(k - 1))
    }
}
