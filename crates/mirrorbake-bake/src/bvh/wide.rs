//! An 8-wide tree for closest-hit rays on x86-64 CPUs with AVX2, chosen at run time
//! ([`wide_enabled`]); the 4-wide SSE2 tree stays for every other CPU and for the region queries
//! (`walk`, `leaves_below`, `occluded`). The binary tree is collapsed a second time, eight
//! children per node instead of four, over the same leaves (the 4-wide tree's packets of up to
//! four triangles, tested with the same SSE2 code): the walk visits fewer, wider nodes, and one
//! AVX2 slab test covers all eight boxes. Box tests only cull (the boxes are padded), and the
//! triangle tests are the same operations, so every hit distance is the 4-wide walk's bit for bit;
//! between triangles hit at exactly the same distance both walks name the lower index
//! (`RayData::nearer_triangle`), so every hit is the 4-wide walk's.

use super::{Bvh, LEAF, STACK, W};
use obvhs::bvh2::Bvh2;
use std::mem::MaybeUninit;

pub(super) const W8: usize = 8;
/// The most boxes a walk may start from (an escape cut's, `bvh/escape.rs`): four nodes' worth.
pub(super) const START_NODES: usize = 4;
pub(super) const START_BOXES: usize = START_NODES * W8;
/// A ray that enters more of a cut's boxes than this walks from the root instead (so a start
/// pushes at most this many less one; callgrind,
/// `bake teapot` and slices of `teapot:56`: 8 beats 4, and more is no better).
const START_WALKS: usize = 8;

/// An 8-wide node, laid out as [`super::Node`]: `b[2 * axis]` the children's minima,
/// `b[2 * axis + 1]` their maxima.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
pub(super) struct Node8 {
    pub(super) b: [[f32; W8]; 6],
    pub(super) child: [u32; W8],
    pub(super) valid: u32,
}

/// The 8-wide tree: its nodes, root (a node, or a leaf for a mesh of ≤ 4 triangles) and the
/// stack its deepest path needs.
pub(super) struct Wide {
    pub(super) nodes: Vec<Node8>,
    pub(super) root: u32,
    pub(super) stack_need: usize,
}

/// Whether this process uses the 8-wide tree: an x86-64 CPU with AVX2, unless
/// `MIRRORBAKE_BVH_WIDTH=4` asks for the 4-wide one (to measure one against the other).
pub fn wide_enabled() -> bool {
    std::env::var("MIRRORBAKE_BVH_WIDTH").map_or(true, |v| v.trim() != "4") && cpu_has_avx2()
}

/// Whether the CPU can run the 8-wide walk.
pub(super) fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl Wide {
    /// Collapses `bvh2` (`counts`: triangles under each node) into 8-wide nodes whose leaves are
    /// `leaf_of[i]`, the 4-wide tree's leaf for binary node i; boxes padded by `pad`.
    pub(super) fn build(bvh2: &Bvh2, counts: &[u32], leaf_of: &[u32], pad: f32) -> Wide {
        let mut nodes = vec![];
        let mut max_depth = 0;
        let root = collapse(bvh2, counts, leaf_of, pad, 0, 1, &mut nodes, &mut max_depth);
        Wide { nodes, root, stack_need: (W8 - 1) * max_depth + 2 }
    }
}

#[allow(clippy::too_many_arguments)]
fn collapse(bvh2: &Bvh2, counts: &[u32], leaf_of: &[u32], pad: f32, i: usize, depth: usize, nodes: &mut Vec<Node8>, max_depth: &mut usize) -> u32 {
    *max_depth = (*max_depth).max(depth);
    if leaf_of[i] != u32::MAX {
        return leaf_of[i];
    }
    // Open the largest child (by surface area) that is no leaf until there are eight
    let first = bvh2.nodes[i].first_index as usize;
    let mut kids = vec![first, first + 1];
    while kids.len() < W8 {
        let open = kids
            .iter()
            .enumerate()
            .filter(|(_, &k)| leaf_of[k] == u32::MAX)
            .max_by(|a, b| bvh2.nodes[*a.1].aabb.half_area().total_cmp(&bvh2.nodes[*b.1].aabb.half_area()))
            .map(|(j, _)| j);
        let Some(j) = open else { break };
        let k = kids.swap_remove(j);
        let f = bvh2.nodes[k].first_index as usize;
        kids.push(f);
        kids.push(f + 1);
    }
    let index = nodes.len();
    nodes.push(Node8 { b: [[0.0; W8]; 6], child: [0; W8], valid: 0 });
    let mut node = nodes[index];
    for (slot, &k) in kids.iter().enumerate() {
        let aabb = bvh2.nodes[k].aabb;
        for axis in 0..3 {
            node.b[2 * axis][slot] = aabb.min[axis] - pad;
            node.b[2 * axis + 1][slot] = aabb.max[axis] + pad;
        }
        node.child[slot] = collapse(bvh2, counts, leaf_of, pad, k, depth + 1, nodes, max_depth);
        node.valid |= 1 << slot;
    }
    nodes[index] = node;
    let _ = counts;
    index as u32
}

