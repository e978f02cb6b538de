//! The escape cut: a vertex's first rays all leave one point into one hemisphere, and most of
//! them leave the object at once (81 % on the teapot). Per vertex, up to 32 of the 8-wide
//! tree's boxes (64 on a tree past 8 MB, [`cut_boxes_for`]) that hold every triangle not
//! wholly below the vertex's tangent plane (a little
//! below the rays' origin, as [`Bvh::leaves_below`] takes it) make the cut. A ray that misses
//! all of them leaves the object: slab tests of 8 rays at a time against each box prove it,
//! about two instructions per ray and box, where a walk down to the leaves around the vertex
//! costs some 600. On the teapot the cut lets 61 % of all first rays go (76 % of those that
//! leave at once); with the walks that start from it, the bake runs 12 % fewer instructions
//! (docs/figures.md, "The escape cut").
//!
//! Why it is exact: the cut's boxes are the walk's boxes, tested by the walk's own slab test
//! over t in [0, ∞) on the same numbers ([`super::wide::avx2::rays_entering`]), so a ray that
//! misses one is a ray the walk never takes into it; every triangle outside the cut lies wholly
//! below the plane, which a ray leaving `offset` above the tangent plane into its hemisphere
//! cannot reach (the argument of [`Bvh::leaves_below`], here with a margin of the coordinates'
//! round-off below it too, as those triangles may lie anywhere on the mesh). So a ray the cut
//! lets go is one the walk finds no hit for, and the k = 1 the bake writes for it is the walk's.
//!
//! The rays the cut does not let go walk from its boxes ([`LeafSkip`] carries them) instead of
//! the root: the tree above them and the boxes around the vertex below the plane, which every
//! first ray used to enter, are not walked at all. The closest hit is the same: the same box and
//! triangle tests below the cut give the same distance bit for bit, and between triangles hit at
//! exactly that distance every walk names the lower index, in whatever order it reaches them
//! (test `a_first_ray_the_escape_cut_lets_go_hits_nothing_and_the_walk_from_the_cut_finds_the_same_hit`).
//!
//! The cut is found by opening boxes from the root: first every box around the origin, down to
//! the leaves; then, while the cut has room, the widest-looking box (its bounding sphere's
//! radius against its distance). Opening replaces a box by its children, less those wholly
//! below the plane. A leaf around the origin that rises above the plane (a concave spot, where
//! the surface rises above its own tangent plane) is entered by every ray, so the cut keeps it
//! (up to two) and tests each ray against its triangles instead, by the walk's own triangle
//! test. A vertex whose cut would need more boxes than it has room for gets none: its rays are
//! walked as before.

use super::wide::{Node8, START_BOXES, W8};
use super::{Bvh, LeafSkip, LEAF, W};
use arrayvec::ArrayVec;
use mirrorbake_core::glam::Vec3;

// The sizes were chosen by callgrind's instruction count of `bake teapot --threads 1`
// (docs/figures.md): 16 or 24 boxes leave more vertices without a cut, 48 or 64 cost its rays
// more than they let go; opening more or wider-looking boxes was a wash.
/// Boxes a cut may hold, its near leaves' included, on a tree of up to [`BIG_TREE_BYTES`]:
/// each other box costs every ray about two instructions (8 rays a test).
const CUT_BOXES: usize = 32;
/// A tree past this many bytes (nodes and leaves: some 130 k triangles; `teapot:40`'s is about
/// 6.4 MB, `teapot:56`'s 12.3 MB) is deeper around each vertex, so more of its vertices need more than
/// [`CUT_BOXES`] boxes and would get no cut (36–55 % of `teapot:177`'s against 11 % of the
/// teapot's): such a tree's cuts may hold [`START_BOXES`] (64). There they let 41–45 % of the
/// first rays go instead of 25–28 %, and the 1 M-vertex trace takes 0.96 × the time (slices of
/// it and of `teapot:56`: 0.83–1.06, median 0.94); 128 boxes were no faster, and on the
/// teapot and the bunny 64 were no faster or slower (docs/figures.md, "A bigger escape cut").
const BIG_TREE_BYTES: usize = 8 << 20;

