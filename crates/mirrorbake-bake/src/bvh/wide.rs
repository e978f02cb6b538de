//! An 8-wide tree for closest-hit rays on x86-64 CPUs with AVX2, chosen at run time
//! ([`wide_enabled`]); the 4-wide SSE2 tree stays for every other CPU and for the region queries
//! (`walk`, `leaves_below`, `occluded`). The binary tree is collapsed a second time, eight
//! children per node instead of four, by the least-area plan ([`Plan`]), over the same leaves
//! (the 4-wide tree's packets of up to four triangles, tested with the same SSE2 code): the walk visits fewer, wider nodes, and one
//! AVX2 slab test covers all eight boxes. Box tests only cull (the boxes are padded), and the
//! triangle tests are the same operations, so every hit distance is the 4-wide walk's bit for bit;
//! between triangles hit at exactly the same distance both walks name the lower index
//! (`RayData::nearer_triangle`), so every hit is the 4-wide walk's.

use super::{Bvh, LEAF, STACK, W};
use obvhs::bvh2::Bvh2;
use std::mem::MaybeUninit;

pub(super) const W8: usize = 8;
/// The most boxes a walk may start from (an escape cut's, `bvh/escape.rs`): eight nodes' worth.
pub(super) const START_NODES: usize = 8;
pub(super) const START_BOXES: usize = START_NODES * W8;
/// A ray that enters more of a cut's boxes than this walks from the root instead (so a start
/// pushes at most this many less one; callgrind,
/// `bake teapot` and slices of `teapot:56`: 8 beats 4, and more is no better).
const START_WALKS: usize = 8;

/// An 8-wide node, laid out as [`super::Node`]: `b[2 * axis]` the children's minima,
/// `b[2 * axis + 1]` their maxima. 256 bytes either way; aligned to 64, four whole cache lines.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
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
    /// The most boxes an escape cut of this tree may hold (`bvh/escape.rs`, `cut_boxes_for`).
    pub(super) cut_boxes: usize,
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
    /// Collapses `bvh2` into 8-wide nodes whose leaves are `leaf_of[i]`, the 4-wide tree's leaf
    /// for binary node i; boxes padded by `pad`.
    pub(super) fn build(bvh2: &Bvh2, leaf_of: &[u32], pad: f32) -> Wide {
        let plan = Plan::new(bvh2, leaf_of);
        let mut nodes = vec![];
        let mut max_depth = 0;
        let root = emit_node(bvh2, leaf_of, &plan, pad, 0, 1, &mut nodes, &mut max_depth);
        // The cut's size needs the leaves' bytes too: Bvh::build_with sets it
        Wide { nodes, root, stack_need: (W8 - 1) * max_depth + 2, cut_boxes: START_BOXES }
    }
}

/// Which binary nodes become the 8-wide nodes: the choice with the least surface area summed
/// over them (the surface area heuristic with the leaves fixed: each leaf is tested as often
/// whatever holds it, so a collapse only changes how often a ray enters a node), by dynamic
/// programming over the binary tree (Ylitie et al. 2017, "Efficient incoherent ray traversal
/// on GPUs through compressed wide BVHs", section 4, without their leaf choice). For a binary
/// node n and j = 1..=8, `cost[n][j - 1]` is the least area of the nodes needed to stand for
/// n's subtree in at most j child slots of its parent: n itself as one slot (an 8-wide node
/// of its own), or its two children's subtrees in k and j − k slots. The greedy collapse it
/// replaced opened the largest child until there were eight.
struct Plan {
    /// Per binary node, its entry in `cost` and `split` (u32::MAX: a leaf, whose cost is 0).
    entry: Vec<u32>,
    cost: Vec<[f32; W8]>,
    /// Per j: 0 to keep the node whole, else the slots its first child's subtree takes.
    split: Vec<[u8; W8]>,
}

