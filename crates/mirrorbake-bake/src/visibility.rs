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
//!   plane turns that distance into an angle with a lower bound on |w| (`distance_axes`).
//!
//! Cells are tested in 4 × 4 blocks too (a block's edges are its cells' edges, and it is a cone
//! over its corners in the same way). Every cell's and block's edge lies on one of 90 planes
//! (`Grid::planes`), so a test computes W's range along the planes it needs (the blocks' sides,
//! then the lines inside the blocks that survive) four at a time, and removes the cells and
//! blocks of every edge that separates.

use crate::bvh::{BoxVisitor, Bvh};
use mirrorbake_core::glam::{Vec3, Vec4};
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::visibility::{
    grid_direction, triangle_frame, DirectionMasks, Mask, GRID, WORDS,
};
use arrayvec::ArrayVec;
use rayon::prelude::*;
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
            || Box::new(Planes::default()),
            |planes, i| side_mask(mesh, bvh, i / 2, i % 2, offset, abs_margin, planes),
        )
        .collect();
    DirectionMasks::from_masks(&masks)
}

/// The planes every cell and block edge lies on, four to a lane: first those of the grid lines
/// that bound blocks (`BLOCK_LANES` lanes), then those of the lines inside blocks; padded with
/// zero planes, which never separate.
const BLOCK_LANES: usize = 5;
const LANES: usize = 24;
const PLANES: usize = 4 * LANES;
const BLOCK_COUNT: usize = (BLOCKS * BLOCKS) as usize;

/// A cell's or block's four corners (indices into [`Grid::corners`]).
#[derive(Clone, Copy)]
struct Quad {
    corners: [u16; 4],
}

/// For each lane, each side a plane's inside may be on (`[n · w ≥ 0, n · w ≤ 0]`) and each
/// subset of the lane's four planes (bit k: plane 4 · lane + k has W wholly outside that side),
/// what they remove together: the cells (or blocks) with an edge on one of them whose inside
/// is that side.
type LaneRemoves<T> = [[[T; 16]; 2]; LANES];

struct Grid {
    /// Unit, through 0, in the triangle's frame; zero past the real ones.
    planes: [Vec3; PLANES],
    /// The lanes of block-line planes remove blocks (bit b: block b)...
    block_removes: Box<LaneRemoves<u16>>,
    /// ... and the lanes of the lines inside blocks, cells.
    cell_removes: Box<LaneRemoves<Mask>>,
    /// Per block, the inside lanes its cells' edges lie on: computed only for blocks that
    /// survive their sides.
    inside_lanes: [u32; BLOCK_COUNT],
    /// Grid point (i, j) at `j · (GRID + 1) + i`, unit, in the triangle's frame.
    corners: Vec<Vec3>,
    cells: Vec<Quad>,
    blocks: Vec<Quad>,
}

