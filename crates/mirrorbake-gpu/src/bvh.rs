//! The `hybrid` mode's BVH: a binary tree built on the CPU with obvhs (PLOC + reinsertion, the
//! `medium_build` parameters mirrorbake-bake uses), flattened into the two storage buffers that
//! `shaders/trace.wgsl` traverses.

use glam::Vec3A;
use mirrorbake_core::mesh::Mesh;
use obvhs::{
    bvh2::reinsertion::ReinsertionOptimizer, ploc::PlocBuilder, triangle::Triangle, BvhBuildParams,
};

/// One node, field for field WGSL's `BvhNode` (48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuBvhNode {
    pub lo: [f32; 3],
    pub first: u32,
    pub hi: [f32; 3],
    pub count: u32,
    /// The node to visit next when this one's subtree is done or missed (stackless traversal);
    /// `u32::MAX` ends it.
    pub miss: u32,
    pub pad: [u32; 3],
}

/// The flattened BVH (WGSL layout in `trace.wgsl`).
pub struct GpuBvh {
    /// Per node: box, first index, primitive count (WGSL `BvhNode`); a count of 0 is an inner
    /// node whose children are `first` and `first + 1`.
    pub nodes: Vec<GpuBvhNode>,
    /// Six per triangle in leaf order: v0, v1, v2 (w: the mesh triangle index as bits), n0, n1, n2.
    pub tris: Vec<[f32; 4]>,
}