impl Plan {
    fn new(bvh2: &Bvh2, leaf_of: &[u32]) -> Plan {
        let mut plan = Plan { entry: vec![u32::MAX; bvh2.nodes.len()], cost: vec![], split: vec![] };
        // Children before parents, without recursion: a depth-first order reversed
        let mut order = vec![];
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            if leaf_of[i] != u32::MAX {
                continue;
            }
            order.push(i);
            let first = bvh2.nodes[i].first_index as usize;
            stack.extend([first, first + 1]);
        }
        for &i in order.iter().rev() {
            let first = bvh2.nodes[i].first_index as usize;
            let (a, b) = (plan.costs(first), plan.costs(first + 1));
            let (mut cost, mut split) = ([0.0f32; W8], [0u8; W8]);
            let whole = bvh2.nodes[i].aabb.half_area() + Plan::best_split(&a, &b).1;
            for j in 1..=W8 {
                (cost[j - 1], split[j - 1]) = (whole, 0);
                for k in 1..j {
                    let c = a[k - 1] + b[j - k - 1];
                    if c < cost[j - 1] {
                        (cost[j - 1], split[j - 1]) = (c, k as u8);
                    }
                }
            }
            plan.entry[i] = plan.cost.len() as u32;
            plan.cost.push(cost);
            plan.split.push(split);
        }
        plan
    }

    /// Node i's costs for 1..=8 slots (all 0 for a leaf).
    fn costs(&self, i: usize) -> [f32; W8] {
        match self.entry[i] {
            u32::MAX => [0.0; W8],
            e => self.cost[e as usize],
        }
    }

    /// The slots (k, 8 − k) to share between two children whose subtrees cost `a` and `b`
    /// when their parent is an 8-wide node, and the cost.
    fn best_split(a: &[f32; W8], b: &[f32; W8]) -> (usize, f32) {
        (1..W8).map(|k| (k, a[k - 1] + b[W8 - k - 1])).fold((1, f32::INFINITY), |best, c| if c.1 < best.1 { c } else { best })
    }

    /// The binary nodes that stand for node i's subtree in at most `j` slots, in tree order.
    fn slots(&self, bvh2: &Bvh2, i: usize, j: usize, out: &mut Vec<usize>) {
        let e = self.entry[i];
        let k = if e == u32::MAX { 0 } else { self.split[e as usize][j - 1] as usize };
        if k == 0 {
            out.push(i);
        } else {
            let first = bvh2.nodes[i].first_index as usize;
            self.slots(bvh2, first, k, out);
            self.slots(bvh2, first + 1, j - k, out);
        }
    }
}