/// The most boxes an escape cut may hold on a tree of `tree_bytes` (the walk's nodes and leaves).
pub(super) fn cut_boxes_for(tree_bytes: usize) -> usize {
    if tree_bytes > BIG_TREE_BYTES {
        START_BOXES
    } else {
        CUT_BOXES
    }
}
/// Leaves around the origin rising above the plane that a cut may keep (tested per ray, about
/// 50 instructions each).
const NEAR_LEAVES: usize = 2;
/// Boxes held while the boxes around the origin are opened, before the cut must fit.
const WORK_BOXES: usize = 128;
/// Boxes opened per vertex at most once those around the origin are (each costs a node's
/// eight plane tests).
const MAX_OPENS: usize = 16;
/// A box is opened while its bounding sphere's radius is above this times its distance from
/// the origin (a half-angle of 45°): smaller-looking ones are kept whole.
const OPEN_RATIO: f32 = 1.0;

/// The boxes a vertex's first rays must miss to leave the object (see the module docs), or
/// none when the vertex has no useful cut.
#[derive(Default)]
pub struct EscapeCut {
    /// The boxes less the origin (x min, x max, y min, …), as the walk's slab test forms them.
    boxes: ArrayVec<[f32; 6], START_BOXES>,
    /// Leaves around the origin that rise above the plane, whose triangles every ray is
    /// tested against (their boxes would take every ray).
    near: ArrayVec<u32, NEAR_LEAVES>,
    origin: Vec3,
    active: bool,
    /// The rays' reciprocal directions, per axis, padded to a multiple of 8.
    inv: [Vec<f32>; 3],
    /// Per 8 rays, bit i set: ray 8c + i enters a box of the cut (it must be walked).
    enters: Vec<u8>,
}

impl EscapeCut {
    /// Whether ray `i` of those given to [`Bvh::mark_escaping`] is proven to leave the object.
    #[inline]
    pub fn escapes(&self, i: usize) -> bool {
        self.active && self.enters[i / 8] & (1 << (i % 8)) == 0
    }
}

/// A box of the cut being built: slot `slot` of `node`, the child it bounds, and how wide it
/// looks from the origin (its bounding sphere's squared radius against its squared distance).
#[derive(Clone, Copy)]
struct Entry {
    node: u32,
    slot: u8,
    child: u32,
    /// Squared distance from the origin to the box (0: the origin is in it).
    gap: f32,
    r2: f32,
    /// Whether it may still be opened (a node that did not fit stays whole).
    open: bool,
    /// A leaf around the origin (its triangles are tested, not its box).
    near: bool,
}

impl Bvh {
    /// The plane to give [`Bvh::escape_cut`] for rays leaving `offset` above `p` along the unit
    /// normal `n`: halfway up, as the bake gives [`Bvh::leaves_below`], less 1e-5 of the
    /// coordinates' scale (10× what the triangle test accepts past a triangle's edges), as the
    /// cut's triangles may lie anywhere on the mesh. Below `p` for an offset too small to
    /// clear that margin (or a mesh far from the coordinates' origin, whose round-off is
    /// larger): then the leaves around the vertex stay in the cut as near leaves, and with
    /// more than [`NEAR_LEAVES`] of them the vertex has no cut.
    pub fn escape_plane(&self, p: Vec3, n: Vec3, offset: f32) -> f32 {
        p.dot(n) + 0.5 * offset - 1e-5 * self.scale
    }

