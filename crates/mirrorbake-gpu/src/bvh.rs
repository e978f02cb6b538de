//! The BVH of `hybrid`, `raytrace` and `bake --gpu`: mirrorbake-bake's binary tree (obvhs PLOC +
//! reinsertion, before the bake collapses it to 4 and 8 wide), flattened into the two storage
//! buffers that `shaders/trace.wgsl` traverses.

use mirrorbake_core::mesh::Mesh;
use obvhs::aabb::Aabb;
use obvhs::bvh2::{node::Bvh2Node, Bvh2};
use obvhs::triangle::Triangle;

/// One child of an inner node, as its parent stores it: the child's box, and what it is.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuChild {
    pub lo: [f32; 3],
    /// An inner node's index into [`GpuBvh::nodes`], or [`LEAF`] | a leaf's one triangle in
    /// leaf order.
    pub index: u32,
    pub hi: [f32; 3],
    pub pad: u32,
}

/// The bit of [`GpuChild::index`] that marks a leaf (`LEAF` in `trace.wgsl`). Every leaf holds
/// one triangle, as [`mirrorbake_bake::bvh::binary_tree`] and [`median_split_tree`] build them.
pub const LEAF: u32 = 1 << 31;

/// One inner node of the binary tree holding both children's boxes, field for field WGSL's
/// `BvhNode` (64 bytes): one fetch tests both children, and the walk goes into the nearer one
/// first (Aila & Laine, "Understanding the efficiency of ray traversal on GPUs", 2009).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuBvhNode {
    pub children: [GpuChild; 2],
}

/// The entries of the WGSL walk's stack (`TRAVERSAL_STACK` in `trace.wgsl`): it holds at most one
/// far child per level of inner nodes, so no tree deeper than this is handed to it.
pub const TRAVERSAL_STACK: usize = 96;

/// The flattened BVH (WGSL layout in `trace.wgsl`).
pub struct GpuBvh {
    /// The inner nodes, the root first, each after its parent (depth first, the first child's
    /// subtree before the second's).
    pub nodes: Vec<GpuBvhNode>,
    /// Six per triangle in leaf order: v0, v1, v2, n0, n1, n2 (w unused).
    pub tris: Vec<[f32; 4]>,
    /// The mesh triangle index of each leaf-order triangle (the shaders need none).
    pub leaf_triangles: Vec<u32>,
    /// Levels of inner nodes on the longest path from the root: at most [`TRAVERSAL_STACK`].
    pub depth: usize,
}

impl GpuBvh {
    pub fn build(mesh: &Mesh) -> GpuBvh {
        if mesh.triangles().is_empty() {
            // One degenerate triangle (det 0: never hit) in both children of the root
            let child = GpuChild { lo: [0.0; 3], index: LEAF, hi: [0.0; 3], pad: 0 };
            return GpuBvh { nodes: vec![GpuBvhNode { children: [child; 2] }], tris: vec![[0.0; 4]; 6], leaf_triangles: vec![u32::MAX], depth: 1 };
        }
        let triangles = mirrorbake_bake::bvh::mesh_triangles(mesh);
        GpuBvh::from_tree(mesh, &triangles, mirrorbake_bake::bvh::binary_tree(&triangles))
    }