/// The 8-wide node for binary node i (no leaf), and below it those its plan holds.
#[allow(clippy::too_many_arguments)]
fn emit_node(bvh2: &Bvh2, leaf_of: &[u32], plan: &Plan, pad: f32, i: usize, depth: usize, nodes: &mut Vec<Node8>, max_depth: &mut usize) -> u32 {
    *max_depth = (*max_depth).max(depth);
    if leaf_of[i] != u32::MAX {
        return leaf_of[i];
    }
    let first = bvh2.nodes[i].first_index as usize;
    let (k, _) = Plan::best_split(&plan.costs(first), &plan.costs(first + 1));
    let mut kids = Vec::with_capacity(W8);
    plan.slots(bvh2, first, k, &mut kids);
    plan.slots(bvh2, first + 1, W8 - k, &mut kids);
    let index = nodes.len();
    nodes.push(Node8 { b: [[0.0; W8]; 6], child: [0; W8], valid: 0 });
    let mut node = nodes[index];
    for (slot, &c) in kids.iter().enumerate() {
        let aabb = bvh2.nodes[c].aabb;
        for axis in 0..3 {
            node.b[2 * axis][slot] = aabb.min[axis] - pad;
            node.b[2 * axis + 1][slot] = aabb.max[axis] + pad;
        }
        node.child[slot] = emit_node(bvh2, leaf_of, plan, pad, c, depth + 1, nodes, max_depth);
        node.valid |= 1 << slot;
    }
    nodes[index] = node;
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

    /// What [`prefetch`] asks for of a node, a leaf or a triangle's corners: their first two
    /// cache lines. Measured on `teapot:177` slices (1 thread, two builds at once): asking for
    /// the pushed children and the closest hit's corners took the trace 0.93–0.97 × the time,
    /// asking for every line of them was slower than two, one line no faster than none.
    const PREFETCH_BYTES: usize = 128;

    /// Asks for the cache lines of the `T` at `p` (a hint: `p` need not point at one), up to
    /// [`PREFETCH_BYTES`] of it.
    #[inline(always)]
    unsafe fn prefetch<T>(p: *const T) {
        let bytes: *const i8 = p.cast();
        let mut offset = 0;
        while offset < std::mem::size_of::<T>().min(PREFETCH_BYTES) {
            _mm_prefetch::<_MM_HINT_T0>(bytes.wrapping_add(offset));
            offset += 64;
        }
    }

    /// The slab test of `r` against the eight boxes of `node` over t in [0, t_max]: the hit mask
    /// and the entry distances (the 4-wide test's operations, eight lanes at a time).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn boxes8(node: &Node8, r: &Ray8, t_max: f32) -> (u32, __m256) {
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
        (mask, tn)
    }

    /// The entry distances of [`boxes8`] as an array.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn to_array(tn: __m256) -> [f32; W8] {
        let mut out = [0.0f32; W8];
        _mm256_storeu_ps(out.as_mut_ptr(), tn);
        out
    }

    /// One layer of [`push_hits_nearest_last`]'s sorting network: each lane i against lane
    /// i ^ m, which `partner` holds in lane i; the lanes i > i ^ m (bits set in `UPPER`) keep
    /// the larger key, the others the smaller.
    #[inline(always)]
    unsafe fn compare_exchange<const UPPER: i32>(keys: __m256i, partner: __m256i) -> __m256i {
        _mm256_blend_epi32::<UPPER>(_mm256_min_epi32(keys, partner), _mm256_max_epi32(keys, partner))
    }

    /// Pushes the children of `node` whose boxes the ray enters (`mask`, at least two; entry
    /// distances `tn`) but the nearest, farthest first, and returns the nearest, as
    /// [`insert_hits`] and [`push_all_but_nearest`] do, without their branches: each slot's key
    /// is its entry distance's bits (a non-negative f32 orders as its bits do as an integer)
    /// with the slot in the low three bits, the slots missed last, and a sorting network of six
    /// layers orders the eight keys (bitonic, each layer lane i against lane i ^ 1, 3, 1, 7, 2, 1).
    /// A pushed entry distance loses those three bits, so it is never larger than the box's:
    /// the pop takes every node it would have, and the walk finds the same hits.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn push_hits_nearest_last(node: &Node8, mask: u32, tn: __m256, stack: &mut [MaybeUninit<(u32, f32)>], sp: &mut usize) -> u32 {
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let entered = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(mask as i32), bits), bits);
        let slots = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let keys = _mm256_or_si256(_mm256_andnot_si256(_mm256_set1_epi32(7), _mm256_castps_si256(tn)), slots);
        let mut k = _mm256_blendv_epi8(_mm256_set1_epi32(i32::MAX), keys, entered);
        let reverse = _mm256_setr_epi32(7, 6, 5, 4, 3, 2, 1, 0);
        k = compare_exchange::<0xAA>(k, _mm256_shuffle_epi32::<0xB1>(k));
        k = compare_exchange::<0xCC>(k, _mm256_shuffle_epi32::<0x1B>(k));
        k = compare_exchange::<0xAA>(k, _mm256_shuffle_epi32::<0xB1>(k));
        k = compare_exchange::<0xF0>(k, _mm256_permutevar8x32_epi32(k, reverse));
        k = compare_exchange::<0xCC>(k, _mm256_shuffle_epi32::<0x4E>(k));
        k = compare_exchange::<0xAA>(k, _mm256_shuffle_epi32::<0xB1>(k));
        let mut sorted = [0i32; W8];
        _mm256_storeu_si256(sorted.as_mut_ptr().cast(), k);
        let n = mask.count_ones() as usize;
        for &key in sorted[1..n].iter().rev() {
            stack[*sp].write((node.child[(key & 7) as usize], f32::from_bits(key as u32 & !7)));
            *sp += 1;
        }
        node.child[(sorted[0] & 7) as usize]
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn the_sorting_network_pushes_every_entered_child_but_the_nearest_farthest_first() {
            if !cpu_has_avx2() {
                return;
            }
            // Every mask of two or more slots, with distances drawn by a fixed LCG (ties and
            // zeros included), against a sort by the keys' distances
            let mut seed = 12345u32;
            let mut draw = || {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                [0.0, 1.0, 2.5, 1e-3, 7.0e3, (seed >> 8) as f32 / 4096.0][(seed >> 29) as usize % 6]
            };
            for round in 0..64 {
                for mask in 1u32..256 {
                    if mask.count_ones() < 2 {
                        continue;
                    }
                    let tn: [f32; W8] = std::array::from_fn(|_| draw());
                    let node = Node8 { b: [[0.0; W8]; 6], child: std::array::from_fn(|i| 100 + i as u32), valid: 0xff };
                    let mut stack = [MaybeUninit::uninit(); W8];
                    let mut sp = 0;
                    // SAFETY: the CPU has AVX2 (checked above); the stack has room for 8
                    let nearest = unsafe { push_hits_nearest_last(&node, mask, _mm256_loadu_ps(tn.as_ptr()), &mut stack, &mut sp) };
                    let pushed: Vec<(u32, f32)> = stack[..sp].iter().map(|e| unsafe { e.assume_init() }).collect();
                    let mut all: Vec<u32> = pushed.iter().map(|e| e.0).chain([nearest]).collect();
                    all.sort();
                    let entered: Vec<u32> = (0..8).filter(|i| mask & (1 << i) != 0).map(|i| 100 + i).collect();
                    assert_eq!(all, entered, "round {round}, mask {mask:#x}: each entered child once");
                    let t_of = |c: u32| tn[(c - 100) as usize];
                    for (c, t) in &pushed {
                        assert!(*t <= t_of(*c) && t_of(*c) - t <= t_of(*c) * 1e-6, "round {round}, mask {mask:#x}: child {c}'s pushed distance {t} against {}", t_of(*c));
                    }
                    let order: Vec<f32> = pushed.iter().map(|e| t_of(e.0)).chain([t_of(nearest)]).collect();
                    assert!(order.windows(2).all(|w| w[0] >= w[1]), "round {round}, mask {mask:#x}: farthest pushed first, nearest last: {order:?}");
                }
            }
        }
    }

    impl Bvh {
        /// Asks for child `c`'s node or leaf in the cache (its first [`PREFETCH_BYTES`]).
        #[inline(always)]
        unsafe fn prefetch_child(&self, wide: &Wide, c: u32) {
            if c & LEAF != 0 {
                prefetch(self.leaves.as_ptr().wrapping_add((c & !LEAF) as usize));
            } else {
                prefetch(wide.nodes.as_ptr().wrapping_add(c as usize));
            }
        }

        /// Where a walk of `r` starts: the root, or with `start` (a vertex's escape cut, as
        /// nodes whose children are the cut's boxes) the boxes it enters, nearest taken first,
        /// the rest pushed farthest first, or `None` if it enters none (no hit: those boxes
        /// hold every triangle the ray can hit). A ray that enters more than [`START_WALKS`]
        /// walks from the root instead, where whole subtrees of them are passed over with one
        /// box test once a hit is found.
        #[inline(always)]
        unsafe fn start8(wide: &Wide, r: &Ray8, t_max: f32, start: &[Node8], stack: &mut [MaybeUninit<(u32, f32)>], sp: &mut usize) -> Option<u32> {
            if start.is_empty() {
                return Some(wide.root);
            }
            let mut hits = [(0u32, [0.0f32; W8]); START_NODES];
            let mut n = 0;
            for (node, hit) in start.iter().zip(&mut hits) {
                let (mask, tn) = boxes8(node, r, t_max);
                *hit = (mask, to_array(tn));
                n += hit.0.count_ones() as usize;
            }
            if n == 0 {
                return None;
            }
            if n > START_WALKS {
                return Some(wide.root);
            }
            let mut order = [(0u32, 0.0f32); START_BOXES];
            let mut n = 0;
            for (node, (mask, tn)) in start.iter().zip(&hits) {
                n = insert_hits(&mut order, n, &node.child, *mask, tn);
            }
            Some(push_all_but_nearest(&order[..n], stack, sp))
        }

        /// A node's boxes against `r`: the child to go on into, the nearest the ray enters
        /// (those farther pushed, farthest first), or `None` if it enters none.
        #[inline(always)]
        unsafe fn visit_node(&self, wide: &Wide, cur: u32, r: &Ray8, best_t: f32, stack: &mut [MaybeUninit<(u32, f32)>], sp: &mut usize) -> Option<u32> {
            let node = &wide.nodes[cur as usize];
            let (mask, tn) = boxes8(node, r, best_t);
            if mask == 0 {
                return None;
            }
            if mask & (mask - 1) == 0 {
                return Some(node.child[mask.trailing_zeros() as usize]);
            }
            // Two or more hits: sorted by entry distance, farthest pushed first, each asked for
            // now, as the walk will come back to it after the nearest
            let mut m = mask;
            while m != 0 {
                self.prefetch_child(wide, node.child[m.trailing_zeros() as usize]);
                m &= m - 1;
            }
            Some(push_hits_nearest_last(node, mask, tn, stack, sp))
        }

        /// A leaf's triangles against `r4` (unless it is in `skip`): whether one is hit nearer
        /// than `best` (leaf lane, t, triangle), which it then becomes. Its corners, which the
        /// tracer reads next, are asked for then: on a big mesh a cache miss, so overlapped
        /// with the rest of the walk.
        #[inline(always)]
        unsafe fn visit_leaf(&self, cur: u32, r4: &RayData, skip: &[u32], best: &mut (u32, f32, u32)) -> bool {
            if skip.contains(&cur) {
                return false;
            }
            let leaf = &self.leaves[(cur & !LEAF) as usize];
            let Some((lane, t)) = r4.nearer_triangle(leaf, best.1, best.2) else { return false };
            *best = ((cur & !LEAF) * W as u32 + lane as u32, t, leaf.id[lane]);
            prefetch(self.corners.as_ptr().wrapping_add(best.2 as usize));
            true
        }

        /// The closest-hit walk of the 8-wide tree: [`Bvh::closest`] step for step (descend
        /// nearest child first, push the rest farthest first, pop only what is nearer than the
        /// closest hit), with eight lanes: (leaf lane, t) of the hit, or (u32::MAX, t_max).
        /// Kept a copy rather than made generic over the width: the SIMD types differ and the
        /// AVX2 code must sit inside a `target_feature` function. [`Bvh::closest8_many`] walks
        /// several rays at once by the same visits.
        ///
        /// With `ray.any` it ends at the first hit it finds (the any-hit query: its leaf lane
        /// and t, not the closest). Until that hit it is the closest-hit walk step for step, so
        /// the two agree exactly on whether anything is hit. With `ray.start`, it starts as
        /// [`Bvh::start8`] says.
        ///
        /// # Safety
        /// The CPU must have AVX2 ([`wide_enabled`]); `stack` needs `wide.stack_need` entries,
        /// and [`START_WALKS`] more with a `start` (its boxes lie below the root, so it needs
        /// fewer, but the bound is cheap).
        #[target_feature(enable = "avx2")]
        pub(in crate::bvh) unsafe fn closest8(&self, wide: &Wide, ray: &Ray8Query, stack: &mut [MaybeUninit<(u32, f32)>]) -> (u32, f32) {
            let r4 = RayData::new(ray.origin, ray.dir);
            let r = Ray8::new(ray.origin, ray.dir);
            let mut best = (u32::MAX, ray.t_max, u32::MAX);
            let mut sp = 0usize;
            // A loop over locals rather than Walk8's steps: 7 % faster on the teapot, 16 % on
            // the bunny, whose trees stay in the caches
            let Some(mut cur) = Self::start8(wide, &r, best.1, ray.start, stack, &mut sp) else { return (best.0, best.1) };
            'walk: loop {
                while cur & LEAF == 0 {
                    match self.visit_node(wide, cur, &r, best.1, stack, &mut sp) {
                        Some(c) => cur = c,
                        None => match pop_nearer(stack, &mut sp, best.1) {
                            Some(c) => {
                                cur = c;
                                continue 'walk;
                            }
                            None => break 'walk,
                        },
                    }
                }
                if self.visit_leaf(cur, &r4, ray.skip, &mut best) && ray.any {
                    break 'walk;
                }
                match pop_nearer(stack, &mut sp, best.1) {
                    Some(c) => cur = c,
                    None => break 'walk,
                }
            }
            (best.0, best.1)
        }

        /// A walk of `ray` begun ([`Bvh::start8`]), for [`Bvh::step8`] to take on.
        #[inline(always)]
        unsafe fn walk8<'s>(wide: &Wide, ray: &Ray8Query<'s>, stack: &'s mut [MaybeUninit<(u32, f32)>]) -> Walk8<'s> {
            let r = Ray8::new(ray.origin, ray.dir);
            let mut sp = 0;
            let cur = if ray.live { Self::start8(wide, &r, ray.t_max, ray.start, stack, &mut sp) } else { None };
            Walk8 { r4: RayData::new(ray.origin, ray.dir), r, best: (u32::MAX, ray.t_max, u32::MAX), cur: cur.unwrap_or(0), sp, any: ray.any, done: cur.is_none(), skip: ray.skip, stack }
        }

        /// One step of walk `w` (not done): a node's boxes, or a leaf's triangles, as
        /// [`Bvh::closest8`] takes them. Inlined into its callers, which enable AVX2.
        #[inline(always)]
        unsafe fn step8(&self, wide: &Wide, w: &mut Walk8) {
            if w.cur & LEAF == 0 {
                match self.visit_node(wide, w.cur, &w.r, w.best.1, w.stack, &mut w.sp) {
                    Some(c) => w.cur = c,
                    None => w.pop(),
                }
                return;
            }
            if self.visit_leaf(w.cur, &w.r4, w.skip, &mut w.best) && w.any {
                w.done = true;
                return;
            }
            w.pop();
        }

        /// `N` rays' walks at once, a step of each in turn: each walk waits on its nodes and
        /// leaves coming from memory (a big mesh's tree is many times the caches), and the
        /// others' steps run meanwhile. Gives each ray what [`Bvh::closest8`] gives it; a ray
        /// that is not `live` is not walked.
        ///
        /// # Safety
        /// As [`Bvh::walk8`], for each stack.
        #[target_feature(enable = "avx2")]
        pub(in crate::bvh) unsafe fn closest8_many<const N: usize>(&self, wide: &Wide, rays: &[Ray8Query; N], stacks: &mut [[MaybeUninit<(u32, f32)>; STACK]; N]) -> [(u32, f32); N] {
            // Loops, not closures: a closure does not inherit the AVX2 feature, so the walk would
            // not be inlined into it, and each walk would be built apart and moved (measured:
            // a tenth of the bake's time in memmove)
            let mut walks: [MaybeUninit<Walk8>; N] = [const { MaybeUninit::uninit() }; N];
            for ((w, ray), stack) in walks.iter_mut().zip(rays).zip(stacks.iter_mut()) {
                w.write(Self::walk8(wide, ray, stack));
            }
            // SAFETY: every element was written just above
            let walks = &mut *walks.as_mut_ptr().cast::<[Walk8; N]>();
            // While all are under way, with no branch per walk; then those left
            loop {
                let mut all = true;
                for w in walks.iter() {
                    all &= !w.done;
                }
                if !all {
                    break;
                }
                for w in walks.iter_mut() {
                    self.step8(wide, w);
                }
            }
            loop {
                let mut live = false;
                for w in walks.iter_mut() {
                    if !w.done {
                        self.step8(wide, w);
                        live = true;
                    }
                }
                if !live {
                    break;
                }
            }
            let mut out = [(u32::MAX, 0.0); N];
            for (o, w) in out.iter_mut().zip(walks.iter()) {
                *o = (w.best.0, w.best.1);
            }
            out
        }
    }

    /// A ray for the 8-wide walk: along `origin + t·dir`, t in (0, t_max), not testing the
    /// leaves in `skip`, from an escape cut's `start` nodes if any; `any` for the any-hit query.
    pub(in crate::bvh) struct Ray8Query<'s> {
        pub origin: Vec3,
        pub dir: Vec3,
        pub t_max: f32,
        pub skip: &'s [u32],
        pub start: &'s [Node8],
        pub any: bool,
        /// Whether to walk it at all ([`Bvh::closest8_many`]'s rays that are not are done).
        pub live: bool,
    }

    /// A walk under way ([`Bvh::walk8`], [`Bvh::step8`]): the ray, the closest hit so far, the
    /// node or leaf to visit next and the stack of those pushed.
    pub(in crate::bvh) struct Walk8<'s> {
        r4: RayData,
        r: Ray8,
        /// The closest hit so far: leaf lane (u32::MAX: none), t and triangle.
        best: (u32, f32, u32),
        cur: u32,
        sp: usize,
        any: bool,
        done: bool,
        skip: &'s [u32],
        stack: &'s mut [MaybeUninit<(u32, f32)>],
    }

    impl Walk8<'_> {
        /// Takes the next pushed node nearer than the closest hit, or ends the walk.
        #[inline(always)]
        fn pop(&mut self) {
            match pop_nearer(self.stack, &mut self.sp, self.best.1) {
                Some(c) => self.cur = c,
                None => self.done = true,
            }
        }
    }
}

