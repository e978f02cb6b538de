//! The BVH over the mesh: the only file that touches obvhs. obvhs builds the binary tree
//! (PLOC + reinsertion over every node: [`binary_tree`]); we collapse it into a 4-wide BVH with
//! uncompressed f32 child boxes and leaves of up to 4 triangles, and traverse it with 4-wide SIMD
//! box and triangle tests (SSE2 on x86-64, which every x86-64 CPU has; plain arrays elsewhere).
//! On CPUs with AVX2 closest and any hits walk an 8-wide tree over the same leaves instead (`bvh/wide.rs`,
//! chosen at run time; `MIRRORBAKE_BVH_WIDTH=4` keeps the 4-wide one): 1.14 × the bake's rays/s
//! on the teapot, the same tables byte for byte (docs/figures.md).
//! Closest-hit queries return the triangle, its barycentrics and the distance.
//!
//! Measured with `mirrorbake bench bake` and callgrind: about 1.75× the rays/s of obvhs's CWBVH
//! traversal on the teapot (its quantized u8 child boxes cost more to decode on the CPU than f32
//! boxes cost to load), with byte-identical teapot and bunny tables. On the flat `mirrors` and
//! `corner` scenes it finds hits the CWBVH missed (rays with a ~1e-8 direction component, where
//! obvhs clamps the reciprocal to 1/f32::EPSILON): checked against brute force over every
//! triangle, the closest hits now agree on every first ray of those scenes.

use mirrorbake_core::glam::{Vec3, Vec3A};
use mirrorbake_core::mesh::Mesh;
use obvhs::{
    bvh2::{reinsertion::ReinsertionOptimizer, Bvh2},
    ploc::PlocBuilder,
    ray::Ray,
    rt_triangle::RtTriangle,
    triangle::Triangle,
    BvhBuildParams,
};
use std::mem::MaybeUninit;

mod escape;
mod wide;
pub use escape::EscapeCut;
pub use wide::wide_enabled;

/// A closest hit: triangle index (into `Mesh::triangles`), distance and barycentrics (b1, b2) of
/// the triangle's second and third corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub triangle: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
}

/// Child reference: a node index, or (with this bit) a leaf packet index.
const LEAF: u32 = 1 << 31;
/// Triangles per leaf packet (the SIMD width).
const W: usize = 4;
/// Traversal stack entries kept on the call stack; deeper trees use a heap stack.
const STACK: usize = 192;

/// A 4-wide node: the children's boxes as structure of arrays, `b[2 * axis]` the minima and
/// `b[2 * axis + 1]` the maxima, so a ray picks its near and far planes per axis once.
#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct Node {
    b: [[f32; W]; 6],
    child: [u32; W],
    /// Bit i set: child slot i is in use.
    valid: u32,
}

/// The mesh's triangles in obvhs's form, in the mesh's order: what [`binary_tree`] takes.
pub fn mesh_triangles(mesh: &Mesh) -> Vec<Triangle> {
    let p = mesh.positions();
    mesh.triangles()
        .iter()
        .map(|t| Triangle { v0: p[t[0] as usize].into(), v1: p[t[1] as usize].into(), v2: p[t[2] as usize].into() })
        .collect()
}

/// obvhs's binary tree over `triangles` (non-empty): PLOC with `medium_build`'s search
/// settings, no pre-splits, one triangle per leaf, `primitive_indices` into `triangles`; then
/// reinsertion over every node (batch ratio 1.0, where `medium_build` takes 5 %). The bake
/// collapses it into its 4- and 8-wide BVHs; the GPU walks it as is.
///
/// The fuller reinsertion costs about 0.02 s more on the teapot (the build is parallel: obvhs's
/// `parallel` feature) and makes the bake's rays/s 8–10 % higher there (5–6 % fewer instructions
/// in the walk, teapot and bunny); at 1 M vertices the 3 s more build about cancels the 3.5 %
/// faster trace (docs/figures.md, "A better binary tree"). A second pass gains another 1–2 % for
/// as much build time again. The tree only changes how fast the closest hit is found: the
/// tables came out byte for byte the same (teapot, bunny, 1 M vertices).
pub fn binary_tree(triangles: &[Triangle]) -> obvhs::bvh2::Bvh2 {
    let params = BvhBuildParams::medium_build();
    let mut bvh2 = PlocBuilder::with_capacity(triangles.len()).build(
        params.ploc_search_distance,
        triangles,
        (0..triangles.len() as u32).collect::<Vec<_>>(),
        params.sort_precision,
        params.search_depth_threshold,
    );
    ReinsertionOptimizer::default().run(&mut bvh2, REINSERTION_BATCH_RATIO, None);
    bvh2
}

/// The share of the binary tree's nodes reinsertion tries to move per round: all of them.
const REINSERTION_BATCH_RATIO: f32 = 1.0;

/// Four triangles in obvhs's layout (e1 = v0 − v1, e2 = v2 − v0; its ng = e1 × e2 is not
/// stored but formed by [`cross4`] where it is needed, the same bits), structure of
/// arrays; a leaf with fewer repeats its last triangle (a duplicate never wins a closest hit).
/// 160 bytes: ng would make it 208, and on a big mesh a walk waits on its leaves' cache lines
/// more than it spends on the six products (docs/figures.md, "Four walks at once, and fewer
/// bytes per leaf").
#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct Tri4 {
    v0: [[f32; W]; 3],
    e1: [[f32; W]; 3],
    e2: [[f32; W]; 3],
    /// Mesh triangle index per lane.
    id: [u32; W],
}

