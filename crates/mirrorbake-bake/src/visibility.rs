//! The direction masks behind `hybrid`'s flag (`mirrorbake_core::visibility`; the argument is
//! in docs/hybrid.md): for every triangle T and side, the cells of directions in which a mirror
//! ray leaving T can hit the object again. A cell is set unless a proof says no ray can:
//!
//! - A ray that leaves side z of T starts at o = p + offset·z with p on T (the tracer's offset)
//!   and, as it is not traced as grazing, has r · z ≥ 0: it never comes below the plane at
//!   height `offset` over T. Whatever lies wholly below height `offset / 2` (a margin far above
//!   f32 round-off) cannot be hit; every other triangle is clipped to the part above.
//! - Every origin lies in T' = T lifted by `offset`. A ray from o ∈ T' hits a point q iff
//!   q − o is along r, so it can hit a (clipped) triangle Q along a direction of cell c only if
//!   the set W = Q ⊖ T' = {q − o} meets c's cone. The cone is the intersection of four half
//!   spaces through 0 (its great-circle edges): if W lies wholly outside one of them, no ray
//!   of c hits Q. max over W of n · w is max over Q of n · q − min over T' of n · o, so each
//!   test is a few dot products. A box (the BVH's, padded as for rays) is tested the same way
//!   with its support function, so a subtree is skipped with all its triangles.
//! - The cell's planes alone leave cells that W only passes near (a wide, low neighbour and a
//!   high cell): the edges of W's spherical hull are tried too (`hull_planes`), which makes the
//!   test complete (two convex spherical polygons are disjoint iff an edge of one separates them).
//! - Margins keep it sound in floating point: each plane is moved out by an angle of 1e-4 rad
//!   (the render's mirror direction and cell are exact to ~1e-6) plus 1e-6 of the mesh's scale
//!   (10 × what the triangle test accepts beyond a triangle's edges, with f32 rounding); a hull
//!   plane turns that distance into an angle with a lower bound on |w| (`distance_bound`).
//!
//! Cells are tested in 4 × 4 blocks first (a block's edges are its cells' edges, and it is a
//! cone over its corners in the same way), so a far box costs a handful of plane tests.

use crate::bvh::{BoxVisitor, Bvh};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::visibility::{
    grid_direction, triangle_frame, DirectionMasks, Mask, GRID, WORDS,
};
use arrayvec::ArrayVec;
use rayon::prelude::*;
use std::cell::Cell;
use std::sync::OnceLock;

/// sin of the angle every cell is widened by.
const ANGLE_MARGIN: f32 = 1e-4;
/// Triangles above the floor a side tests before it gives up and is traced in every direction:
/// the work stays bounded on any mesh (the inside of a closed mesh, which sees everything, is
/// all traced anyway; meshes are normally seen from the front of their winding). A back side
/// counts the triangles its walk reaches before it tests any (`Visitor::counting`), so one
/// that ends full costs a walk of boxes only.
const FRONT_BUDGET: u32 = 1500;
const BACK_BUDGET: u32 = 64;
/// A box whose bounding sphere, grown by T''s, subtends less than this (radians, about half a
/// cell) from T' sets the cells it meets without being opened.
const FAR_BOX: f32 = 0.06;
/// A box whose bounding sphere, grown by T''s, subtends more than this is tested by blocks only.
const NEAR_BOX: f32 = 0.5;
/// Cells per block side.
const BLOCK: u32 = 4;
const BLOCKS: u32 = GRID / BLOCK;