impl Bvh {
    /// The closest hit by the 8-wide walk (as [`Bvh::closest`]: leaf lane and t), when this BVH
    /// has the 8-wide tree: `None` otherwise. With `any`, the first hit found instead.
    #[inline]
    pub(super) fn closest_wide(&self, origin: mirrorbake_core::glam::Vec3, dir: mirrorbake_core::glam::Vec3, t_max: f32, skip: &super::LeafSkip, any: bool) -> Option<(u32, f32)> {
        #[cfg(target_arch = "x86_64")]
        if let Some(w) = &self.wide {
            let ray = avx2::Ray8Query { origin, dir, t_max, skip: &skip.leaves, start: &skip.start, any, live: true };
            // SAFETY: `wide` is built only when the CPU has AVX2 (wide_enabled); the stacks
            // have the entries the tree needs, and those a start from a cut adds
            let need = w.stack_need + if skip.start.is_empty() { 0 } else { START_WALKS };
            return Some(unsafe {
                if need <= STACK {
                    self.closest8(w, &ray, &mut [const { MaybeUninit::uninit() }; STACK])
                } else {
                    self.closest8(w, &ray, &mut vec![MaybeUninit::uninit(); need])
                }
            });
        }
        let _ = (origin, dir, t_max, skip, any);
        None
    }