/// The grid's planes and what each removes. A grid line (u + v or v − u constant) is a great
/// circle within each quadrant of the octahedral map, where both are linear in (x, y, z), so
/// each of its runs of unit edges within one quadrant is one plane: 90 for the 34 lines, of which
/// every cell's and block's edges are made. The quadrants' bounds are the diagonals i = j and
/// i + j = GRID of the grid's points, which meet a block's side only at its ends (multiples of
/// BLOCK), so a block's side lies on one plane with the four cells' edges along it: a cell meets
/// W's edge tests iff its block's sides and its own edges inside the block pass.
fn grid() -> &'static Grid {
    static GRID_PLANES: OnceLock<Grid> = OnceLock::new();
    GRID_PLANES.get_or_init(|| {
        let corner = |i: u32, j: u32| grid_direction(i, j).normalize();
        type Edge = ((u32, u32), (u32, u32));
        // Each line's unit edges in order along it, and whether it bounds blocks: horizontal
        // (i, j)–(i + 1, j), then vertical (i, j)–(i, j + 1).
        let lines = (0..=GRID)
            .map(|j| ((0..GRID).map(|i| ((i, j), (i + 1, j))).collect::<Vec<Edge>>(), j % BLOCK == 0))
            .chain((0..=GRID).map(|i| ((0..GRID).map(|j| ((i, j), (i, j + 1))).collect(), i % BLOCK == 0)));
        let mut planes = [Vec3::ZERO; PLANES];
        let (mut on_blocks, mut inside) = (0, 4 * BLOCK_LANES);
        let mut plane_of = std::collections::HashMap::new();
        for (line, bounds_blocks) in lines {
            let normal = |&(a, b): &Edge| corner(a.0, a.1).cross(corner(b.0, b.1)).normalize();
            let mut run = 0;
            while run < line.len() {
                // The run: the edges after `run` on the first one's great circle (a bend is
                // ~0.5 rad; rounding, 1e-7).
                let first = normal(&line[run]);
                let mut end = run + 1;
                while end < line.len() && (normal(&line[end]) - first).length() < 1e-4 {
                    end += 1;
                }
                let count = if bounds_blocks { &mut on_blocks } else { &mut inside };
                // The plane through the run's first point and its middle one (its ends may be
                // opposite: the lines through the zenith): a long base, little rounding.
                let (a, b) = (line[run].0, line[(run + end - 1) / 2].1);
                planes[*count] = corner(a.0, a.1).cross(corner(b.0, b.1)).normalize();
                for edge in &line[run..end] {
                    plane_of.insert(*edge, *count);
                }
                *count += 1;
                run = end;
            }
        }
        assert!(on_blocks <= 4 * BLOCK_LANES && inside <= PLANES, "{on_blocks}, {inside} grid planes");
        // A quad from (i, j) spanning `w` cells: its four corners, and its four sides' planes
        // with the side of each its inside is on.
        let quad_at = |i: u32, j: u32, w: u32| {
            let at = [(i, j), (i + w, j), (i + w, j + w), (i, j + w)];
            let centre: Vec3 = at.iter().map(|&(a, b)| corner(a, b)).sum();
            let sides: [Edge; 4] = [((i, j), (i + 1, j)), ((i, j + w), (i + 1, j + w)), ((i, j), (i, j + 1)), ((i + w, j), (i + w, j + 1))];
            let sides = sides.map(|e| {
                let p = plane_of[&e];
                (p, usize::from(planes[p].dot(centre) < 0.0))
            });
            (Quad { corners: at.map(|(a, b)| (b * (GRID + 1) + a) as u16) }, sides)
        };
        let mut block_removes = Box::new([[[0u16; 16]; 2]; LANES]);
        let mut cell_removes = Box::new([[[[0u32; WORDS]; 16]; 2]; LANES]);
        let mut inside_lanes = [0; BLOCK_COUNT];
        // Every subset of a lane that holds plane p, for p's bit k in it
        let subsets = |p: usize| (0..16usize).filter(move |s| s >> (p % 4) & 1 != 0);
        let blocks = (0..BLOCKS * BLOCKS)
            .map(|b| {
                let (quad, sides) = quad_at(b % BLOCKS * BLOCK, b / BLOCKS * BLOCK, BLOCK);
                for (p, inside) in sides {
                    assert!(p < 4 * BLOCK_LANES);
                    for s in subsets(p) {
                        block_removes[p / 4][inside][s] |= 1 << b;
                    }
                }
                quad
            })
            .collect();
        let cells = (0..GRID * GRID)
            .map(|c| {
                let (quad, sides) = quad_at(c % GRID, c / GRID, 1);
                let block = (c / GRID / BLOCK * BLOCKS + c % GRID / BLOCK) as usize;
                for (p, inside) in sides.into_iter().filter(|&(p, _)| p >= 4 * BLOCK_LANES) {
                    inside_lanes[block] |= 1 << (p / 4);
                    for s in subsets(p) {
                        cell_removes[p / 4][inside][s][c as usize / 32] |= 1 << (c % 32);
                    }
                }
                quad
            })
            .collect();
        let corners = (0..(GRID + 1) * (GRID + 1))
            .map(|k| corner(k % (GRID + 1), k / (GRID + 1)))
            .collect();
        Grid {
            planes,
            block_removes,
            cell_removes,
            inside_lanes,
            corners,
            cells,
            blocks,
        }
    })
}