    /// The escape cut of the rays leaving `origin` into the hemisphere of `n`, for the triangles
    /// not wholly below the plane `x · n = plane` (see the module docs for the plane to take).
    /// Only the 8-wide tree has one: on other CPUs the cut stays inactive.
    ///
    /// With a cut, `skip` (the same rays' [`Bvh::leaves_below`]) also gets the cut's boxes for
    /// the rays' walks to start from: every triangle they can hit is in them.
    pub fn escape_cut(&self, origin: Vec3, n: Vec3, plane: f32, cut: &mut EscapeCut, skip: &mut LeafSkip) {
        cut.boxes.clear();
        cut.active = false;
        skip.start.clear();
        let Some(wide) = &self.wide else { return };
        if wide.root & LEAF != 0 {
            return;
        }
        let (n_hi, n_lo) = (n.max(Vec3::ZERO), n.min(Vec3::ZERO));
        // A node's children not wholly below the plane, as entries. Lane by lane over the
        // node's arrays first, which the compiler turns into SIMD
        let children = |index: u32, out: &mut ArrayVec<Entry, W8>| {
            out.clear();
            let node = &wide.nodes[index as usize];
            let b = &node.b;
            let (mut top, mut gap, mut r2) = ([0.0f32; W8], [0.0f32; W8], [0.0f32; W8]);
            for l in 0..W8 {
                // The box's highest corner over the plane: below it, nothing in it is reached
                top[l] = n_hi.x * b[1][l] + n_lo.x * b[0][l] + n_hi.y * b[3][l] + n_lo.y * b[2][l] + n_hi.z * b[5][l] + n_lo.z * b[4][l];
                let d = |a: usize, o: f32| (b[2 * a][l] - o).max(o - b[2 * a + 1][l]).max(0.0);
                let (dx, dy, dz) = (d(0, origin.x), d(1, origin.y), d(2, origin.z));
                gap[l] = dx * dx + dy * dy + dz * dz;
                let e = |a: usize| b[2 * a + 1][l] - b[2 * a][l];
                r2[l] = 0.25 * (e(0) * e(0) + e(1) * e(1) + e(2) * e(2));
            }
            for slot in 0..W8 {
                if node.valid & (1 << slot) == 0 || top[slot] < plane {
                    continue;
                }
                let child = node.child[slot];
                if child & LEAF != 0 && self.leaf_below(child, n, plane) {
                    continue;
                }
                out.push(Entry { node: index, slot: slot as u8, child, gap: gap[slot], r2: r2[slot], open: child & LEAF == 0, near: gap[slot] == 0.0 && child & LEAF != 0 });
            }
        };
        let mut entries: ArrayVec<Entry, { WORK_BOXES + W8 }> = ArrayVec::new();
        let mut kids = ArrayVec::new();
        // First every box around the origin, down to the leaves; their other children wait in
        // `entries`. A leaf around the origin that rises above the plane (a concave spot) stays
        // in the cut: every ray enters its box, so its triangles are tested instead
        let mut around = ArrayVec::<u32, WORK_BOXES>::new();
        around.push(wide.root);
        cut.near.clear();
        while let Some(node) = around.pop() {
            children(node, &mut kids);
            for e in &kids {
                if e.gap == 0.0 && e.child & LEAF == 0 {
                    if around.try_push(e.child).is_err() {
                        return;
                    }
                } else if entries.try_push(*e).is_err() || (e.near && cut.near.try_push(e.child).is_err()) {
                    return;
                }
            }
        }
        // Then the widest-looking boxes, while the cut has room
        for _ in 0..MAX_OPENS {
            let widest = entries
                .iter()
                .enumerate()
                .filter(|(_, e)| e.open && e.r2 > OPEN_RATIO * OPEN_RATIO * e.gap)
                .max_by(|a, b| (a.1.r2 * b.1.gap).total_cmp(&(b.1.r2 * a.1.gap)))
                .map(|(i, _)| i);
            let Some(i) = widest else { break };
            children(entries[i].child, &mut kids);
            // (Past a full cut, only opens that shrink it: a box straddling the plane whose
            // children fall below it. A child around the origin, which nesting boxes rule out
            // but for round-off, keeps its parent whole: near leaves come from the first pass)
            if entries.len() - 1 + kids.len() > wide.cut_boxes.max(entries.len() - 1) || kids.iter().any(|e| e.gap == 0.0) {
                entries[i].open = false;
                continue;
            }
            entries.swap_remove(i);
            entries.extend(kids.iter().copied());
        }
        if entries.len() > wide.cut_boxes {
            return;
        }
        // The boxes less the origin, as the walk's slab test forms them first; and as they are,
        // in nodes of eight, for the walks to start from
        for e in entries.iter().filter(|e| !e.near) {
            let b = &wide.nodes[e.node as usize].b;
            cut.boxes.push(std::array::from_fn(|i| b[i][e.slot as usize] - origin[i / 2]));
        }
        cut.origin = origin;
        for boxes in entries.chunks(W8) {
            let mut node = Node8 { b: [[0.0; W8]; 6], child: [0; W8], valid: 0 };
            for (slot, e) in boxes.iter().enumerate() {
                for (i, plane) in node.b.iter_mut().enumerate() {
                    plane[slot] = wide.nodes[e.node as usize].b[i][e.slot as usize];
                }
                node.child[slot] = e.child;
                node.valid |= 1 << slot;
            }
            skip.start.push(node);
        }
        cut.active = true;
    }