/// `a × b` lane by lane, as glam's `Vec3A::cross` (without FMA, which the build does not enable)
/// forms obvhs's `RtTriangle::ng`: each component one product less another, so the same bits.
#[inline(always)]
fn cross4<T: Copy + std::ops::Mul<Output = T> + std::ops::Sub<Output = T>>(a: &[T; 3], b: &[T; 3]) -> [T; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// What [`Bvh::walk`] calls: a box test that carries a state down the tree, and a triangle test.
pub trait BoxVisitor {
    type State;
    /// A child box (min, max corners): its state, or `None` to prune it.
    fn enter(&mut self, lo: Vec3, hi: Vec3, parent: &Self::State) -> Option<Self::State>;
    /// A triangle (index into `Mesh::triangles`) in an entered leaf, with the leaf's state.
    fn triangle(&mut self, triangle: u32, state: &Self::State);
}

/// What a vertex's first rays need not walk: the leaves around the vertex below its tangent
/// plane ([`Bvh::leaves_below`]) and, when the vertex has an escape cut
/// ([`Bvh::escape_cut`]), the whole tree outside the cut: the 8-wide walk tests the cut's boxes
/// first and walks from those the ray enters (from the root if it enters more than 8).
#[derive(Clone, Default)]
pub struct LeafSkip {
    leaves: Vec<u32>,
    /// The escape cut's boxes as 8-wide nodes (absolute, children the cut's subtrees), or none.
    start: arrayvec::ArrayVec<wide::Node8, { wide::START_NODES }>,
}

impl LeafSkip {
    /// The leaves skipped (the cut's start does not count).
    pub fn len(&self) -> usize {
        self.leaves.len()
    }
    /// Whether no leaf is skipped (the walk may still start from a cut).
    pub fn is_empty(&self) -> bool {
        self.leaves.is_empty()
    }
    /// Whether the walk starts from an escape cut's boxes instead of the root.
    pub fn starts_from_cut(&self) -> bool {
        !self.start.is_empty()
    }
}

// By hand: the cut's nodes are 200 bytes of boxes each, which say less than their count
impl std::fmt::Debug for LeafSkip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LeafSkip").field("leaves", &self.leaves).field("start_nodes", &self.start.len()).finish()
    }
}

/// What a hit needs of its triangle to make a surface point ([`crate::Tracer::hit_point`]):
/// its corners' positions and normals and its face normal, copied out of the mesh into one
/// record per triangle. A hit reads one record, where the mesh takes a load of the triangle's
/// indices and then six loads at those indices, a chain of two cache misses on a big mesh.
#[derive(Clone, Copy, Debug)]
pub struct Corners {
    pub p: [Vec3; 3],
    pub n: [Vec3; 3],
    /// [`Mesh::face_normal`].
    pub ng: Vec3,
}

impl Corners {
    fn of(mesh: &Mesh, t: usize) -> Corners {
        let c = mesh.triangles()[t].map(|i| i as usize);
        Corners { p: c.map(|i| mesh.positions()[i]), n: c.map(|i| mesh.normals()[i]), ng: mesh.face_normal(t) }
    }
}

pub struct Bvh {
    nodes: Vec<Node>,
    leaves: Vec<Tri4>,
    root: u32,
    /// Traversal stack entries the deepest path can need.
    stack_need: usize,
    /// The 8-wide tree over the same leaves, on CPUs with AVX2 (`bvh/wide.rs`).
    wide: Option<wide::Wide>,
    /// Per mesh triangle, its [`Corners`].
    corners: Vec<Corners>,
    /// [`coordinate_scale`] of the mesh: what f32 round-off in its tests scales with.
    scale: f32,
}

impl Bvh {
    /// Builds the BVH over all triangles of `mesh`, with the 8-wide tree where
    /// [`wide_enabled`].
    pub fn build(mesh: &Mesh) -> Bvh {
        Bvh::build_with(mesh, wide_enabled())
    }

    /// As [`Bvh::build`], with the 8-wide tree only if `wide` and the CPU has AVX2 (tests and
    /// benchmarks compare the two in one process).
    pub fn build_with(mesh: &Mesh, wide: bool) -> Bvh {
        let want_wide = wide && wide::cpu_has_avx2();
        let triangles = mesh_triangles(mesh);
        let tris: Vec<RtTriangle> = triangles.iter().map(RtTriangle::from).collect();
        let mut b = Builder::new(&tris, pad_of(mesh));
        let mut wide = None;
        let root = if triangles.is_empty() {
            b.nodes.push(Node {
                b: [[0.0; W]; 6],
                child: [0; W],
                valid: 0,
            });
            0
        } else {
            // One triangle per leaf: the collapse below makes the leaves
            let bvh2 = binary_tree(&triangles);
            let counts = subtree_counts(&bvh2);
            b.leaf_of = vec![u32::MAX; bvh2.nodes.len()];
            let root = b.collapse(&bvh2, &counts, 0, 1);
            if want_wide {
                wide = Some(wide::Wide::build(&bvh2, &b.leaf_of, b.pad));
            }
            root
        };
        if let Some(w) = &mut wide {
            w.cut_boxes = escape::cut_boxes_for(w.nodes.len() * std::mem::size_of::<wide::Node8>() + b.leaves.len() * std::mem::size_of::<Tri4>());
        }
        let stack_need = (W - 1) * b.max_depth + 2;
        // A hit is named by its leaf lane, leaf · W + lane, in a u32 (the mesh limits allow 2^26
        // triangles, so 2^26 leaves at most)
        assert!(b.leaves.len() < (u32::MAX as usize) / W, "{} BVH leaves: too many to name a hit's lane in 32 bits", b.leaves.len());
        Bvh {
            nodes: b.nodes,
            leaves: b.leaves,
            root,
            stack_need,
            wide,
            scale: coordinate_scale(mesh),
            corners: (0..mesh.triangles().len()).map(|t| Corners::of(mesh, t)).collect(),
        }
    }