#[cfg(target_arch = "x86_64")]
pub(super) mod avx2 {
    use super::*;
    use crate::bvh::{insert_hits, pop_nearer, push_all_but_nearest, reciprocal, RayData};
    use mirrorbake_core::glam::Vec3;
    use std::arch::x86_64::*;

    /// A ray's origin and reciprocal direction in eight lanes, and its entry planes.
    struct Ray8 {
        o: [__m256; 3],
        inv: [__m256; 3],
        near: [usize; 3],
    }

    impl Ray8 {
        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn new(origin: Vec3, dir: Vec3) -> Ray8 {
            let inv = [reciprocal(dir.x), reciprocal(dir.y), reciprocal(dir.z)];
            Ray8 {
                o: [_mm256_set1_ps(origin.x), _mm256_set1_ps(origin.y), _mm256_set1_ps(origin.z)],
                inv: [_mm256_set1_ps(inv[0]), _mm256_set1_ps(inv[1]), _mm256_set1_ps(inv[2])],
                near: inv.map(|i| usize::from(i < 0.0)),
            }
        }
    }

    /// Which of the rays leaving one origin enter any of the boxes `relative` over t in
    /// [0, ∞): per 8 rays a mask in `enters`, bit i for ray 8c + i. The boxes are given less the
    /// origin (x min, x max, y min, y max, z min, z max: the f32 differences the walk's slab
    /// test forms first) and the rays by their reciprocal directions ([`reciprocal`]), `inv`,
    /// padded to a multiple of 8. It is the walk's own test ([`boxes8`]) with rays in the lanes
    /// instead of boxes: min and max of the two planes' products are the near and far products
    /// the walk picks by the direction's sign (rounding keeps their order), so where a ray
    /// misses here, the walk, whose t_max is never larger, does not enter that box either.
    ///
    /// # Safety
    /// The CPU must have AVX2; `inv`'s arrays hold at least `8 · enters.len()` values.
    #[target_feature(enable = "avx2")]
    pub(in crate::bvh) unsafe fn rays_entering(relative: &[[f32; 6]], inv: [&[f32]; 3], enters: &mut [u8]) {
        for (c, mask) in enters.iter_mut().enumerate() {
            let inv = inv.map(|i| _mm256_loadu_ps(i[8 * c..8 * c + 8].as_ptr()));
            let mut hit = 0u32;
            for b in relative {
                let mut tn = _mm256_setzero_ps();
                let mut tf = _mm256_set1_ps(f32::INFINITY);
                for a in 0..3 {
                    let t0 = _mm256_mul_ps(_mm256_set1_ps(b[2 * a]), inv[a]);
                    let t1 = _mm256_mul_ps(_mm256_set1_ps(b[2 * a + 1]), inv[a]);
                    tn = _mm256_max_ps(tn, _mm256_min_ps(t0, t1));
                    tf = _mm256_min_ps(tf, _mm256_max_ps(t0, t1));
                }
                hit |= _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32;
                if hit == 0xff {
                    break;
                }
            }
            *mask = hit as u8;
        }
    }