    /// `N` rays' [`Bvh::closest_wide`] at once (`Bvh::closest8_many`), each `(origin, dir,
    /// skip, any)` with t in (0, ∞), those not `live` not walked: `None` without the 8-wide
    /// tree, or where a walk could need more than the call stack's entries.
    #[inline]
    pub(super) fn closest_wide_many<const N: usize>(&self, rays: &[(mirrorbake_core::glam::Vec3, mirrorbake_core::glam::Vec3, &super::LeafSkip, bool); N], live: [bool; N]) -> Option<[(u32, f32); N]> {
        #[cfg(target_arch = "x86_64")]
        if let Some(w) = &self.wide {
            if w.stack_need + START_WALKS > STACK {
                return None;
            }
            let q: [_; N] = std::array::from_fn(|i| {
                let (origin, dir, skip, any) = rays[i];
                avx2::Ray8Query { origin, dir, t_max: f32::INFINITY, skip: &skip.leaves, start: &skip.start, any, live: live[i] }
            });
            let mut stacks = [[const { MaybeUninit::uninit() }; STACK]; N];
            // SAFETY: as closest_wide; each stack has the entries any walk here needs
            return Some(unsafe { self.closest8_many(w, &q, &mut stacks) });
        }
        let _ = (rays, live);
        None
    }
}