    /// Triangle `t`'s corners, as the mesh the BVH was built from has them.
    #[inline]
    pub fn corners(&self, t: u32) -> &Corners {
        &self.corners[t as usize]
    }

    /// The most boxes a vertex's escape cut may hold (`bvh/escape.rs`): 32, or 64 on a tree
    /// past 8 MB; 0 without the 8-wide tree, which alone has cuts.
    pub fn cut_boxes(&self) -> usize {
        self.wide.as_ref().map_or(0, |w| w.cut_boxes)
    }

    /// This BVH with escape cuts of up to `boxes` boxes (at most 64), whatever its size: for
    /// tests and measurements of the cut's size. The tables do not depend on it.
    pub fn with_cut_boxes(mut self, boxes: usize) -> Bvh {
        if let Some(w) = &mut self.wide {
            w.cut_boxes = boxes.min(wide::START_BOXES);
        }
        self
    }

    /// Whether closest hits use the 8-wide AVX2 tree ([`wide_enabled`]).
    pub fn is_wide(&self) -> bool {
        self.wide.is_some()
    }

    /// Bytes of the tree that closest-hit walks read: the 8-wide nodes (or the 4-wide ones
    /// without AVX2) and the leaves.
    pub fn walk_bytes(&self) -> usize {
        let nodes = match &self.wide {
            Some(w) => w.nodes.len() * std::mem::size_of::<wide::Node8>(),
            None => self.nodes.len() * std::mem::size_of::<Node>(),
        };
        nodes + self.leaves.len() * std::mem::size_of::<Tri4>()
    }