/// The grid's planes in one triangle's frame, four to a lane (x, y and z of their normals, and
/// those made absolute for a box's support), and each one's range over T'. Per thread, refilled
/// per triangle side.
#[derive(Default)]
struct Planes {
    n: [[Vec4; 3]; LANES],
    abs_n: [[Vec4; 3]; LANES],
    t_lo: [Vec4; LANES],
    t_hi: [Vec4; LANES],
}

impl Planes {
    fn fill(&mut self, frame: (Vec3, Vec3, Vec3), lifted: &[Vec3; 3]) {
        let (x, y, z) = frame;
        for (k, e) in grid().planes.iter().enumerate() {
            let n = x * e.x + y * e.y + z * e.z;
            let d = lifted.map(|p| n.dot(p));
            let (lane, i) = (k / 4, k % 4);
            for a in 0..3 {
                self.n[lane][a][i] = n[a];
                self.abs_n[lane][a][i] = n[a].abs();
            }
            self.t_lo[lane][i] = d[0].min(d[1]).min(d[2]);
            self.t_hi[lane][i] = d[0].max(d[1]).max(d[2]);
        }
    }

    /// For one lane, which of its planes have W wholly outside each side (bit k: plane 4 ·
    /// lane + k), given W's range along them (`range(lane)`: the min and max over the target of
    /// n · q): W lies outside the inside n · w ≥ 0 when max over W of n · w + margin < 0, that
    /// is max over Q of n · q − min over T' of n · o + margin < 0; likewise for n · w ≤ 0.
    #[inline]
    fn outside(&self, lane: usize, margin: Vec4, range: &impl Fn(usize) -> (Vec4, Vec4)) -> [usize; 2] {
        let (q_lo, q_hi) = range(lane);
        // Written as the tests that keep a cell, so that a NaN removes it
        let up = (q_hi - self.t_lo[lane] + margin).cmpge(Vec4::ZERO).bitmask();
        let down = (q_lo - self.t_hi[lane] - margin).cmple(Vec4::ZERO).bitmask();
        [(!up & 0xF) as usize, (!down & 0xF) as usize]
    }

    /// The cells of `candidates` that W's edge tests keep: those in blocks whose sides no plane
    /// separates from W and (`fine`) whose own edges inside the block none does either. The
    /// five block-side lanes are always computed; of the inside lanes, only the surviving
    /// blocks' (limiting the block-side lanes to the candidate blocks' cost what it saved).
    #[inline]
    fn kept(&self, candidates: &Mask, margin: f32, fine: bool, range: impl Fn(usize) -> (Vec4, Vec4)) -> Mask {
        let g = grid();
        let m = Vec4::splat(margin);
        let mut blocks = candidate_blocks(candidates);
        if blocks == 0 {
            return [0; WORDS];
        }
        for lane in 0..BLOCK_LANES {
            let [up, down] = self.outside(lane, m, &range);
            blocks &= !(g.block_removes[lane][0][up] | g.block_removes[lane][1][down]);
        }
        let mut lanes = 0;
        let mut kept = [0u32; WORDS];
        let mut left = blocks;
        while left != 0 {
            let b = left.trailing_zeros();
            left &= left - 1;
            let (first, bits) = block_words(b);
            kept[first] |= candidates[first] & bits;
            kept[first + 1] |= candidates[first + 1] & bits;
            lanes |= g.inside_lanes[b as usize];
        }
        if !fine {
            return kept;
        }
        while lanes != 0 {
            let lane = lanes.trailing_zeros() as usize;
            lanes &= lanes - 1;
            let [up, down] = self.outside(lane, m, &range);
            let (a, b) = (&g.cell_removes[lane][0][up], &g.cell_removes[lane][1][down]);
            for w in 0..WORDS {
                kept[w] &= !(a[w] | b[w]);
            }
        }
        kept
    }
}