/// The masks of every triangle, both sides, for rays offset by `offset_scale` × the mesh's
/// bounding-box diagonal (the table's `offset_scale`). Parallel over triangles; the result does
/// not depend on the thread count.
pub fn direction_masks(mesh: &Mesh, bvh: &Bvh, offset_scale: f32) -> DirectionMasks {
    let offset = offset_scale * mesh.extent();
    let scale = crate::bvh::coordinate_scale(mesh);
    // How far from a triangle its test may accept a hit: barycentric 1e-6 of the triangle plus
    // the rounding of f32 positions, each under 1e-7 of the scale; taken 10× larger.
    let abs_margin = scale * 1e-6 + f32::MIN_POSITIVE;
    let masks: Vec<Mask> = (0..2 * mesh.triangles().len())
        .into_par_iter()
        .map_init(
            || Scratch {
                n: vec![Vec3::ZERO; edges().len()],
                t_lo: vec![0.0; edges().len()],
                t_hi: vec![0.0; edges().len()],
                ranges: vec![Cell::new((0, 0.0, 0.0)); edges().len()],
                target: Cell::new(0),
            },
            |scratch, i| side_mask(mesh, bvh, i / 2, i % 2, offset, abs_margin, scratch),
        )
        .collect();
    DirectionMasks::from_masks(&masks)
}

/// The grid's edge planes in a triangle's frame: `n` unit, through 0 and the edge's two corners.
struct Edge {
    n: Vec3,
}

/// A cell's or block's four edges and, per edge, whether its inside is n · w ≥ 0 (`true`);
/// its four corners (indices into [`Grid::corners`]).
#[derive(Clone, Copy)]
struct Quad {
    edges: [u16; 4],
    inward: [bool; 4],
    corners: [u16; 4],
}

struct Grid {
    edges: Vec<Edge>,
    /// Grid point (i, j) at `j · (GRID + 1) + i`, unit, in the triangle's frame.
    corners: Vec<Vec3>,
    cells: Vec<Quad>,
    blocks: Vec<Quad>,
}

fn edges() -> &'static [Edge] {
    &grid().edges
}

/// Horizontal edge (i, j)–(i + 1, j), then vertical (i, j)–(i, j + 1).
fn h_edge(i: u32, j: u32) -> u16 {
    (j * GRID + i) as u16
}
fn v_edge(i: u32, j: u32) -> u16 {
    (GRID * (GRID + 1) + j * (GRID + 1) + i) as u16
}

fn grid() -> &'static Grid {
    static GRID_PLANES: OnceLock<Grid> = OnceLock::new();
    GRID_PLANES.get_or_init(|| {
        let plane = |a: Vec3, b: Vec3| Edge {
            n: a.cross(b).normalize(),
        };
        let mut edges = Vec::new();
        for j in 0..=GRID {
            for i in 0..GRID {
                edges.push(plane(grid_direction(i, j), grid_direction(i + 1, j)));
            }
        }
        for j in 0..GRID {
            for i in 0..=GRID {
                edges.push(plane(grid_direction(i, j), grid_direction(i, j + 1)));
            }
        }
        // A quad from (i, j) spanning `w` cells: its edges are the unit edges at its sides
        // (each side lies on one great circle, so any of its unit edges has the side's plane).
        let quad = |edges: &[Edge], i: u32, j: u32, w: u32| {
            let e = [
                h_edge(i, j),
                h_edge(i, j + w),
                v_edge(i, j),
                v_edge(i + w, j),
            ];
            let centre: Vec3 = [(i, j), (i + w, j), (i + w, j + w), (i, j + w)]
                .iter()
                .map(|&(a, b)| grid_direction(a, b).normalize())
                .sum();
            let corners = [(i, j), (i + w, j), (i + w, j + w), (i, j + w)]
                .map(|(a, b)| (b * (GRID + 1) + a) as u16);
            Quad {
                edges: e,
                inward: e.map(|k| edges[k as usize].n.dot(centre) >= 0.0),
                corners,
            }
        };
        let corners = (0..(GRID + 1) * (GRID + 1))
            .map(|k| grid_direction(k % (GRID + 1), k / (GRID + 1)).normalize())
            .collect();
        let cells = (0..GRID * GRID)
            .map(|c| quad(&edges, c % GRID, c / GRID, 1))
            .collect();
        let blocks = (0..BLOCKS * BLOCKS)
            .map(|b| quad(&edges, (b % BLOCKS) * BLOCK, (b / BLOCKS) * BLOCK, BLOCK))
            .collect();
        Grid {
            edges,
            corners,
            cells,
            blocks,
        }
    })
}