    /// Closest hit along `origin + t·dir`, t in (0, t_max).
    #[inline]
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        self.intersect_skipping(origin, dir, t_max, &LeafSkip::default())
    }

    /// As [`Bvh::intersect`], not testing the leaves in `skip` (see [`Bvh::leaves_below`]).
    #[inline]
    pub fn intersect_skipping(&self, origin: Vec3, dir: Vec3, t_max: f32, skip: &LeafSkip) -> Option<Hit> {
        let found = if let Some(found) = self.closest_wide(origin, dir, t_max, skip, false) {
            found
        } else if self.stack_need <= STACK {
            self.closest(origin, dir, t_max, &skip.leaves, &mut [const { MaybeUninit::uninit() }; STACK])
        } else {
            self.closest(origin, dir, t_max, &skip.leaves, &mut vec![MaybeUninit::uninit(); self.stack_need])
        };
        self.hit_of(found, origin, dir, t_max)
    }

    /// `N` rays' walks at once, on the 8-wide tree (`Bvh::closest8_many`), each `(origin, dir,
    /// skip, any)` over t in (0, ∞), those not `live` skipped (`None`): for a closest-hit query
    /// ([`Bvh::intersect_skipping`]) its hit; for an any-hit one ([`Bvh::occluded_skipping`])
    /// `Some` if it hits anything, and then only that means anything (the first hit the walk
    /// found, or nothing in particular without the 8-wide tree). The same answers as those
    /// calls, which it makes one after the other without the 8-wide tree.
    #[inline]
    pub fn trace_many<const N: usize>(&self, rays: &[(Vec3, Vec3, &LeafSkip, bool); N], live: [bool; N]) -> [Option<Hit>; N] {
        if let Some(found) = self.closest_wide_many(rays, live) {
            return std::array::from_fn(|i| self.hit_of(found[i], rays[i].0, rays[i].1, f32::INFINITY));
        }
        std::array::from_fn(|i| {
            let (origin, dir, skip, any) = rays[i];
            if !live[i] {
                None
            } else if !any {
                self.intersect_skipping(origin, dir, f32::INFINITY, skip)
            } else if self.occluded_skipping(origin, dir, f32::INFINITY, skip) {
                Some(Hit { triangle: u32::MAX, t: 0.0, b1: 0.0, b2: 0.0 })
            } else {
                None
            }
        })
    }

    /// The hit a walk found, `(leaf lane, t)` (u32::MAX: none), with its barycentrics.
    #[inline]
    fn hit_of(&self, (slot, t): (u32, f32), origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        if slot == u32::MAX {
            return None;
        }
        // The barycentrics from the leaf just tested (in cache, where a per-triangle array is a
        // cache miss per ray on a big mesh), by obvhs' own formula on the same RtTriangle
        // fields: e1 = v0 − v1 and e2 = v2 − v0, solved for the barycentrics of v1, v2.
        let (leaf, lane) = (&self.leaves[slot as usize / W], slot as usize % W);
        let lanes = |v: &[[f32; W]; 3]| Vec3A::new(v[0][lane], v[1][lane], v[2][lane]);
        let (e1, e2) = (lanes(&leaf.e1), lanes(&leaf.e2));
        let tri = RtTriangle { v0: lanes(&leaf.v0), e1, e2, ng: e1.cross(e2) };
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, t_max);
        let bary = tri.compute_barycentric(&ray);
        Some(Hit { triangle: leaf.id[lane], t, b1: bary.x, b2: bary.y })
    }

    /// The leaves that no ray from `origin` with `dir · n ≥ 0` can hit, among those whose box
    /// contains `origin` (every ray from there tests those): the leaves whose triangles lie
    /// wholly below the plane `x · n = plane` (taken some margin below `origin · n`, far above
    /// the round-off of the test and of `dir · n ≥ 0` on the horizon). The bake's sample rays all
    /// leave one vertex into its normal's hemisphere, and on convex parts of a mesh the leaves
    /// around the vertex are such leaves: skipping them saves most of a first ray's triangle tests.
    pub fn leaves_below(&self, origin: Vec3, n: Vec3, plane: f32, skip: &mut LeafSkip) {
        skip.leaves.clear();
        skip.start.clear();
        let mut stack = vec![self.root];
        while let Some(cur) = stack.pop() {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                for slot in 0..W {
                    let inside = node.valid & (1 << slot) != 0
                        && (0..3).all(|a| {
                            node.b[2 * a][slot] <= origin[a] && origin[a] <= node.b[2 * a + 1][slot]
                        });
                    if inside {
                        stack.push(node.child[slot]);
                    }
                }
            } else {
                let below = self.leaf_below(cur, n, plane);
                if below {
                    skip.leaves.push(cur);
                }
            }
        }
    }

    /// Depth-first walk for region queries (the direction masks of `visibility.rs`): each
    /// child box is offered to `visitor.enter` with its parent's state, which returns the child's
    /// state or `None` to skip it; every triangle of an entered leaf goes to `visitor.triangle`
    /// once. Boxes are the traversal's, padded as for rays, so whatever a ray can hit lies in them.
    pub fn walk<V: BoxVisitor>(&self, visitor: &mut V, root: V::State) {
        let mut stack = vec![(self.root, root)];
        while let Some((cur, state)) = stack.pop() {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                for slot in 0..W {
                    if node.valid & (1 << slot) == 0 {
                        continue;
                    }
                    let lo = Vec3::new(node.b[0][slot], node.b[2][slot], node.b[4][slot]);
                    let hi = Vec3::new(node.b[1][slot], node.b[3][slot], node.b[5][slot]);
                    if let Some(s) = visitor.enter(lo, hi, &state) {
                        stack.push((node.child[slot], s));
                    }
                }
            } else {
                let leaf = &self.leaves[(cur & !LEAF) as usize];
                for lane in 0..W {
                    // Short leaves repeat their last triangle in the spare lanes
                    if lane == 0 || leaf.id[lane] != leaf.id[lane - 1] {
                        visitor.triangle(leaf.id[lane], &state);
                    }
                }
            }
        }
    }

    /// Whether anything is hit along `origin + t·dir`, t in (0, t_max).
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.occluded_skipping(origin, dir, t_max, &LeafSkip::default())
    }

    /// As [`Bvh::occluded`], not testing the leaves in `skip`: exactly whether
    /// [`Bvh::intersect_skipping`] would find a hit, at the cost of an any-hit walk.
    #[inline]
    pub fn occluded_skipping(&self, origin: Vec3, dir: Vec3, t_max: f32, skip: &LeafSkip) -> bool {
        if let Some((slot, _)) = self.closest_wide(origin, dir, t_max, skip, true) {
            return slot != u32::MAX;
        }
        if !skip.is_empty() {
            // The 4-wide any-hit walk has no skip list; only the first rays of K = 1 get here
            return self.intersect_skipping(origin, dir, t_max, skip).is_some();
        }
        if self.stack_need <= STACK {
            self.any(
                origin,
                dir,
                t_max,
                &mut [const { MaybeUninit::uninit() }; STACK],
            )
        } else {
            self.any(
                origin,
                dir,
                t_max,
                &mut vec![MaybeUninit::uninit(); self.stack_need],
            )
        }
    }

    /// Closest-hit traversal: (the hit's leaf lane, `leaf · W + lane`, and t), or (u32::MAX,
    /// t_max) for none.
    #[inline(always)]
    /// `stack` needs `stack_need` entries; it is not initialised (it is large: zeroing it would
    /// cost more than a short ray's traversal), only entries below the stack pointer are read.
    fn closest(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        skip: &[u32],
        stack: &mut [MaybeUninit<(u32, f32)>],
    ) -> (u32, f32) {
        let r = RayData::new(origin, dir);
        let mut best_t = t_max;
        let mut best = u32::MAX;
        let mut best_id = u32::MAX;
        let mut sp = 0usize;
        let mut cur = self.root;
        'walk: loop {
            // Descend, nearest child first, pushing the others
            while cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (mask, tn) = r.boxes(node, best_t);
                if mask == 0 {
                    match pop_nearer(stack, &mut sp, best_t) {
                        Some(c) => {
                            cur = c;
                            continue 'walk;
                        }
                        None => break 'walk,
                    }
                }
                let i0 = mask.trailing_zeros() as usize;
                let rest = mask & (mask - 1);
                if rest == 0 {
                    cur = node.child[i0];
                    continue;
                }
                let tn = tn.to_array();
                let i1 = rest.trailing_zeros() as usize;
                let rest = rest & (rest - 1);
                let (mut near, mut far) = ((node.child[i0], tn[i0]), (node.child[i1], tn[i1]));
                if far.1 < near.1 {
                    std::mem::swap(&mut near, &mut far);
                }
                if rest == 0 {
                    stack[sp].write(far);
                    sp += 1;
                    cur = near.0;
                    continue;
                }
                // Three or four hits: sort them, farthest pushed first
                let mut order = [far, near, (0, 0.0), (0, 0.0)];
                let n = insert_hits(&mut order, 2, &node.child, rest, &tn);
                cur = push_all_but_nearest(&order[..n], stack, &mut sp);
            }
            // A leaf: four triangles at once
            if !skip.contains(&cur) {
                let leaf = &self.leaves[(cur & !LEAF) as usize];
                if let Some((lane, t)) = r.nearer_triangle(leaf, best_t, best_id) {
                    best_t = t;
                    best = (cur & !LEAF) * W as u32 + lane as u32;
                    best_id = leaf.id[lane];
                }
            }
            match pop_nearer(stack, &mut sp, best_t) {
                Some(c) => cur = c,
                None => break 'walk,
            }
        }
        (best, best_t)
    }

    /// Any-hit traversal.
    #[inline(always)]
    fn any(&self, origin: Vec3, dir: Vec3, t_max: f32, stack: &mut [MaybeUninit<u32>]) -> bool {
        let r = RayData::new(origin, dir);
        let mut sp = 0usize;
        stack[0].write(self.root);
        sp += 1;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below sp were written by the pushes
            let cur = unsafe { stack[sp].assume_init() };
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (mut mask, _) = r.boxes(node, t_max);
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    stack[sp].write(node.child[i]);
                    sp += 1;
                }
            } else if r
                .triangles(&self.leaves[(cur & !LEAF) as usize], t_max)
                .is_some()
            {
                return true;
            }
        }
        false
    }
}