/// The blocks (bit b: block b) that hold a cell of `mask`.
#[inline]
fn candidate_blocks(mask: &Mask) -> u16 {
    let mut blocks = 0u16;
    for bj in 0..BLOCKS as usize {
        // The block row's four grid rows folded onto one: bit i for column i
        let rows = mask[2 * bj] | mask[2 * bj + 1];
        let mut row = (rows | rows >> 16) & 0xFFFF;
        // Bit 4i set iff nibble i is non-zero; then those four bits side by side
        row |= row >> 1;
        row |= row >> 2;
        row &= 0x1111;
        blocks |= (((row | row >> 3 | row >> 6 | row >> 9) & 0xF) as u16) << (BLOCKS * bj as u32);
    }
    blocks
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
    planes: &mut Planes,
) -> Mask {
    let Some((x, y, z)) = triangle_frame(mesh, t, side) else {
        return [u32::MAX; WORDS];
    };
    let lifted = mesh.triangles()[t].map(|i| mesh.positions()[i as usize] + offset * z);
    planes.fill((x, y, z), &lifted);
    let centre = (lifted[0] + lifted[1] + lifted[2]) / 3.0;
    let radius = lifted
        .iter()
        .map(|p| (*p - centre).length())
        .fold(0.0, f32::max);
    let mut v = Visitor {
        mesh,
        source: t as u32,
        frame: (x, y, z),
        distance_axes: distance_axes((x, y, z), &lifted),
        lifted,
        z,
        floor: z.dot(lifted[0]) - 0.5 * offset,
        centre,
        radius,
        abs_margin,
        planes,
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
    distance_axes: [Vec3; 7],
    /// The side's normal, and the height below which nothing can be hit.
    z: Vec3,
    floor: f32,
    /// Bounding sphere of T'.
    centre: Vec3,
    radius: f32,
    abs_margin: f32,
    planes: &'a Planes,
    result: Mask,
    q: Vec<Vec3>,
    /// Triangles this side may still test before it gives up (and is all traced).
    budget: u32,
    /// Whether triangles are only counted against the budget, not tested.
    counting: bool,
}

impl Visitor<'_> {
    /// The cells of `candidates` that W may meet: those no edge plane of theirs or their
    /// block's separates from W (`range`, four planes at a time: [`Planes::kept`]; `fine`
    /// false, their block's alone), nor one of `hull`'s planes (n, m: W's directions have n · ŵ
    /// ≤ m; a quad whose corners all have n · ĉ > m is disjoint from it). The edge planes go
    /// first: most tests end there, and `hull` (a few thousand instructions) is computed only
    /// when some cell survives them.
    fn cells_met(
        &self,
        candidates: &Mask,
        margin: f32,
        range: impl Fn(usize) -> (Vec4, Vec4),
        hull: impl FnOnce() -> HullPlanes,
        fine: bool,
    ) -> Mask {
        let g = grid();
        let by_edges = self.planes.kept(candidates, margin, fine, range);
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
    /// onto a plane all of W lies in front of (the distance axis that bounds |w| best): a plane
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
        let soa = Soa::new(&w, n);
        let w = &w[..n];
        // Every w of W is at least `low` long (a lower bound on the distance from T' to Q): the
        // bound that turns the tolerance (a distance) into an angle. The axes it may be found
        // along (`distance_axes`): any axis's gap min over W of a · w is a lower bound on the
        // distance from 0 to W, that is from T' to Q.
        let (mut low, mut axis) = (f32::NEG_INFINITY, Vec3::Z);
        for a in self.distance_axes {
            let gap = soa.min_along(a);
            if gap > low {
                (low, axis) = (gap, a);
            }
        }
        let reach = soa.longest();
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
        let hull = convex_hull_2d(&order[..n]);
        let mut planes = HullPlanes::new();
        for k in 0..hull.len() {
            let (a, b) = (w[hull[k] as usize], w[hull[(k + 1) % hull.len()] as usize]);
            let c = a.cross(b);
            let len = c.length();
            if !(len > 1e-12 * a.length() * b.length()) {
                continue;
            }
            let c = c / len;
            if soa.max_along(c) <= 1e-6 * reach {
                planes.push((c, bound));
            } else if soa.min_along(c) >= -1e-6 * reach {
                planes.push((-c, bound));
            }
        }
        planes
    }

    fn margin(&self, reach: f32) -> f32 {
        ANGLE_MARGIN * (reach + self.radius) + self.abs_margin
    }
}