/// Per-thread buffers: the edge normals in world space and their range over T'; and, per
/// edge, its range over the triangle being tested (`Visitor::triangle`), stamped with the
/// number of that test (`target`) so that the cells and blocks sharing an edge compute it once.
struct Scratch {
    n: Vec<Vec3>,
    t_lo: Vec<f32>,
    t_hi: Vec<f32>,
    ranges: Vec<Cell<(u32, f32, f32)>>,
    target: Cell<u32>,
}

impl Scratch {
    /// A new stamp for `ranges`: the next triangle test's (0 never is one: stamps start at 0).
    fn next_target(&self) -> u32 {
        let t = self.target.get().wrapping_add(1);
        if t == 0 {
            for r in &self.ranges {
                r.set((0, 0.0, 0.0));
            }
            self.target.set(1);
            return 1;
        }
        self.target.set(t);
        t
    }

    /// Edge `e`'s range over the current target: from `ranges` if this test (`target`) has
    /// computed it already, else `range()`, kept.
    #[inline]
    fn range_once(&self, target: u32, e: usize, range: impl FnOnce() -> (f32, f32)) -> (f32, f32) {
        let (stamp, lo, hi) = self.ranges[e].get();
        if stamp == target {
            return (lo, hi);
        }
        let (lo, hi) = range();
        self.ranges[e].set((target, lo, hi));
        (lo, hi)
    }
}

/// Block `b`'s cells: two whole rows of the grid per mask word, so a block's four rows are in
/// words `first` and `first + 1`, at the same bits of each (`bits`).
const _: () = assert!(GRID == 16 && BLOCK == 4 && WORDS == 8);
#[inline]
fn block_words(b: u32) -> (usize, u32) {
    let (bi, bj) = (b % BLOCKS, b / BLOCKS);
    (2 * bj as usize, 0x000F_000F << (BLOCK * bi))
}

fn and_not(a: &Mask, b: &Mask) -> Mask {
    std::array::from_fn(|w| a[w] & !b[w])
}
fn is_empty(m: &Mask) -> bool {
    m.iter().all(|&w| w == 0)
}

/// One triangle side's mask.
fn side_mask(
    mesh: &Mesh,
    bvh: &Bvh,
    t: usize,
    side: usize,
    offset: f32,
    abs_margin: f32,
    s: &mut Scratch,
) -> Mask {
    let Some((x, y, z)) = triangle_frame(mesh, t, side) else {
        return [u32::MAX; WORDS];
    };
    let g = grid();
    let lifted = mesh.triangles()[t].map(|i| mesh.positions()[i as usize] + offset * z);
    for (k, e) in g.edges.iter().enumerate() {
        let n = x * e.n.x + y * e.n.y + z * e.n.z;
        let d = lifted.map(|p| n.dot(p));
        s.n[k] = n;
        s.t_lo[k] = d[0].min(d[1]).min(d[2]);
        s.t_hi[k] = d[0].max(d[1]).max(d[2]);
    }
    let centre = (lifted[0] + lifted[1] + lifted[2]) / 3.0;
    let radius = lifted
        .iter()
        .map(|p| (*p - centre).length())
        .fold(0.0, f32::max);
    let mut v = Visitor {
        mesh,
        source: t as u32,
        frame: (x, y, z),
        lifted,
        z,
        floor: z.dot(lifted[0]) - 0.5 * offset,
        centre,
        radius,
        abs_margin,
        s,
        result: [0; WORDS],
        q: Vec::with_capacity(4),
        budget: if side == 0 { FRONT_BUDGET } else { BACK_BUDGET },
        counting: side == 1,
    };
    if v.counting {
        // A back side mostly sees the inside of a closed mesh and ends full: count what its
        // walk reaches above the floor (boxes tested, triangles not) before testing anything.
        // Full when the budget ran out, or when far boxes alone set every cell (the full walk
        // sets every cell this one does: cells are only ever added).
        bvh.walk(&mut v, [u32::MAX; WORDS]);
        if v.result == [u32::MAX; WORDS] {
            return v.result;
        }
        (v.result, v.budget, v.counting) = ([0; WORDS], BACK_BUDGET, false);
    }
    bvh.walk(&mut v, [u32::MAX; WORDS]);
    v.result
}

