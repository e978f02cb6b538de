//! The `hybrid` and `raytrace` modes' BVH: mirrorbake-bake's binary tree (obvhs PLOC +
//! reinsertion, before the bake collapses it to 4 wide), flattened into the two storage buffers
//! that `shaders/trace.wgsl` traverses.

use glam::Vec3A;
use mirrorbake_core::mesh::Mesh;
use obvhs::triangle::Triangle;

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
    /// Six per triangle in leaf order: v0, v1, v2, n0, n1, n2 (w unused).
    pub tris: Vec<[f32; 4]>,
    /// The mesh triangle index of each leaf-order triangle (the shaders need none).
    pub leaf_triangles: Vec<u32>,
}

impl GpuBvh {
    pub fn build(mesh: &Mesh) -> GpuBvh {
        let p = mesh.positions();
        let n = mesh.normals();
        let tri_ids = mesh.triangles();
        if tri_ids.is_empty() {
            // An empty box (min > max): every ray misses
            return GpuBvh { nodes: vec![GpuBvhNode { lo: [1.0; 3], first: 0, hi: [-1.0; 3], count: 1, miss: u32::MAX, pad: [0; 3] }], tris: vec![[0.0; 4]; 6], leaf_triangles: vec![u32::MAX] };
        }
        let triangles: Vec<Triangle> = tri_ids
            .iter()
            .map(|t| Triangle {
                v0: Vec3A::from(p[t[0] as usize]),
                v1: Vec3A::from(p[t[1] as usize]),
                v2: Vec3A::from(p[t[2] as usize]),
            })
            .collect();
        let bvh2 = mirrorbake_bake::bvh::binary_tree(&triangles);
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
                    [q.x, q.y, q.z, 0.0]
                };
                let m = |j: usize| {
                    let q = n[ids[j] as usize];
                    [q.x, q.y, q.z, 0.0]
                };
                [v(0), v(1), v(2), m(0), m(1), m(2)]
            })
            .collect();
        GpuBvh { nodes, tris, leaf_triangles: bvh2.primitive_indices.clone() }
    }
}

#[cfg(test)]
mod tests {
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
        assert_eq!(prims, mesh.triangle_count());
        assert_eq!(steps, b.nodes.len());
        // The leaf order is a permutation of the mesh's triangles
        let mut order = b.leaf_triangles.clone();
        order.sort_unstable();
        assert!(order.iter().enumerate().all(|(i, &t)| t as usize == i));
    }
}