/// The unit axes along which `hull_planes` bounds |w| over W from below, in T's frame: up, T's
/// in-plane edge normals (outward), and halfway between each and up, which catch a neighbour
/// across an edge at any slope.
fn distance_axes(frame: (Vec3, Vec3, Vec3), lifted: &[Vec3; 3]) -> [Vec3; 7] {
    let (x, y, _) = frame;
    let local = |v: Vec3| Vec3::new(v.dot(x), v.dot(y), 0.0);
    let mut axes = [Vec3::Z; 7];
    for i in 0..3 {
        let e = local(lifted[(i + 1) % 3] - lifted[i]);
        let inner = local(lifted[(i + 2) % 3] - lifted[i]);
        let mut n = Vec3::new(e.y, -e.x, 0.0).normalize_or_zero();
        if n.dot(inner) > 0.0 {
            n = -n;
        }
        axes[1 + 2 * i] = n;
        axes[2 + 2 * i] = (n + Vec3::Z).normalize();
    }
    axes
}

/// W's vertices (up to 12) as three lanes of four per coordinate, the spare lanes repeating
/// the first vertex (which changes no minimum or maximum): the hull's dot products four at a
/// time, each in the order `Vec3::dot` takes, so with its bits.
struct Soa {
    x: [Vec4; 3],
    y: [Vec4; 3],
    z: [Vec4; 3],
}

impl Soa {
    /// From the first `n` of `w`.
    fn new(w: &[Vec3; 12], n: usize) -> Soa {
        let mut s = Soa { x: [Vec4::ZERO; 3], y: [Vec4::ZERO; 3], z: [Vec4::ZERO; 3] };
        for k in 0..12 {
            let v = if k < n { w[k] } else { w[0] };
            (s.x[k / 4][k % 4], s.y[k / 4][k % 4], s.z[k / 4][k % 4]) = (v.x, v.y, v.z);
        }
        s
    }

    #[inline]
    fn along(&self, a: Vec3) -> [Vec4; 3] {
        [0, 1, 2].map(|l| self.x[l] * a.x + self.y[l] * a.y + self.z[l] * a.z)
    }

    /// min over W of a · w.
    #[inline]
    fn min_along(&self, a: Vec3) -> f32 {
        let d = self.along(a);
        d[0].min(d[1]).min(d[2]).min_element()
    }

    /// max over W of a · w.
    #[inline]
    fn max_along(&self, a: Vec3) -> f32 {
        let d = self.along(a);
        d[0].max(d[1]).max(d[2]).max_element()
    }

    /// max over W of |w| (the square root of the largest square: the same, as a square root
    /// rounds monotonically).
    #[inline]
    fn longest(&self) -> f32 {
        let d = [0, 1, 2].map(|l| self.x[l] * self.x[l] + self.y[l] * self.y[l] + self.z[l] * self.z[l]);
        d[0].max(d[1]).max(d[2]).max_element().sqrt()
    }
}

/// At most 12 points (W's vertices: 4 of the clipped target by 3 of T'), so each chain keeps at
/// most 11 after its last pop, and the hull and its planes number at most 22.
const HULL: usize = 22;
/// The planes of W's spherical hull, each with its bound ([`Visitor::hull_planes`]).
type HullPlanes = ArrayVec<(Vec3, f32), HULL>;