struct Visitor<'a> {
    mesh: &'a Mesh,
    source: u32,
    /// The triangle's frame (x, y, z) and T'.
    frame: (Vec3, Vec3, Vec3),
    lifted: [Vec3; 3],
    /// The side's normal, and the height below which nothing can be hit.
    z: Vec3,
    floor: f32,
    /// Bounding sphere of T'.
    centre: Vec3,
    radius: f32,
    abs_margin: f32,
    s: &'a Scratch,
    result: Mask,
    q: Vec<Vec3>,
    /// Triangles this side may still test before it gives up (and is all traced).
    budget: u32,
    /// Whether triangles are only counted against the budget, not tested.
    counting: bool,
}

impl Visitor<'_> {
    /// Whether W (given by `range(edge)` = (min, max) over the target of n · q) may meet the quad.
    #[inline]
    fn quad_may_meet(
        &self,
        quad: &Quad,
        margin: f32,
        range: &impl Fn(usize) -> (f32, f32),
    ) -> bool {
        (0..4).all(|i| {
            let e = quad.edges[i] as usize;
            let (q_lo, q_hi) = range(e);
            if quad.inward[i] {
                q_hi - self.s.t_lo[e] + margin >= 0.0
            } else {
                q_lo - self.s.t_hi[e] - margin <= 0.0
            }
        })
    }

    /// The cells of `candidates` that W may meet, block by block: those no edge plane of theirs
    /// separates from W (`range`), nor one of `hull`'s planes (n, m: W's directions have n · ŵ
    /// ≤ m; a quad whose corners all have n · ĉ > m is disjoint from it). The edge planes go
    /// first, over all blocks and cells: most tests end there, and `hull` (a few thousand
    /// instructions) is computed only when some cell survives them.
    fn cells_met(
        &self,
        candidates: &Mask,
        margin: f32,
        range: impl Fn(usize) -> (f32, f32),
        hull: impl FnOnce() -> HullPlanes,
        fine: bool,
    ) -> Mask {
        let g = grid();
        let mut by_edges = [0u32; WORDS];
        for b in 0..BLOCKS * BLOCKS {
            let (first, bits) = block_words(b);
            let cand = [candidates[first] & bits, candidates[first + 1] & bits];
            if cand == [0, 0] || !self.quad_may_meet(&g.blocks[b as usize], margin, &range) {
                continue;
            }
            if !fine {
                by_edges[first] |= cand[0];
                by_edges[first + 1] |= cand[1];
                continue;
            }
            for_each_cell(first, cand, |w, c| {
                if self.quad_may_meet(&g.cells[c as usize], margin, &range) {
                    by_edges[w] |= 1 << (c % 32);
                }
            });
        }
        if is_empty(&by_edges) {
            return by_edges;
        }
        let planes = hull();
        if planes.is_empty() {
            return by_edges;
        }
        let mut met = [0u32; WORDS];
        for b in 0..BLOCKS * BLOCKS {
            let (first, bits) = block_words(b);
            let cand = [by_edges[first] & bits, by_edges[first + 1] & bits];
            if cand == [0, 0] || separated(&g.blocks[b as usize], &planes) {
                continue;
            }
            for_each_cell(first, cand, |w, c| {
                if !separated(&g.cells[c as usize], &planes) {
                    met[w] |= 1 << (c % 32);
                }
            });
        }
        met
    }

    /// The planes through 0 with every w of W = Q ⊖ T' on one side (the edges of W's spherical
    /// hull), in the triangle's frame, each with the n · ŵ bound that holds for every point
    /// within the triangle test's tolerance of W. With a cell's own edge planes they make a
    /// complete separating-plane test: two convex spherical polygons are disjoint iff an edge of
    /// one separates them. Empty when W reaches down to T' (nothing then bounds its directions
    /// away from the cells').
    ///
    /// The candidates are the edges of the 2-D convex hull of W's vertices projected from 0
    /// onto a plane all of W lies in front of (the axis `distance_bound` found): a plane
    /// through 0 and two vertices bounds the cone W spans iff their projections are a hull
    /// edge. Each candidate is then checked against every vertex, so rounding in the
    /// projection can only lose a plane (a looser mask), never accept a wrong one.
    fn hull_planes(&self) -> HullPlanes {
        let (x, y, z) = self.frame;
        let mut w = [Vec3::ZERO; 12];
        let mut n = 0;
        for q in &self.q {
            for t in &self.lifted {
                let d = *q - *t;
                w[n] = Vec3::new(d.dot(x), d.dot(y), d.dot(z));
                n += 1;
            }
        }
        let w = &w[..n];
        // Every w of W is at least `low` long (a lower bound on the distance from T' to Q): the
        // bound that turns the tolerance (a distance) into an angle.
        let (low, axis) = self.distance_bound(w);
        let reach = w.iter().map(|v| v.length()).fold(0.0, f32::max);
        let slack = self.abs_margin + 1e-6 * reach;
        if !(low > 4.0 * slack) {
            return HullPlanes::new();
        }
        let bound = slack / (low - self.abs_margin) + ANGLE_MARGIN;
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let mut order: [(f32, f32, u8); 12] = [(0.0, 0.0, 0); 12];
        for (i, p) in w.iter().enumerate() {
            let h = axis.dot(*p);
            order[i] = (u.dot(*p) / h, v.dot(*p) / h, i as u8);
        }
        let hull = convex_hull_2d(&mut order[..n]);
        let mut planes = HullPlanes::new();
        for k in 0..hull.len() {
            let (a, b) = (w[hull[k] as usize], w[hull[(k + 1) % hull.len()] as usize]);
            let c = a.cross(b);
            let len = c.length();
            if !(len > 1e-12 * a.length() * b.length()) {
                continue;
            }
            let c = c / len;
            let (lo, hi) = w
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(c.dot(*v)), hi.max(c.dot(*v)))
                });
            if hi <= 1e-6 * reach {
                planes.push((c, bound));
            } else if lo >= -1e-6 * reach {
                planes.push((-c, bound));
            }
        }
        planes
    }

    /// A lower bound on |w| over W (given by its vertices, in the triangle's frame), and the
    /// unit axis it was found along: the largest gap min over W of a · w along a few unit axes
    /// a (any axis's gap is a lower bound on the distance from 0 to W, that is from T' to Q).
    /// The axes: up, T's in-plane edge normals, and halfway between each and up, which catch a
    /// neighbour across an edge at any slope.
    fn distance_bound(&self, w: &[Vec3]) -> (f32, Vec3) {
        let (x, y, _) = self.frame;
        let local = |v: Vec3| Vec3::new(v.dot(x), v.dot(y), 0.0);
        let gap = |a: Vec3| w.iter().map(|v| a.dot(*v)).fold(f32::INFINITY, f32::min);
        let mut best = (gap(Vec3::Z), Vec3::Z);
        for i in 0..3 {
            let e = local(self.lifted[(i + 1) % 3] - self.lifted[i]);
            let inner = local(self.lifted[(i + 2) % 3] - self.lifted[i]);
            let mut n = Vec3::new(e.y, -e.x, 0.0).normalize_or_zero();
            if n.dot(inner) > 0.0 {
                n = -n;
            }
            for a in [n, (n + Vec3::Z).normalize()] {
                let g = gap(a);
                if g > best.0 {
                    best = (g, a);
                }
            }
        }
        best
    }

    fn margin(&self, reach: f32) -> f32 {
        ANGLE_MARGIN * (reach + self.radius) + self.abs_margin
    }
}