    /// The flattened `bvh2` (a binary tree over `triangles`, the mesh's, one per leaf), or a
    /// median split's tree when `bvh2` is too deep for the walk's stack.
    fn from_tree(mesh: &Mesh, triangles: &[Triangle], mut bvh2: Bvh2) -> GpuBvh {
        let (p, n, tri_ids) = (mesh.positions(), mesh.normals(), mesh.triangles());
        // Boxes padded a little so that rays along a flat face do not slip past the slab test
        let pad = 1e-5 * mesh.extent().max(1e-30);
        let (mut nodes, mut depth) = flatten(&bvh2, pad);
        if depth > TRAVERSAL_STACK {
            // PLOC bounds no depth; a median split's depth is log2 of the triangle count
            bvh2 = median_split_tree(triangles);
            (nodes, depth) = flatten(&bvh2, pad);
            debug_assert!(depth <= TRAVERSAL_STACK);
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
        GpuBvh { nodes, tris, leaf_triangles: bvh2.primitive_indices.clone(), depth }
    }
}

/// The inner nodes of `bvh2` with their children's padded boxes, in depth-first order, and the
/// tree's depth in inner nodes.
fn flatten(bvh2: &Bvh2, pad: f32) -> (Vec<GpuBvhNode>, usize) {
    let child = |i: u32| {
        let node = &bvh2.nodes[i as usize];
        let (lo, hi) = (node.aabb.min - pad, node.aabb.max + pad);
        // An inner node's index in `nodes` is set once it is placed
        assert!(node.prim_count <= 1, "a leaf of {} triangles: the walk takes one", node.prim_count);
        let index = if node.prim_count == 1 { LEAF | node.first_index } else { 0 };
        GpuChild { lo: lo.to_array(), index, hi: hi.to_array(), pad: 0 }
    };
    let root = &bvh2.nodes[0];
    if root.prim_count > 0 {
        // A one-leaf tree: the leaf in both children (the second test never finds a closer hit)
        return (vec![GpuBvhNode { children: [child(0); 2] }], 1);
    }
    let mut nodes: Vec<GpuBvhNode> = Vec::with_capacity(bvh2.nodes.len() / 2);
    let mut depth = 0;
    // (bvh2 inner node, its depth, the slot in `nodes` that points at it)
    let mut todo = vec![(0u32, 1usize, None::<(usize, usize)>)];
    while let Some((i, level, parent)) = todo.pop() {
        let at = nodes.len();
        if let Some((node, slot)) = parent {
            let c: &mut GpuChild = &mut nodes[node].children[slot];
            c.index = at as u32;
        }
        let first = bvh2.nodes[i as usize].first_index;
        let children = [child(first), child(first + 1)];
        nodes.push(GpuBvhNode { children });
        depth = depth.max(level);
        // The second child pushed first, so the first child's subtree follows its parent
        for slot in [1, 0] {
            if bvh2.nodes[(first + slot as u32) as usize].prim_count == 0 {
                todo.push((first + slot as u32, level + 1, Some((at, slot))));
            }
        }
    }
    (nodes, depth)
}

/// A binary tree of one triangle per leaf, split at the median centroid along the widest axis
/// of the centroids' box: depth ⌈log2 n⌉ whatever the mesh. Written here because obvhs's
/// builders bound no depth; only meshes on which PLOC's tree outgrows the walk's stack get it.
fn median_split_tree(triangles: &[Triangle]) -> Bvh2 {
    let centroid = |t: u32| {
        let tri = &triangles[t as usize];
        (tri.v0 + tri.v1 + tri.v2) / 3.0
    };
    let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
    let mut nodes = vec![Bvh2Node::default(); 2 * triangles.len() - 1];
    // (node, its range of `order`); children are allocated in pairs after their parent
    let mut next = 1usize;
    let mut todo = vec![(0usize, 0usize, triangles.len())];
    while let Some((node, start, end)) = todo.pop() {
        let mut aabb = Aabb::empty();
        let mut centres = Aabb::empty();
        for &t in &order[start..end] {
            let tri = &triangles[t as usize];
            aabb.extend(tri.v0);
            aabb.extend(tri.v1);
            aabb.extend(tri.v2);
            centres.extend(centroid(t));
        }
        nodes[node].aabb = aabb;
        if end - start == 1 {
            nodes[node].first_index = start as u32;
            nodes[node].prim_count = 1;
            continue;
        }
        let axis = centres.diagonal().max_position();
        let mid = start + (end - start) / 2;
        // Ties broken by triangle index: the same tree every run
        order[start..end].select_nth_unstable_by(mid - start, |&a, &b| centroid(a)[axis].total_cmp(&centroid(b)[axis]).then(a.cmp(&b)));
        nodes[node].first_index = next as u32;
        nodes[node].prim_count = 0;
        todo.push((next, start, mid));
        todo.push((next + 1, mid, end));
        next += 2;
    }
    Bvh2 { nodes, primitive_indices: order, ..Default::default() }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every leaf reached once from the root, inner nodes after their parents, the depth as
    /// reported and within the walk's stack; the leaf order a permutation of the triangles.
    fn check(b: &GpuBvh, triangles: usize) {
        let (mut prims, mut inner, mut depth) = (vec![0u32; b.tris.len() / 6], 0usize, 0usize);
        let mut todo = vec![(0usize, 1usize)];
        while let Some((node, level)) = todo.pop() {
            inner += 1;
            depth = depth.max(level);
            for c in &b.nodes[node].children {
                if c.index & LEAF == 0 {
                    assert!(c.index as usize > node, "child {} of {node} comes before it", c.index);
                    todo.push((c.index as usize, level + 1));
                } else {
                    prims[(c.index & !LEAF) as usize] += 1;
                }
            }
        }
        assert_eq!(inner, b.nodes.len());
        assert!(prims.iter().all(|&n| n == 1), "every leaf-order triangle in one leaf");
        assert_eq!((b.depth, b.leaf_triangles.len()), (depth, triangles));
        assert!(depth <= TRAVERSAL_STACK);
        let mut order = b.leaf_triangles.clone();
        order.sort_unstable();
        assert!(order.iter().enumerate().all(|(i, &t)| t as usize == i));
    }

    #[test]
    fn every_leaf_hangs_once_under_the_root() {
        let mesh = mirrorbake_assets::builtin_mesh("teapot").expect("teapot");
        check(&GpuBvh::build(&mesh), mesh.triangle_count());
    }

    #[test]
    fn the_shader_walks_with_the_stack_the_build_allows_for() {
        let wgsl = include_str!("shaders/trace.wgsl");
        assert!(wgsl.contains(&format!("const TRAVERSAL_STACK: u32 = {TRAVERSAL_STACK}u;")));
    }

    #[test]
    fn a_tree_too_deep_for_the_walk_is_built_by_median_splits() {
        let teapot = mirrorbake_assets::builtin_mesh("teapot").expect("teapot");
        let sub = Mesh::new("part", teapot.positions().to_vec(), Some(teapot.normals().to_vec()), teapot.triangles()[..300].to_vec()).expect("mesh");
        let triangles = mirrorbake_bake::bvh::mesh_triangles(&sub);
        let leaf = |i: usize| Bvh2Node { aabb: triangles[i].aabb(), prim_count: 1, first_index: i as u32, ..Default::default() };
        // A chain (each inner node a leaf and the next inner node), 299 levels deep
        let mut nodes = vec![Bvh2Node { aabb: Aabb::empty(), prim_count: 0, first_index: 1, ..Default::default() }];
        for i in 0..299 {
            nodes.push(leaf(i));
            nodes.push(if i == 298 { leaf(299) } else { Bvh2Node { aabb: Aabb::empty(), prim_count: 0, first_index: nodes.len() as u32 + 1, ..Default::default() } });
        }
        let chain = Bvh2 { nodes, primitive_indices: (0..300).collect(), ..Default::default() };
        assert_eq!(flatten(&chain, 0.0).1, 299);
        let b = GpuBvh::from_tree(&sub, &triangles, chain);
        check(&b, 300);
        assert_eq!(b.depth, 9, "a median split of 300 triangles has 9 levels of inner nodes");
    }
}
