//! The BVH over the mesh: the only file that touches obvhs. A compressed wide BVH (CWBVH,
//! Ylitie et al. 2017) built with PLOC + reinsertion; closest-hit queries return the triangle,
//! its barycentrics and the distance.

use mirrorbake_core::glam::{Vec3, Vec3A};
use mirrorbake_core::mesh::Mesh;
use obvhs::{
    cwbvh::{builder::build_cwbvh_from_tris, CwBvh},
    ray::{Ray, RayHit},
    rt_triangle::RtTriangle,
    triangle::Triangle,
    BvhBuildParams,
};
use std::time::Duration;

/// A closest hit: triangle index (into `Mesh::triangles`), distance and barycentrics (b1, b2) of
/// the triangle's second and third corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub triangle: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
}

pub struct Bvh {
    bvh: CwBvh,
    /// Triangles in BVH primitive order (so a leaf's primitives sit next to each other).
    tris: Vec<RtTriangle>,
    /// BVH primitive slot → mesh triangle index.
    tri_index: Vec<u32>,
}

impl Bvh {
    /// Builds the BVH over all triangles of `mesh`.
    pub fn build(mesh: &Mesh) -> Bvh {
        let p = mesh.positions();
        let triangles: Vec<Triangle> = mesh
            .triangles()
            .iter()
            .map(|t| Triangle { v0: p[t[0] as usize].into(), v1: p[t[1] as usize].into(), v2: p[t[2] as usize].into() })
            .collect();
        // medium_build: PLOC with reinsertion, no pre-splits. On the 25k-triangle teapot it builds
        // in milliseconds and traces as fast as slow_build (measured with `mirrorbake bench bake`).
        let bvh = build_cwbvh_from_tris(&triangles, BvhBuildParams::medium_build(), &mut Duration::default());
        let tri_index: Vec<u32> = bvh.primitive_indices.clone();
        let tris = tri_index.iter().map(|&i| RtTriangle::from(&triangles[i as usize])).collect();
        Bvh { bvh, tris, tri_index }
    }

    /// Closest hit along `origin + t·dir`, t in (0, t_max).
    #[inline]
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, t_max);
        let mut hit = RayHit::none();
        if !self.bvh.ray_traverse(ray, &mut hit, |r, id| intersect_triangle(&self.tris[id], r)) {
            return None;
        }
        let slot = hit.primitive_id as usize;
        let tri = &self.tris[slot];
        // RtTriangle stores e1 = v0 − v1 and e2 = v2 − v0; solve for the barycentrics of v1, v2.
        let bary = tri.compute_barycentric(&ray);
        Some(Hit { triangle: self.tri_index[slot], t: hit.t, b1: bary.x, b2: bary.y })
    }

    /// Whether anything is hit along `origin + t·dir`, t in (0, t_max).
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, t_max);
        !self.bvh.ray_traverse_miss(ray, |r, id| intersect_triangle(&self.tris[id], r))
    }
}

/// Möller–Trumbore on obvhs's triangle layout (e1 = v0 − v1, e2 = v2 − v0), with a small
/// tolerance on the barycentrics. obvhs's own test rejects −0.0, so a ray through the shared
/// edge of two triangles can miss both; mirrors between flat grids hit edges exactly.
#[inline(always)]
fn intersect_triangle(tri: &RtTriangle, ray: &Ray) -> f32 {
    const BARY_TOLERANCE: f32 = -1e-6;
    let c = tri.v0 - ray.origin;
    let r = ray.direction.cross(c);
    let det = tri.ng.dot(ray.direction);
    if det == 0.0 {
        return f32::INFINITY;
    }
    let inv_det = 1.0 / det;
    let u = r.dot(tri.e2) * inv_det;
    let v = r.dot(tri.e1) * inv_det;
    let w = 1.0 - u - v;
    if u >= BARY_TOLERANCE && v >= BARY_TOLERANCE && w >= BARY_TOLERANCE {
        let t = tri.ng.dot(c) * inv_det;
        if t > ray.tmin && t < ray.tmax {
            return t;
        }
    }
    f32::INFINITY
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_triangles() -> Mesh {
        let p = vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(-1.0, -1.0, -2.0),
            Vec3::new(1.0, -1.0, -2.0),
            Vec3::new(0.0, 1.0, -2.0),
        ];
        Mesh::new("test", p, None, vec![[0, 1, 2], [3, 4, 5]]).unwrap()
    }

    #[test]
    fn closest_hit_and_barycentrics() {
        let mesh = two_triangles();
        let bvh = Bvh::build(&mesh);
        let hit = bvh.intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z, f32::INFINITY).unwrap();
        assert_eq!(hit.triangle, 0);
        assert!((hit.t - 5.0).abs() < 1e-5);
        // Reconstruct the hit point from the barycentrics.
        let [a, b, c] = mesh.triangles()[0].map(|i| mesh.positions()[i as usize]);
        let p = a * (1.0 - hit.b1 - hit.b2) + b * hit.b1 + c * hit.b2;
        assert!((p - Vec3::new(0.0, 0.0, 0.0)).length() < 1e-5, "{p}");
        let hit = bvh.intersect(Vec3::new(0.0, 0.0, -1.0), Vec3::NEG_Z, f32::INFINITY).unwrap();
        assert_eq!(hit.triangle, 1);
        assert!(bvh.intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::Z, f32::INFINITY).is_none());
        assert!(bvh.intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z, 4.0).is_none());
        assert!(bvh.occluded(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z, 6.0));
    }

    #[test]
    fn rays_through_shared_edges_and_vertices_hit() {
        // A 4 × 4 grid of unit squares; aim at every edge midpoint and vertex.
        let mut p = vec![];
        for j in 0..=4 {
            for i in 0..=4 {
                p.push(Vec3::new(i as f32 - 2.0, 0.0, j as f32 - 2.0));
            }
        }
        let mut t = vec![];
        for j in 0..4u32 {
            for i in 0..4u32 {
                let a = j * 5 + i;
                t.push([a, a + 5, a + 1]);
                t.push([a + 1, a + 5, a + 6]);
            }
        }
        let bvh = Bvh::build(&Mesh::new("grid", p, None, t).unwrap());
        for j in 1..8 {
            for i in 1..8 {
                let target = Vec3::new(i as f32 * 0.5 - 2.0, 0.0, j as f32 * 0.5 - 2.0);
                for origin in [Vec3::new(0.3, 2.0, -0.7), Vec3::new(-1.0, 1.0, 1.0), target + Vec3::Y] {
                    let dir = (target - origin).normalize();
                    assert!(bvh.intersect(origin, dir, f32::INFINITY).is_some(), "ray to {target} from {origin} missed");
                }
            }
        }
    }
}