#[cfg(test)]
mod collapse_tests {
    use super::*;
    use crate::bvh::{binary_tree, mesh_triangles, pad_of, subtree_counts, Builder};
    use mirrorbake_core::mesh::Mesh;
    use obvhs::aabb::Aabb;

    /// The binary tree of `mesh` and the 4-wide tree's leaves (per binary node, and how many), as
    /// `Bvh::build` makes them.
    fn binary(mesh: &Mesh) -> (Bvh2, Vec<u32>, usize, f32) {
        let triangles = mesh_triangles(mesh);
        let tris: Vec<_> = triangles.iter().map(obvhs::rt_triangle::RtTriangle::from).collect();
        let bvh2 = binary_tree(&triangles);
        let mut b = Builder::new(&tris, pad_of(mesh));
        b.leaf_of = vec![u32::MAX; bvh2.nodes.len()];
        b.collapse(&bvh2, &subtree_counts(&bvh2), 0, 1);
        let (leaves, pad) = (b.leaves.len(), b.pad);
        (bvh2, b.leaf_of, leaves, pad)
    }

    /// The summed half areas of the 8-wide nodes the greedy collapse (open the largest child
    /// that is no leaf until there are eight) would make: the collapse the plan replaced.
    fn greedy_area(bvh2: &Bvh2, leaf_of: &[u32], i: usize) -> f32 {
        if leaf_of[i] != u32::MAX {
            return 0.0;
        }
        let first = bvh2.nodes[i].first_index as usize;
        let mut kids = vec![first, first + 1];
        while kids.len() < W8 {
            let open = kids.iter().enumerate().filter(|(_, &k)| leaf_of[k] == u32::MAX).max_by(|a, b| bvh2.nodes[*a.1].aabb.half_area().total_cmp(&bvh2.nodes[*b.1].aabb.half_area())).map(|(j, _)| j);
            let Some(j) = open else { break };
            let f = bvh2.nodes[kids.swap_remove(j)].first_index as usize;
            kids.extend([f, f + 1]);
        }
        bvh2.nodes[i].aabb.half_area() + kids.iter().map(|&k| greedy_area(bvh2, leaf_of, k)).sum::<f32>()
    }