impl GpuBvh {
    pub fn build(mesh: &Mesh) -> GpuBvh {
        let p = mesh.positions();
        let n = mesh.normals();
        let tri_ids = mesh.triangles();
        if tri_ids.is_empty() {
            // An empty box (min > max): every ray misses
            return GpuBvh { nodes: vec![GpuBvhNode { lo: [1.0; 3], first: 0, hi: [-1.0; 3], count: 1, miss: u32::MAX, pad: [0; 3] }], tris: vec![[0.0; 4]; 6] };
        }
        let triangles: Vec<Triangle> = tri_ids
            .iter()
            .map(|t| Triangle {
                v0: Vec3A::from(p[t[0] as usize]),
                v1: Vec3A::from(p[t[1] as usize]),
                v2: Vec3A::from(p[t[2] as usize]),
            })
            .collect();
        let params = BvhBuildParams::medium_build();
        let mut bvh2 = PlocBuilder::with_capacity(triangles.len()).build(
            params.ploc_search_distance,
            &triangles,
            (0..triangles.len() as u32).collect::<Vec<_>>(),
            params.sort_precision,
            params.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
        // Boxes padded a little so that rays along a flat face do not slip past the slab test
        let pad = 1e-5 * mesh.extent().max(1e-30);
        let mut nodes: Vec<GpuBvhNode> = bvh2
            .nodes
            .iter()
            .map(|node| {
                let (lo, hi) = (node.aabb.min - pad, node.aabb.max + pad);
                GpuBvhNode { lo: [lo.x, lo.y, lo.z], first: node.first_index, hi: [hi.x, hi.y, hi.z], count: node.prim_count, miss: u32::MAX, pad: [0; 3] }
            })
            .collect();
        // Miss links: the left child's is its sibling, the right child's its parent's
        let mut todo = vec![(0u32, u32::MAX)];
        while let Some((i, miss)) = todo.pop() {
            nodes[i as usize].miss = miss;
            if nodes[i as usize].count == 0 {
                let f = nodes[i as usize].first;
                todo.push((f, f + 1));
                todo.push((f + 1, miss));
            }
        }
        let tris = bvh2
            .primitive_indices
            .iter()
            .flat_map(|&t| {
                let ids = tri_ids[t as usize];
                let v = |j: usize| {
                    let q = p[ids[j] as usize];
                    [q.x, q.y, q.z, f32::from_bits(t)]
                };
                let m = |j: usize| {
                    let q = n[ids[j] as usize];
                    [q.x, q.y, q.z, 0.0]
                };
                [v(0), v(1), v(2), m(0), m(1), m(2)]
            })
            .collect();
        GpuBvh { nodes, tris }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// trace.wgsl's traversal, statement for statement, on the CPU.
    fn closest(b: &GpuBvh, o: Vec3, d: Vec3) -> Option<(u32, f32)> {
        let inv = Vec3::ONE / d;
        let entry = |n: u32, tmax: f32| {
            let nd = &b.nodes[n as usize];
            let lo = (Vec3::from(nd.lo) - o) * inv;
            let hi = (Vec3::from(nd.hi) - o) * inv;
            let (a, c) = (lo.min(hi), lo.max(hi));
            let t0 = a.max_element().max(0.0);
            let t1 = c.min_element().min(tmax);
            if t0 <= t1 { t0 } else { f32::INFINITY }
        };
        let mut best: Option<(u32, f32)> = None;
        let mut bt = f32::MAX;
        let mut node = 0u32;
        while node != u32::MAX {
            let nd = b.nodes[node as usize];
            if entry(node, bt).is_infinite() {
                node = nd.miss;
                continue;
            }
            if nd.count == 0 {
                node = nd.first;
                continue;
            }
            node = nd.miss;
            for i in nd.first..nd.first + nd.count {
                let v = |j: usize| Vec3::from_slice(&b.tris[6 * i as usize + j][..3]);
                let (v0, v1, v2) = (v(0), v(1), v(2));
                let (e1, e2) = (v0 - v1, v2 - v0);
                let ng = e1.cross(e2);
                let c = v0 - o;
                let r = d.cross(c);
                let det = ng.dot(d);
                if det == 0.0 {
                    continue;
                }
                let u = r.dot(e2) / det;
                let w = r.dot(e1) / det;
                let t = ng.dot(c) / det;
                if u >= -1e-6 && w >= -1e-6 && 1.0 - u - w >= -1e-6 && t > 0.0 && t < bt {
                    bt = t;
                    best = Some((i, t));
                }
            }
        }
        best
    }

    #[test]
    fn traversal_hits_a_sphere_from_outside() {
        let mesh = mirrorbake_assets::builtin_mesh("sphere").expect("built-in sphere");
        let (lo, hi) = mesh.bounds();
        println!("bounds {lo} {hi}, {} nodes", GpuBvh::build(&mesh).nodes.len());
        let b = GpuBvh::build(&mesh);
        let mut hits = 0;
        for i in 0..100 {
            let a = i as f32 * 0.0628;
            let o = Vec3::new(3.0 * a.cos(), 0.3, 3.0 * a.sin());
            let d = (Vec3::new(0.0, 0.1, 0.0) - o).normalize();
            let _ = closest(&b, o, d);
            if let Some((_, t)) = closest(&b, o, d) {
                let _ = t;
                hits += 1;
            }
        }
        assert_eq!(hits, 100);
        let mesh = mirrorbake_assets::builtin_mesh("teapot").expect("teapot");
        let b = GpuBvh::build(&mesh);
        let (lo, hi) = mesh.bounds();
        let c = (lo + hi) * 0.5;
        let root = b.nodes[0];
        println!("teapot {lo} {hi} root {root:?} children {:?} {:?}", b.nodes[root.first as usize], b.nodes[root.first as usize + 1]);
        let mut hits = 0;
        for i in 0..100 {
            let a = i as f32 * 0.0628;
            let o = c + Vec3::new(10.0 * a.cos(), 0.3, 10.0 * a.sin());
            if closest(&b, o, (c - o).normalize()).is_some() {
                hits += 1;
            }
        }
        assert_eq!(hits, 100);
    }
}

#[cfg(test)]
mod walk_tests {
    use super::*;

    #[test]
    fn the_miss_links_visit_every_leaf_once() {
        let mesh = mirrorbake_assets::builtin_mesh("teapot").expect("teapot");
        let b = GpuBvh::build(&mesh);
        let (mut node, mut prims, mut steps) = (0u32, 0usize, 0usize);
        while node != u32::MAX {
            let n = b.nodes[node as usize];
            steps += 1;
            if n.count == 0 {
                node = n.first;
            } else {
                prims += n.count as usize;
                node = n.miss;
            }
        }
        println!("nodes {} steps {steps} prims {prims} tris {}", b.nodes.len(), b.tris.len() / 6);
        assert_eq!(prims, mesh.triangle_count());
        assert_eq!(steps, b.nodes.len());
    }
}