    /// Marks which of the rays along `dirs` (from the cut's origin, into its hemisphere) the
    /// cut proves leave the object without a walk: those that miss every box of an active cut
    /// and every triangle of its near leaves ([`EscapeCut::escapes`]).
    pub fn mark_escaping(&self, cut: &mut EscapeCut, dirs: &[Vec3]) {
        if !cut.active {
            return;
        }
        let chunks = dirs.len().div_ceil(8);
        for (a, inv) in cut.inv.iter_mut().enumerate() {
            inv.clear();
            inv.extend(dirs.iter().map(|d| super::reciprocal(d[a])));
            inv.resize(8 * chunks, 1.0);
        }
        cut.enters.clear();
        cut.enters.resize(chunks, 0);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: a cut is active only when the 8-wide tree was built, which needs AVX2; the
        // reciprocals are padded to 8 per mask
        unsafe {
            super::wide::avx2::rays_entering(&cut.boxes, [&cut.inv[0], &cut.inv[1], &cut.inv[2]], &mut cut.enters);
        }
        #[cfg(not(target_arch = "x86_64"))]
        cut.enters.fill(0xff);
        // The rays that miss every box: against the near leaves' triangles, by the walk's own
        // test (the same ray data, any t), so a ray that misses them is one the walk finds no
        // hit in them for
        if !cut.near.is_empty() {
            for (i, &d) in dirs.iter().enumerate() {
                if cut.enters[i / 8] & (1 << (i % 8)) == 0 {
                    let r = super::RayData::new(cut.origin, d);
                    if cut.near.iter().any(|&leaf| r.triangles(&self.leaves[(leaf & !LEAF) as usize], f32::INFINITY).is_some()) {
                        cut.enters[i / 8] |= 1 << (i % 8);
                    }
                }
            }
        }
    }

    /// Whether every triangle of leaf `leaf` (a child reference) lies wholly below the plane:
    /// the test [`Bvh::leaves_below`] makes, lane by lane.
    pub(super) fn leaf_below(&self, leaf: u32, n: Vec3, plane: f32) -> bool {
        let t = &self.leaves[(leaf & !LEAF) as usize];
        let mut high = [0.0f32; W];
        for (l, high) in high.iter_mut().enumerate() {
            let (x, y, z) = (t.v0[0][l], t.v0[1][l], t.v0[2][l]);
            let (e1, e2) = ([t.e1[0][l], t.e1[1][l], t.e1[2][l]], [t.e2[0][l], t.e2[1][l], t.e2[2][l]]);
            // The corners v0, v1 = v0 − e1, v2 = v0 + e2, each dotted as glam's dot does
            let d0 = x * n.x + y * n.y + z * n.z;
            let d1 = (x - e1[0]) * n.x + (y - e1[1]) * n.y + (z - e1[2]) * n.z;
            let d2 = (x + e2[0]) * n.x + (y + e2[1]) * n.y + (z + e2[2]) * n.z;
            *high = d0.max(d1).max(d2);
        }
        high.iter().all(|&h| h < plane)
    }
}