/// At most 12 points (W's vertices: 4 of the clipped target by 3 of T'), so each chain keeps at
/// most 11 after its last pop, and the hull and its planes number at most 22.
const HULL: usize = 22;
/// The planes of W's spherical hull, each with its bound ([`Visitor::hull_planes`]).
type HullPlanes = ArrayVec<(Vec3, f32), HULL>;

/// The convex hull of a few 2-D points (x, y, id), counter-clockwise, as ids (Andrew's
/// monotone chain; collinear points dropped). A dozen points: not worth a crate.
fn convex_hull_2d(p: &mut [(f32, f32, u8)]) -> ArrayVec<u8, HULL> {
    type P = (f32, f32, u8);
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: P, a: P, b: P| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let chain = |points: &mut dyn Iterator<Item = P>| {
        let mut c: ArrayVec<P, 12> = ArrayVec::new();
        for q in points {
            while c.len() >= 2 && cross(c[c.len() - 2], c[c.len() - 1], q) <= 0.0 {
                c.pop();
            }
            c.push(q);
        }
        c.pop();
        c
    };
    let mut hull: ArrayVec<u8, HULL> = chain(&mut p.iter().copied()).iter().map(|h| h.2).collect();
    hull.extend(chain(&mut p.iter().rev().copied()).iter().map(|h| h.2));
    hull
}