/// Puts the child `e` (reference, entry distance) into `order[..n]`, which is kept sorted by
/// entry distance, farthest first; `order` has room for one more.
#[inline(always)]
fn insert_farthest_first(order: &mut [(u32, f32)], n: usize, e: (u32, f32)) {
    let mut j = n;
    while j > 0 && order[j - 1].1 < e.1 {
        order[j] = order[j - 1];
        j -= 1;
    }
    order[j] = e;
}

/// Puts the children of the slots set in `mask` (references `child`, entry distances `tn`)
/// into `order[..n]` by [`insert_farthest_first`]; returns how many `order` then holds.
#[inline(always)]
fn insert_hits(order: &mut [(u32, f32)], mut n: usize, child: &[u32], mut mask: u32, tn: &[f32]) -> usize {
    while mask != 0 {
        let i = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        insert_farthest_first(order, n, (child[i], tn[i]));
        n += 1;
    }
    n
}

/// Pushes every child of `order` (farthest first, non-empty) but the nearest, which it returns:
/// the walk goes on into the nearest and comes back for the rest.
#[inline(always)]
fn push_all_but_nearest(order: &[(u32, f32)], stack: &mut [MaybeUninit<(u32, f32)>], sp: &mut usize) -> u32 {
    let (nearest, rest) = order.split_last().expect("a child to walk into");
    for &e in rest {
        stack[*sp].write(e);
        *sp += 1;
    }
    nearest.0
}

/// The closest-hit walks' pop: the next pushed node whose entry distance is not past the
/// closest hit so far, or `None` when the stack runs out. `stack[..sp]` must have been written.
#[inline(always)]
fn pop_nearer(stack: &[MaybeUninit<(u32, f32)>], sp: &mut usize, best_t: f32) -> Option<u32> {
    while *sp > 0 {
        *sp -= 1;
        // SAFETY: entries below sp were written by the walk's pushes
        let (c, t) = unsafe { stack[*sp].assume_init() };
        if t <= best_t {
            return Some(c);
        }
    }
    None
}

/// Absolute padding of every box: far above f32 round-off in the slab test at the mesh's scale,
/// and above the triangle test's barycentric tolerance, so a ray through a shared edge or a flat
/// box (an axis-aligned triangle) is never culled by the boxes.
fn pad_of(mesh: &Mesh) -> f32 {
    coordinate_scale(mesh) * 4e-6 + f32::MIN_POSITIVE
}

/// The largest coordinate magnitude or extent of the mesh: what f32 round-off in its positions
/// and in the traversal's tests scales with (the box pad here, the masks' tolerance in
/// `visibility.rs`).
pub(crate) fn coordinate_scale(mesh: &Mesh) -> f32 {
    let (lo, hi) = mesh.bounds();
    lo.abs().max(hi.abs()).max_element().max((hi - lo).max_element())
}

/// Triangles under each node of the binary tree.
fn subtree_counts(bvh2: &Bvh2) -> Vec<u32> {
    let mut counts = vec![0u32; bvh2.nodes.len()];
    fn walk(bvh2: &Bvh2, i: usize, counts: &mut [u32]) -> u32 {
        let n = &bvh2.nodes[i];
        let c = if n.prim_count > 0 {
            n.prim_count
        } else {
            walk(bvh2, n.first_index as usize, counts)
                + walk(bvh2, n.first_index as usize + 1, counts)
        };
        counts[i] = c;
        c
    }
    walk(bvh2, 0, &mut counts);
    counts
}

struct Builder<'a> {
    nodes: Vec<Node>,
    leaves: Vec<Tri4>,
    tris: &'a [RtTriangle],
    max_depth: usize,
    pad: f32,
    /// Per binary node, the leaf made for it (u32::MAX: none), for the 8-wide tree's collapse.
    leaf_of: Vec<u32>,
}