    /// The slab test of `r` against the eight boxes of `node` over t in [0, t_max]: the hit mask
    /// and the entry distances (the 4-wide test's operations, eight lanes at a time).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn boxes8(node: &Node8, r: &Ray8, t_max: f32) -> (u32, [f32; W8]) {
        let mut tn = _mm256_setzero_ps();
        let mut tf = _mm256_set1_ps(t_max);
        for a in 0..3 {
            // Node8 is 32-byte aligned and each plane is 32 bytes
            let n = _mm256_load_ps(node.b[2 * a + r.near[a]].as_ptr());
            let f = _mm256_load_ps(node.b[2 * a + 1 - r.near[a]].as_ptr());
            tn = _mm256_max_ps(tn, _mm256_mul_ps(_mm256_sub_ps(n, r.o[a]), r.inv[a]));
            tf = _mm256_min_ps(tf, _mm256_mul_ps(_mm256_sub_ps(f, r.o[a]), r.inv[a]));
        }
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32 & node.valid;
        let mut out = [0.0f32; W8];
        _mm256_storeu_ps(out.as_mut_ptr(), tn);
        (mask, out)
    }

    impl Bvh {
        /// The closest-hit walk of the 8-wide tree: [`Bvh::closest`] step for step (descend
        /// nearest child first, push the rest farthest first, pop only what is nearer than the
        /// closest hit), with eight lanes. Kept a copy rather than made generic over the width:
        /// the SIMD types differ and the AVX2 code must sit inside a `target_feature` function.
        ///
        /// With `ANY` it returns at the first hit it finds (the any-hit query: its leaf lane and
        /// t, not the closest). Until that hit it is the closest-hit walk step for step, so the
        /// two agree exactly on whether anything is hit.
        ///
        /// With `start` (a vertex's escape cut, as nodes whose children are the cut's boxes) it
        /// tests the ray against those boxes first: no hit if it enters none, the walk from the
        /// boxes it enters if there are at most [`START_WALKS`], else the walk from the root.
        ///
        /// # Safety
        /// The CPU must have AVX2 ([`wide_enabled`]); `stack` needs `wide.stack_need` entries,
        /// and [`START_WALKS`] more with a `start` (its boxes lie below the root, so it needs
        /// fewer, but the bound is cheap).
        #[target_feature(enable = "avx2")]
        pub(in crate::bvh) unsafe fn closest8<const ANY: bool>(&self, wide: &Wide, origin: Vec3, dir: Vec3, t_max: f32, skip: &[u32], start: &[Node8], stack: &mut [MaybeUninit<(u32, f32)>]) -> (u32, f32) {
            let r4 = RayData::new(origin, dir);
            let r = Ray8::new(origin, dir);
            let mut best_t = t_max;
            let mut best = u32::MAX;
            let mut best_id = u32::MAX;
            let mut sp = 0usize;
            let mut cur = wide.root;
            if !start.is_empty() {
                // From the boxes of a vertex's escape cut (which hold every triangle the ray can
                // hit): the ones it enters, nearest taken first, the rest pushed farthest first.
                // A ray that enters many of them walks from the root instead, where whole
                // subtrees of them are passed over with one box test once a hit is found
                let mut hits = [(0u32, [0.0f32; W8]); START_NODES];
                let mut n = 0;
                for (node, hit) in start.iter().zip(&mut hits) {
                    *hit = boxes8(node, &r, best_t);
                    n += hit.0.count_ones() as usize;
                }
                if n == 0 {
                    return (best, best_t);
                }
                if n <= START_WALKS {
                    let mut order = [(0u32, 0.0f32); START_BOXES];
                    let mut n = 0;
                    for (node, (mask, tn)) in start.iter().zip(&hits) {
                        n = insert_hits(&mut order, n, &node.child, *mask, tn);
                    }
                    cur = push_all_but_nearest(&order[..n], stack, &mut sp);
                }
            }
            'walk: loop {
                while cur & LEAF == 0 {
                    let node = &wide.nodes[cur as usize];
                    let (mask, tn) = boxes8(node, &r, best_t);
                    if mask == 0 {
                        match pop_nearer(stack, &mut sp, best_t) {
                            Some(c) => {
                                cur = c;
                                continue 'walk;
                            }
                            None => break 'walk,
                        }
                    }
                    if mask & (mask - 1) == 0 {
                        cur = node.child[mask.trailing_zeros() as usize];
                        continue;
                    }
                    // Two or more hits: sort them by entry distance, farthest pushed first
                    let mut order = [(0u32, 0.0f32); W8];
                    let n = insert_hits(&mut order, 0, &node.child, mask, &tn);
                    cur = push_all_but_nearest(&order[..n], stack, &mut sp);
                }
                if !skip.contains(&cur) {
                    let leaf = &self.leaves[(cur & !LEAF) as usize];
                    if let Some((lane, t)) = r4.nearer_triangle(leaf, best_t, best_id) {
                        best_t = t;
                        best = (cur & !LEAF) * W as u32 + lane as u32;
                        best_id = leaf.id[lane];
                        if ANY {
                            break 'walk;
                        }
                    }
                }
                match pop_nearer(stack, &mut sp, best_t) {
                    Some(c) => cur = c,
                    None => break 'walk,
                }
            }
            (best, best_t)
        }
    }
}

impl Bvh {
    /// The closest hit by the 8-wide walk (as [`Bvh::closest`]: leaf lane and t), when this BVH
    /// has the 8-wide tree: `None` otherwise. With `ANY`, the first hit found instead.
    #[inline]
    pub(super) fn closest_wide<const ANY: bool>(&self, origin: mirrorbake_core::glam::Vec3, dir: mirrorbake_core::glam::Vec3, t_max: f32, skip: &super::LeafSkip) -> Option<(u32, f32)> {
        #[cfg(target_arch = "x86_64")]
        if let Some(w) = &self.wide {
            // SAFETY: `wide` is built only when the CPU has AVX2 (wide_enabled); the stacks
            // have the entries the tree needs, and those a start from a cut adds
            let need = w.stack_need + if skip.start.is_empty() { 0 } else { START_WALKS };
            let (leaves, start) = (&skip.leaves[..], &skip.start[..]);
            return Some(unsafe {
                if need <= STACK {
                    self.closest8::<ANY>(w, origin, dir, t_max, leaves, start, &mut [const { MaybeUninit::uninit() }; STACK])
                } else {
                    self.closest8::<ANY>(w, origin, dir, t_max, leaves, start, &mut vec![MaybeUninit::uninit(); need])
                }
            });
        }
        let _ = (origin, dir, t_max, skip);
        None
    }
}