/// The convex hull of a few 2-D points (x, y, id), counter-clockwise, as ids (Andrew's
/// monotone chain; collinear points dropped). A dozen points: not worth a crate.
fn convex_hull_2d(p: &[(f32, f32, u8)]) -> ArrayVec<u8, HULL> {
    // By x, then y, as `f32::total_cmp` orders them (its integer key: the sign bit flipped for
    // positives, all bits for negatives), ties in input order: an insertion sort of a dozen
    // points, stable as the chain's tie order needs.
    let key = |f: f32| {
        let b = f.to_bits();
        u64::from(if b >> 31 == 0 { b | 1 << 31 } else { !b })
    };
    let mut order = [(0u64, 0u8); 12];
    for (i, q) in p.iter().enumerate() {
        let at = (key(q.0) << 32 | key(q.1), i as u8);
        let mut j = i;
        while j > 0 && at.0 < order[j - 1].0 {
            order[j] = order[j - 1];
            j -= 1;
        }
        order[j] = at;
    }
    let order = &order[..p.len()];
    let cross = |o: usize, a: usize, b: usize| {
        let (o, a, b) = (p[o], p[a], p[b]);
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull = ArrayVec::new();
    for lower in [true, false] {
        let (mut c, mut len) = ([0usize; 12], 0);
        for k in 0..order.len() {
            let q = order[if lower { k } else { order.len() - 1 - k }].1 as usize;
            while len >= 2 && cross(c[len - 2], c[len - 1], q) <= 0.0 {
                len -= 1;
            }
            c[len] = q;
            len += 1;
        }
        for &i in &c[..len.saturating_sub(1)] {
            hull.push(p[i].2);
        }
    }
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
        // Per plane, n · c ± the support of the box's half extents along n
        let range = |lane: usize| {
            let ([nx, ny, nz], [ax, ay, az]) = (self.planes.n[lane], self.planes.abs_n[lane]);
            let m = nx * c.x + ny * c.y + nz * c.z;
            let r = ax * h.x + ay * h.y + az * h.z;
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
        let met = self.cells_met(
            &candidates,
            margin,
            |lane| {
                let [nx, ny, nz] = self.planes.n[lane];
                let dot = |v: Vec3| nx * v.x + ny * v.y + nz * v.z;
                q[1..].iter().fold((dot(q[0]), dot(q[0])), |(lo, hi), v| {
                    let d = dot(*v);
                    (lo.min(d), hi.max(d))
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

    /// The planes hold every unit edge of the grid; a plane removes a cell only where the cell
    /// lies wholly on the side it removes it for, and each cell is removed by its block's sides
    /// and its own edges.
    #[test]
    fn each_grid_plane_holds_its_edges_and_removes_only_cells_on_its_side() {
        let g = grid();
        assert_eq!(g.planes.iter().filter(|p| **p != Vec3::ZERO).count(), 90);
        for p in &g.planes {
            assert!(*p == Vec3::ZERO || (p.length() - 1.0).abs() < 1e-6, "{p}");
        }
        let on_a_plane = |a: Vec3, b: Vec3| g.planes.iter().any(|p| p.dot(a).abs() < 1e-6 && p.dot(b).abs() < 1e-6);
        for j in 0..=GRID {
            for i in 0..GRID {
                let c = |i, j| g.corners[(j * (GRID + 1) + i) as usize];
                assert!(on_a_plane(c(i, j), c(i + 1, j)) && on_a_plane(c(j, i), c(j, i + 1)), "edges at {i}, {j}");
            }
        }
        // Who removes a cell: a plane of its block's sides (for the block) or of its own edges
        // inside the block; it must lie wholly on the side it is removed for.
        let mut removed = [0; (GRID * GRID) as usize];
        for p in 0..PLANES {
            for side in 0..2 {
                let (lane, subset) = (p / 4, 1 << (p % 4));
                let by_block = |c: u32| g.block_removes[lane][side][subset] >> (c / GRID / BLOCK * BLOCKS + c % GRID / BLOCK) & 1 != 0;
                let by_edge = |c: u32| g.cell_removes[lane][side][subset][c as usize / 32] >> (c % 32) & 1 != 0;
                for c in (0..GRID * GRID).filter(|&c| by_block(c) || by_edge(c)) {
                    assert!(p < 4 * BLOCK_LANES || !by_block(c), "an inside plane removes blocks");
                    removed[c as usize] += 1;
                    for &k in &g.cells[c as usize].corners {
                        let d = g.planes[p].dot(g.corners[k as usize]);
                        assert!(if side == 0 { d >= -1e-6 } else { d <= 1e-6 }, "plane {p} removes cell {c} for side {side}: corner {k} at {d}");
                    }
                }
            }
        }
        // Each cell: by its block's four sides, and by each of its edges inside the block
        for c in 0..GRID * GRID {
            let (i, j) = (c % GRID, c / GRID);
            let on_block_lines = [i, i + 1, j, j + 1].iter().filter(|&&l| l % BLOCK == 0).count();
            assert_eq!(removed[c as usize], 4 + 4 - on_block_lines, "cell {c}");
        }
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