impl<'a> Builder<'a> {
    fn new(tris: &'a [RtTriangle], pad: f32) -> Builder<'a> {
        Builder { nodes: vec![], leaves: vec![], tris, max_depth: 0, pad, leaf_of: vec![] }
    }

    /// The 4-wide subtree for binary node `i` at `depth` (the root is depth 1): a leaf packet when
    /// it holds at most 4 triangles, otherwise a node whose children are found by repeatedly
    /// opening the largest (by surface area) child that is too big for a leaf.
    fn collapse(&mut self, bvh2: &Bvh2, counts: &[u32], i: usize, depth: usize) -> u32 {
        self.max_depth = self.max_depth.max(depth);
        if counts[i] as usize <= W {
            let leaf = self.leaf(bvh2, i);
            self.leaf_of[i] = leaf;
            return leaf;
        }
        let first = bvh2.nodes[i].first_index as usize;
        let mut kids = vec![first, first + 1];
        while kids.len() < W {
            let open = kids
                .iter()
                .enumerate()
                .filter(|(_, &k)| counts[k] as usize > W && bvh2.nodes[k].prim_count == 0)
                .max_by(|a, b| {
                    bvh2.nodes[*a.1]
                        .aabb
                        .half_area()
                        .total_cmp(&bvh2.nodes[*b.1].aabb.half_area())
                })
                .map(|(j, _)| j);
            let Some(j) = open else { break };
            let k = kids.swap_remove(j);
            let f = bvh2.nodes[k].first_index as usize;
            kids.push(f);
            kids.push(f + 1);
        }
        let index = self.nodes.len();
        // Unused slots keep zero boxes: `valid` masks them out
        self.nodes.push(Node {
            b: [[0.0; W]; 6],
            child: [0; W],
            valid: 0,
        });
        let mut node = self.nodes[index];
        for (slot, &k) in kids.iter().enumerate() {
            let aabb = bvh2.nodes[k].aabb;
            let pad = Vec3A::splat(self.pad);
            let (lo, hi) = (aabb.min - pad, aabb.max + pad);
            for axis in 0..3 {
                node.b[2 * axis][slot] = lo[axis];
                node.b[2 * axis + 1][slot] = hi[axis];
            }
            node.child[slot] = self.collapse(bvh2, counts, k, depth + 1);
            node.valid |= 1 << slot;
        }
        self.nodes[index] = node;
        index as u32
    }

    /// A leaf packet of every triangle under binary node `i` (at most 4).
    fn leaf(&mut self, bvh2: &Bvh2, i: usize) -> u32 {
        let mut ids = vec![];
        fn gather(bvh2: &Bvh2, i: usize, ids: &mut Vec<u32>) {
            let n = &bvh2.nodes[i];
            if n.prim_count > 0 {
                let f = n.first_index as usize;
                ids.extend_from_slice(&bvh2.primitive_indices[f..f + n.prim_count as usize]);
            } else {
                gather(bvh2, n.first_index as usize, ids);
                gather(bvh2, n.first_index as usize + 1, ids);
            }
        }
        gather(bvh2, i, &mut ids);
        debug_assert!(!ids.is_empty() && ids.len() <= W);
        let mut p = Tri4 {
            v0: [[0.0; W]; 3],
            e1: [[0.0; W]; 3],
            e2: [[0.0; W]; 3],
            id: [0; W],
        };
        for lane in 0..W {
            let id = ids[lane.min(ids.len() - 1)];
            let t = &self.tris[id as usize];
            for axis in 0..3 {
                p.v0[axis][lane] = t.v0[axis];
                p.e1[axis][lane] = t.e1[axis];
                p.e2[axis][lane] = t.e2[axis];
            }
            debug_assert_eq!(cross4(&[t.e1.x, t.e1.y, t.e1.z], &[t.e2.x, t.e2.y, t.e2.z]).map(f32::to_bits), t.ng.to_array().map(f32::to_bits));
            p.id[lane] = id;
        }
        self.leaves.push(p);
        (self.leaves.len() - 1) as u32 | LEAF
    }
}

/// A direction component's reciprocal as every slab test takes it: a zero component gets a
/// huge, finite reciprocal of the right sign, so (b − o) · inv never makes NaN and the box test
/// stays exact for every other axis.
#[inline(always)]
fn reciprocal(d: f32) -> f32 {
    1.0 / if d.abs() < 1e-30 { 1e-30f32.copysign(d) } else { d }
}

/// A ray prepared for the SIMD tests.
struct RayData {
    o: [F4; 3],
    d: [F4; 3],
    inv: [F4; 3],
    /// Per axis, the index (0 = minima, 1 = maxima) of the plane the ray enters through.
    near: [usize; 3],
}

impl RayData {
    #[inline(always)]
    fn new(origin: Vec3, dir: Vec3) -> RayData {
        let i = [reciprocal(dir.x), reciprocal(dir.y), reciprocal(dir.z)];
        RayData {
            o: [
                F4::splat(origin.x),
                F4::splat(origin.y),
                F4::splat(origin.z),
            ],
            d: [F4::splat(dir.x), F4::splat(dir.y), F4::splat(dir.z)],
            inv: [F4::splat(i[0]), F4::splat(i[1]), F4::splat(i[2])],
            near: [
                usize::from(i[0] < 0.0),
                usize::from(i[1] < 0.0),
                usize::from(i[2] < 0.0),
            ],
        }
    }

    /// Slab test against a node's four child boxes over t in [0, t_max]: the hit mask and the
    /// entry distances.
    #[inline(always)]
    fn boxes(&self, node: &Node, t_max: f32) -> (u32, F4) {
        let mut tn = F4::splat(0.0);
        let mut tf = F4::splat(t_max);
        for a in 0..3 {
            // SAFETY: near[a] is 0 or 1, so both indices are below 6
            let (n, f) = unsafe {
                (
                    node.b.get_unchecked(2 * a + self.near[a]),
                    node.b.get_unchecked(2 * a + 1 - self.near[a]),
                )
            };
            let (n, f) = (F4::load(n), F4::load(f));
            tn = tn.max((n - self.o[a]) * self.inv[a]);
            tf = tf.min((f - self.o[a]) * self.inv[a]);
        }
        (tn.le(tf).mask() & node.valid, tn)
    }

    /// The edge-tolerant Möller–Trumbore test of obvhs's triangle layout on four triangles; the
    /// same arithmetic, operation for operation, as the scalar test this BVH replaced, so hit
    /// distances are the same bits. obvhs's own test rejects −0.0 barycentrics, so a ray through
    /// the shared edge of two triangles can miss both; mirrors between flat grids hit edges
    /// exactly. Returns the lane and t of the closest hit with t in (0, t_max).
    #[inline(always)]
    fn triangles(&self, p: &Tri4, t_max: f32) -> Option<(usize, f32)> {
        self.nearer_triangle(p, t_max, u32::MAX)
    }