    /// The 8-wide tree holds every leaf once, in nodes of 2 to 8 children, and its nodes' summed
    /// half areas (each node's box the union of its children's, less the padding) are the
    /// plan's optimum, no more than the greedy collapse's. A plan that split its slots wrongly
    /// would build another tree than it costs, or a worse one.
    #[test]
    fn the_wide_tree_is_the_plans_least_area_collapse_and_holds_every_leaf_once() {
        let bunny = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/assets/mesh/bunny.obj");
        for name in ["teapot", "teapot:6", bunny] {
            // The bunny where ../shared is beside the checkout (as in CI); the teapots always
            let Ok(mesh) = mirrorbake_assets::load_mesh(name) else {
                assert_eq!(name, bunny, "the built-in {name} must load");
                continue;
            };
            let (bvh2, leaf_of, leaves, pad) = binary(&mesh);
            let wide = Wide::build(&bvh2, &leaf_of, pad);
            let mut seen = vec![0u32; leaves];
            let mut area = 0.0f64;
            for node in &wide.nodes {
                let n = node.valid.count_ones() as usize;
                assert!(node.valid == (1 << n) - 1 && (2..=W8).contains(&n), "{name}: a node with slots {:#b}", node.valid);
                let mut union = Aabb::INVALID;
                for slot in 0..n {
                    let c = node.child[slot];
                    if c & LEAF != 0 {
                        seen[(c & !LEAF) as usize] += 1;
                    }
                    let lo = [0, 2, 4].map(|p| node.b[p][slot] + pad);
                    let hi = [1, 3, 5].map(|p| node.b[p][slot] - pad);
                    union = union.union(&Aabb::new(lo.into(), hi.into()));
                }
                area += union.half_area() as f64;
            }
            assert!(seen.iter().all(|&s| s == 1), "{name}: every leaf once");
            let first = bvh2.nodes[0].first_index as usize;
            let plan = Plan::new(&bvh2, &leaf_of);
            let optimum = bvh2.nodes[0].aabb.half_area() + Plan::best_split(&plan.costs(first), &plan.costs(first + 1)).1;
            assert!((area - optimum as f64).abs() <= 1e-4 * area, "{name}: the tree's {area} against the plan's {optimum}");
            let greedy = greedy_area(&bvh2, &leaf_of, 0);
            assert!(optimum <= greedy * (1.0 + 1e-6), "{name}: the plan's {optimum} above the greedy collapse's {greedy}");
            eprintln!("{name}: {} nodes, area {optimum} against the greedy collapse's {greedy}", wide.nodes.len());
        }
    }
}
