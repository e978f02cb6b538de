//! Mirror paths (SPEC "Material" and "Bounce limit"): reflect about the interpolated shading
//! normal at every hit, offset each new origin along the geometric normal toward the side the
//! reflected ray leaves from, and stop when the ray leaves the object or after K reflections.

use crate::bvh::{Bvh, Hit, LeafSkip};
use mirrorbake_core::frame::reflect;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::{interpolate, interpolate_normal, Mesh};
use mirrorbake_core::table::DEFAULT_OFFSET_SCALE;

/// How a mirror path ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PathEnd {
    /// Left the object after `k` reflections travelling along `dir` (unit).
    Exit { k: u8, dir: Vec3 },
    /// Still hitting the object after K reflections: contributes black.
    Trapped,
}

/// A mesh with its BVH and the secondary-ray offset: everything a mirror path needs.
pub struct Tracer<'a> {
    pub mesh: &'a Mesh,
    pub bvh: &'a Bvh,
    /// Origin offset, world units: `offset_scale × bounding-box diagonal`.
    pub offset: f32,
}

/// A surface point reached by a ray: position, shading and geometric normal, both facing the
/// side the ray came from (two-sided mirror).
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub p: Vec3,
    pub n: Vec3,
    pub ng: Vec3,
    pub hit: Hit,
}

impl<'a> Tracer<'a> {
    pub fn new(mesh: &'a Mesh, bvh: &'a Bvh) -> Tracer<'a> {
        Tracer::with_offset_scale(mesh, bvh, DEFAULT_OFFSET_SCALE)
    }

    pub fn with_offset_scale(mesh: &'a Mesh, bvh: &'a Bvh, offset_scale: f32) -> Tracer<'a> {
        Tracer { mesh, bvh, offset: offset_scale * mesh.extent() }
    }

    /// Closest hit of the ray, resolved into a surface point whose normals face `-dir`.
    #[inline]
    pub fn hit_point(&self, origin: Vec3, dir: Vec3) -> Option<SurfacePoint> {
        self.hit_point_skipping(origin, dir, &LeafSkip::default())
    }

    /// As [`Tracer::hit_point`], not testing the leaves in `skip`.
    #[inline]
    pub fn hit_point_skipping(&self, origin: Vec3, dir: Vec3, skip: &LeafSkip) -> Option<SurfacePoint> {
        let hit = self.bvh.intersect_skipping(origin, dir, f32::INFINITY, skip)?;
        Some(self.surface_point(hit, dir))
    }

    /// The surface point of a ray's hit, its normals facing `-dir`.
    #[inline]
    fn surface_point(&self, hit: Hit, dir: Vec3) -> SurfacePoint {
        // The mesh's point and normals (Mesh::shading_normal), from the BVH's copy of them
        let c = self.bvh.corners(hit.triangle);
        let p = interpolate(c.p, hit.b1, hit.b2);
        let mut ng = c.ng;
        let mut n = interpolate_normal(c.n, hit.b1, hit.b2).unwrap_or(ng);
        // Two-sided: the side the ray arrives from is the front.
        if dir.dot(ng) > 0.0 {
            ng = -ng;
            n = -n;
        }
        SurfacePoint { p, n, ng, hit }
    }

    /// The origin for a ray leaving `p` along `dir`: offset along `ng` toward dir's side.
    #[inline]
    pub fn offset_origin(&self, p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
        let side = if dir.dot(ng) >= 0.0 { 1.0 } else { -1.0 };
        p + (side * self.offset) * ng
    }

    /// Follows a path that has just made its first reflection at a surface point: the ray leaves
    /// `origin` (already offset) along `dir`. `rays` counts the rays traced.
    pub fn follow(&self, origin: Vec3, dir: Vec3, max_bounces: u8, rays: &mut u64) -> PathEnd {
        self.follow_skipping(origin, dir, max_bounces, rays, &LeafSkip::default())
    }

    /// As [`Tracer::follow`], the first ray not testing the leaves in `first_skip` (which it
    /// cannot hit: see [`Bvh::leaves_below`]); the later rays test everything.
    pub fn follow_skipping(&self, origin: Vec3, dir: Vec3, max_bounces: u8, rays: &mut u64, first_skip: &LeafSkip) -> PathEnd {
        self.follow_with(origin, dir, max_bounces, rays, first_skip, |_, _| {})
    }

    /// As [`Tracer::follow_skipping`], calling `on_reflection(sp, dir)` at every later
    /// reflection on the object (the 2nd, 3rd, …; not at a hit past the K-th), `dir` the ray
    /// arriving there: what a material's Fresnel term needs (|dir · sp.n| is the cosine).
    #[inline]
    pub fn follow_with(&self, mut origin: Vec3, mut dir: Vec3, max_bounces: u8, rays: &mut u64, first_skip: &LeafSkip, mut on_reflection: impl FnMut(&SurfacePoint, Vec3)) -> PathEnd {
        let mut k = 1u8;
        let none = LeafSkip::default();
        let mut skip = first_skip;
        loop {
            *rays += 1;
            if k >= max_bounces {
                // The ray after the K-th reflection only asks whether it hits the object, which
                // an any-hit walk answers sooner: a trapped path's last ray, inside the body.
                return if self.bvh.occluded_skipping(origin, dir, f32::INFINITY, skip) { PathEnd::Trapped } else { PathEnd::Exit { k, dir } };
            }
            let Some(sp) = self.hit_point_skipping(origin, dir, skip) else {
                return PathEnd::Exit { k, dir };
            };
            on_reflection(&sp, dir);
            (origin, dir) = self.reflect_at(&sp, dir);
            k += 1;
            skip = &none;
        }
    }

    /// The ray reflected at `sp` (arriving along `dir`): its origin, offset, and direction.
    #[inline]
    fn reflect_at(&self, sp: &SurfacePoint, dir: Vec3) -> (Vec3, Vec3) {
        // Reflect about the shading normal, used even when r points below the surface.
        let r = reflect(dir, sp.n).normalize();
        (self.offset_origin(sp.p, sp.ng, r), r)
    }

    /// `N` paths followed at once, each `(origin, dir, first_skip)` as
    /// [`Tracer::follow_skipping`] takes them: bounce by bounce, the rays' walks interleaved
    /// ([`Bvh::trace_many`]), so that each one's waits on memory overlap the others' work; a
    /// path that ends drops out. The same ends as `N` `follow_skipping` calls, and as many rays.
    pub fn follow_many<const N: usize>(&self, paths: [(Vec3, Vec3, &LeafSkip); N], max_bounces: u8, rays: &mut u64) -> [PathEnd; N] {
        let none = LeafSkip::default();
        let mut queries = paths.map(|(origin, dir, skip)| (origin, dir, skip, false));
        let mut end = [None; N];
        let mut k = 1u8;
        loop {
            let live = end.map(|e| e.is_none());
            let count = live.iter().filter(|&&l| l).count();
            if count == 0 {
                return end.map(|e| e.expect("every path ended"));
            }
            *rays += count as u64;
            let last = k >= max_bounces;
            for q in &mut queries {
                q.3 = last;
            }
            let found = self.bvh.trace_many(&queries, live);
            for i in (0..N).filter(|&i| live[i]) {
                let dir = queries[i].1;
                end[i] = match found[i] {
                    Some(_) if last => Some(PathEnd::Trapped),
                    None => Some(PathEnd::Exit { k, dir }),
                    Some(hit) => {
                        (queries[i].0, queries[i].1) = self.reflect_at(&self.surface_point(hit, dir), dir);
                        queries[i].2 = &none;
                        None
                    }
                };
            }
            k += 1;
        }
    }
}