    /// As [`RayData::triangles`], for a closest-hit walk whose closest hit so far is triangle
    /// `best_id` at `t_max` (`u32::MAX`: none yet): a hit at exactly `t_max` counts as nearer
    /// when its triangle's index is lower, and so does a lane's against another's at the same
    /// t. So between triangles hit at the same distance (a shared edge) every walk names the
    /// lowest index, whatever order it visits them in: the 4- and 8-wide walks and the walks
    /// from an escape cut find the same hit.
    #[inline(always)]
    fn nearer_triangle(&self, p: &Tri4, t_max: f32, best_id: u32) -> Option<(usize, f32)> {
        const BARY_TOLERANCE: f32 = -1e-6;
        let ld = |v: &[[f32; W]; 3]| [F4::load(&v[0]), F4::load(&v[1]), F4::load(&v[2])];
        let (v0, e1, e2) = (ld(&p.v0), ld(&p.e1), ld(&p.e2));
        let ng = cross4(&e1, &e2);
        let [dx, dy, dz] = self.d;
        let c = [v0[0] - self.o[0], v0[1] - self.o[1], v0[2] - self.o[2]];
        // r = d × c, component by component as glam computes it
        let r = [
            dy * c[2] - dz * c[1],
            dz * c[0] - dx * c[2],
            dx * c[1] - dy * c[0],
        ];
        let dot = |a: &[F4; 3], b: &[F4; 3]| (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2];
        let det = dot(&ng, &self.d);
        let inv_det = F4::splat(1.0) / det;
        let u = dot(&r, &e2) * inv_det;
        let v = dot(&r, &e1) * inv_det;
        let w = (F4::splat(1.0) - u) - v;
        let t = dot(&ng, &c) * inv_det;
        let tol = F4::splat(BARY_TOLERANCE);
        let ok = det
            .ne(F4::splat(0.0))
            .and(u.ge(tol))
            .and(v.ge(tol))
            .and(w.ge(tol))
            .and(t.gt(F4::splat(0.0)))
            .and(if best_id == u32::MAX { t.lt(F4::splat(t_max)) } else { t.le(F4::splat(t_max)) });
        let mut m = ok.mask();
        if m == 0 {
            return None;
        }
        let ts = t.to_array();
        let (mut best, mut near_t, mut near_id) = (None, t_max, best_id);
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            if ts[i] < near_t || (ts[i] == near_t && p.id[i] < near_id) {
                (best, near_t, near_id) = (Some((i, ts[i])), ts[i], p.id[i]);
            }
        }
        best
    }
}

use simd::F4;

#[cfg(target_arch = "x86_64")]
mod simd {
    //! Four f32 lanes on SSE2 (part of the x86-64 baseline: no runtime detection needed).
    use std::arch::x86_64::*;

    #[derive(Clone, Copy)]
    pub struct F4(__m128);