/// `f(word, cell)` for every cell set in words `first` and `first + 1` of a mask (`words`).
#[inline]
fn for_each_cell(first: usize, words: [u32; 2], mut f: impl FnMut(usize, u32)) {
    for (k, mut bits) in words.into_iter().enumerate() {
        let w = first + k;
        while bits != 0 {
            f(w, w as u32 * 32 + bits.trailing_zeros());
            bits &= bits - 1;
        }
    }
}

/// Whether one of `hull`'s planes has the whole quad on its far side.
#[inline]
fn separated(quad: &Quad, hull: &[(Vec3, f32)]) -> bool {
    let corners = &grid().corners;
    hull.iter()
        .any(|&(n, m)| quad.corners.iter().all(|&c| n.dot(corners[c as usize]) > m))
}

impl BoxVisitor for Visitor<'_> {
    type State = Mask;

    fn enter(&mut self, lo: Vec3, hi: Vec3, parent: &Mask) -> Option<Mask> {
        let candidates = and_not(parent, &self.result);
        if is_empty(&candidates) {
            return None;
        }
        let (c, h) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
        let support = |n: Vec3| n.abs().dot(h);
        if self.z.dot(c) + support(self.z) < self.floor {
            return None;
        }
        let dist = (c - self.centre).length();
        let margin = self.margin(dist + h.length());
        let far = h.length() + self.radius < FAR_BOX * dist;
        // (Not kept per test as a triangle's ranges are: two dot products cost less than that)
        let range = |e: usize| {
            let n = self.s.n[e];
            let (m, r) = (n.dot(c), support(n));
            (m - r, m + r)
        };
        // A box close to T' meets most cells of every block it meets: its cells are left to its
        // children and triangles (testing them here costs more than it prunes).
        let near = h.length() + self.radius > NEAR_BOX * dist;
        let met = self.cells_met(&candidates, margin, range, HullPlanes::new, !near);
        if is_empty(&met) {
            return None;
        }
        // A box that looks small from T' (its directions span less than a cell) is a target
        // itself: the cells it meets hold every cell its triangles meet, give or take a cell.
        if far {
            for w in 0..WORDS {
                self.result[w] |= met[w];
            }
            return None;
        }
        Some(met)
    }

    fn triangle(&mut self, triangle: u32, state: &Mask) {
        if triangle == self.source {
            return;
        }
        let candidates = and_not(state, &self.result);
        if is_empty(&candidates) {
            return;
        }
        // The part of the triangle above the floor (Sutherland–Hodgman against one plane).
        let p = self.mesh.triangles()[triangle as usize].map(|i| self.mesh.positions()[i as usize]);
        let h = p.map(|v| self.z.dot(v) - self.floor);
        self.q.clear();
        for i in 0..3 {
            let j = (i + 1) % 3;
            if h[i] >= 0.0 {
                self.q.push(p[i]);
            }
            if (h[i] >= 0.0) != (h[j] >= 0.0) {
                let t = h[i] / (h[i] - h[j]);
                self.q.push(p[i] + (p[j] - p[i]) * t);
            }
        }
        if self.q.is_empty() {
            return;
        }
        if self.budget == 0 {
            // Too much to look at: give up on this side, conservatively (everything traced).
            self.result = [u32::MAX; WORDS];
            return;
        }
        self.budget -= 1;
        if self.counting {
            return;
        }
        let reach = self
            .q
            .iter()
            .map(|v| (*v - self.centre).length())
            .fold(0.0, f32::max);
        let margin = self.margin(reach);
        let q = &self.q;
        let target = self.s.next_target();
        let met = self.cells_met(
            &candidates,
            margin,
            |e| {
                self.s.range_once(target, e, || {
                    let n = self.s.n[e];
                    q.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                        let d = n.dot(*v);
                        (lo.min(d), hi.max(d))
                    })
                })
            },
            || self.hull_planes(),
            true,
        );
        for w in 0..WORDS {
            self.result[w] |= met[w];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mirrorbake_core::visibility::{EMPTY, FULL};

    fn tri_mesh(p: Vec<Vec3>, t: Vec<[u32; 3]>) -> Mesh {
        Mesh::new("test", p, None, t).unwrap()
    }

    #[test]
    fn a_lone_triangle_sees_nothing_and_two_facing_ones_see_each_other() {
        let one = tri_mesh(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]);
        let m = direction_masks(&one, &Bvh::build(&one), 1e-4);
        assert_eq!(m.index, vec![EMPTY, EMPTY]);
        // Two parallel triangles facing each other, 1 apart: the lower one's upward side sees
        // the upper one straight up (cells around the zenith) and nothing near the horizon.
        let two = tri_mesh(
            vec![
                Vec3::new(-1.0, -1.0, 0.0),
                Vec3::new(1.0, -1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(0.0, 1.0, 1.0),
                Vec3::new(1.0, -1.0, 1.0),
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        );
        let m = direction_masks(&two, &Bvh::build(&two), 1e-4);
        assert_eq!(
            m.index[1], EMPTY,
            "the lower triangle's underside sees nothing"
        );
        assert!(m.may_hit(&two, 0, 0, Vec3::Z));
        assert!(!m.may_hit(&two, 0, 0, Vec3::new(1.0, 0.0, 0.05).normalize()));
        assert!(
            m.may_hit(&two, 1, 0, -Vec3::Z),
            "the upper one faces down (its winding)"
        );
        assert!(m.index[0] != FULL && m.index[0] != EMPTY);
    }

    #[test]
    fn a_back_side_gives_up_past_its_budget_of_triangles_above_its_floor() {
        // Triangle 0 faces up; below its back side, a sheet of n small triangles, each seen
        // in its own few cells. The budget counts them without testing them (the walk only
        // tests boxes first), so n = BACK_BUDGET still gets a real mask and one more is full.
        let sheet = |n: u32| {
            let mut p = vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
            let mut t = vec![[0, 1, 2]];
            for k in 0..n {
                let c = Vec3::new((k % 9) as f32 * 0.3 - 1.2, (k / 9) as f32 * 0.3 - 1.2, -1.0);
                let i = p.len() as u32;
                p.extend([c, c + Vec3::new(0.1, 0.0, 0.0), c + Vec3::new(0.0, 0.1, 0.0)]);
                t.push([i, i + 1, i + 2]);
            }
            let mesh = tri_mesh(p, t);
            direction_masks(&mesh, &Bvh::build(&mesh), 1e-4).index[1]
        };
        let within = sheet(BACK_BUDGET);
        assert!(within != FULL && within != EMPTY, "{BACK_BUDGET} triangles: a real mask");
        assert_eq!(sheet(BACK_BUDGET + 1), FULL);
    }
}