    impl F4 {
        #[inline(always)]
        pub fn splat(v: f32) -> F4 {
            unsafe { F4(_mm_set1_ps(v)) }
        }
        #[inline(always)]
        pub fn load(v: &[f32; 4]) -> F4 {
            // Node and Tri4 are 16-byte aligned and their arrays sit at multiples of 16
            unsafe { F4(_mm_loadu_ps(v.as_ptr())) }
        }
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            let mut a = [0.0; 4];
            unsafe { _mm_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
        /// `_mm_min_ps`: the second operand where either is NaN.
        #[inline(always)]
        pub fn min(self, o: F4) -> F4 {
            unsafe { F4(_mm_min_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn max(self, o: F4) -> F4 {
            unsafe { F4(_mm_max_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn le(self, o: F4) -> M4 {
            unsafe { M4(_mm_cmple_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn lt(self, o: F4) -> M4 {
            unsafe { M4(_mm_cmplt_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn ge(self, o: F4) -> M4 {
            unsafe { M4(_mm_cmpge_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn gt(self, o: F4) -> M4 {
            unsafe { M4(_mm_cmpgt_ps(self.0, o.0)) }
        }
        /// Not-equal (`_mm_cmpneq_ps`, unordered: true where either is NaN, like `!=`); used on finite values.
        #[inline(always)]
        pub fn ne(self, o: F4) -> M4 {
            unsafe { M4(_mm_cmpneq_ps(self.0, o.0)) }
        }
    }

    #[derive(Clone, Copy)]
    pub struct M4(__m128);

    impl M4 {
        #[inline(always)]
        pub fn and(self, o: M4) -> M4 {
            unsafe { M4(_mm_and_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn mask(self) -> u32 {
            unsafe { _mm_movemask_ps(self.0) as u32 }
        }
    }

    macro_rules! op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl std::ops::$tr for F4 {
                type Output = F4;
                #[inline(always)]
                fn $f(self, o: F4) -> F4 {
                    unsafe { F4($intr(self.0, o.0)) }
                }
            }
        };
    }
    op!(Add, add, _mm_add_ps);
    op!(Sub, sub, _mm_sub_ps);
    op!(Mul, mul, _mm_mul_ps);
    op!(Div, div, _mm_div_ps);
}

#[cfg(not(target_arch = "x86_64"))]
mod simd {
    //! Four f32 lanes as a plain array (the compiler vectorizes what it can).
    #[derive(Clone, Copy)]
    pub struct F4([f32; 4]);

    #[inline(always)]
    fn zip(a: [f32; 4], b: [f32; 4], f: impl Fn(f32, f32) -> f32) -> [f32; 4] {
        [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
    }
    #[inline(always)]
    fn cmp(a: [f32; 4], b: [f32; 4], f: impl Fn(f32, f32) -> bool) -> M4 {
        M4([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
    }

    impl F4 {
        #[inline(always)]
        pub fn splat(v: f32) -> F4 {
            F4([v; 4])
        }
        #[inline(always)]
        pub fn load(v: &[f32; 4]) -> F4 {
            F4(*v)
        }
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            self.0
        }
        /// As SSE's minps: the second operand unless the first is smaller.
        #[inline(always)]
        pub fn min(self, o: F4) -> F4 {
            F4(zip(self.0, o.0, |a, b| if a < b { a } else { b }))
        }
        #[inline(always)]
        pub fn max(self, o: F4) -> F4 {
            F4(zip(self.0, o.0, |a, b| if a > b { a } else { b }))
        }
        #[inline(always)]
        pub fn le(self, o: F4) -> M4 {
            cmp(self.0, o.0, |a, b| a <= b)
        }
        #[inline(always)]
        pub fn lt(self, o: F4) -> M4 {
            cmp(self.0, o.0, |a, b| a < b)
        }
        #[inline(always)]
        pub fn ge(self, o: F4) -> M4 {
            cmp(self.0, o.0, |a, b| a >= b)
        }
        #[inline(always)]
        pub fn gt(self, o: F4) -> M4 {
            cmp(self.0, o.0, |a, b| a > b)
        }
        #[inline(always)]
        pub fn ne(self, o: F4) -> M4 {
            cmp(self.0, o.0, |a, b| a < b || a > b)
        }
    }

    #[derive(Clone, Copy)]
    pub struct M4([bool; 4]);

    impl M4 {
        #[inline(always)]
        pub fn and(self, o: M4) -> M4 {
            M4([
                self.0[0] & o.0[0],
                self.0[1] & o.0[1],
                self.0[2] & o.0[2],
                self.0[3] & o.0[3],
            ])
        }
        #[inline(always)]
        pub fn mask(self) -> u32 {
            self.0
                .iter()
                .enumerate()
                .map(|(i, &b)| (b as u32) << i)
                .sum()
        }
    }

    impl std::ops::Add for F4 {
        type Output = F4;
        #[inline(always)]
        fn add(self, o: F4) -> F4 {
            F4(zip(self.0, o.0, |a, b| a + b))
        }
    }
    impl std::ops::Sub for F4 {
        type Output = F4;
        #[inline(always)]
        fn sub(self, o: F4) -> F4 {
            F4(zip(self.0, o.0, |a, b| a - b))
        }
    }
    impl std::ops::Mul for F4 {
        type Output = F4;
        #[inline(always)]
        fn mul(self, o: F4) -> F4 {
            F4(zip(self.0, o.0, |a, b| a * b))
        }
    }
    impl std::ops::Div for F4 {
        type Output = F4;
        #[inline(always)]
        fn div(self, o: F4) -> F4 {
            F4(zip(self.0, o.0, |a, b| a / b))
        }
    }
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
        let hit = bvh
            .intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z, f32::INFINITY)
            .unwrap();
        assert_eq!(hit.triangle, 0);
        assert!((hit.t - 5.0).abs() < 1e-5);
        // Reconstruct the hit point from the barycentrics.
        let [a, b, c] = mesh.triangles()[0].map(|i| mesh.positions()[i as usize]);
        let p = a * (1.0 - hit.b1 - hit.b2) + b * hit.b1 + c * hit.b2;
        assert!((p - Vec3::new(0.0, 0.0, 0.0)).length() < 1e-5, "{p}");
        let hit = bvh
            .intersect(Vec3::new(0.0, 0.0, -1.0), Vec3::NEG_Z, f32::INFINITY)
            .unwrap();
        assert_eq!(hit.triangle, 1);
        assert!(bvh
            .intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::Z, f32::INFINITY)
            .is_none());
        assert!(bvh
            .intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z, 4.0)
            .is_none());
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
                for origin in [
                    Vec3::new(0.3, 2.0, -0.7),
                    Vec3::new(-1.0, 1.0, 1.0),
                    target + Vec3::Y,
                ] {
                    let dir = (target - origin).normalize();
                    assert!(
                        bvh.intersect(origin, dir, f32::INFINITY).is_some(),
                        "ray to {target} from {origin} missed"
                    );
                }
            }
        }
    }

    #[test]
    fn walk_offers_every_triangle_once() {
        // Entering every box, a region query sees each triangle exactly once: short leaves pad
        // their spare lanes with a repeated triangle, which the walk must not offer again (the
        // direction masks would clip it twice). Meshes of 1..=9 triangles make every leaf fill.
        struct Count(Vec<u32>);
        impl BoxVisitor for Count {
            type State = ();
            fn enter(&mut self, _: Vec3, _: Vec3, _: &()) -> Option<()> {
                Some(())
            }
            fn triangle(&mut self, t: u32, _: &()) {
                self.0[t as usize] += 1;
            }
        }
        for n in 1..=9u32 {
            let p = (0..=n).flat_map(|i| [Vec3::new(i as f32, 0.0, 0.0), Vec3::new(i as f32, 1.0, 0.1 * i as f32)]).collect();
            let t = (0..n).map(|i| [2 * i, 2 * i + 2, 2 * i + 1]).collect();
            let mesh = Mesh::new("strip", p, None, t).unwrap();
            let mut count = Count(vec![0; n as usize]);
            Bvh::build(&mesh).walk(&mut count, ());
            assert!(count.0.iter().all(|&c| c == 1), "{n} triangles: offered {:?} times", count.0);
        }
    }
}
