//! `table-pixel`'s shortcuts past the lookup (SPEC steps 4–6): most of a pixel's corner
//! lookups fall in a sample cell whose four corners are all k = 1, where the lookup is the
//! k = 1 group alone (weight 1, the pixel's own reflection) and needs neither the corners'
//! samples nor the grouping. `K1Shortcuts` says so, from the cheapest test to the dearest:
//! a cone per vertex (two dot products, no local frame), a bitmap per vertex over a
//! hemi-octahedral map of its frame (one division), and the cell itself
//! ([`SampleLayout::cell_coords`], square roots and polynomials) with its bit. Each test only
//! ever says "surely k = 1" where the cell `cell_coords` finds has four k = 1 corners (tested);
//! where it cannot tell, the next one runs. Measured in docs/figures.md ("`table-pixel` on the
//! CPU, 2026-12-22").

use super::Table;
use crate::dirs::{CellCoords, SampleLayout};
use crate::frame::Frame;
use glam::Vec3;
use rayon::prelude::*;

/// The three tests for every vertex of a table.
#[derive(Clone, Debug, Default)]
pub(crate) struct K1Shortcuts {
    cells: K1Cells,
    cones: Vec<K1Cone>,
    texels: K1Texels,
}

impl K1Shortcuts {
    pub(crate) fn new(table: &Table, frames: &[Frame]) -> K1Shortcuts {
        let cells = K1Cells::new(table);
        let cones = k1_cones(table, frames, &cells);
        let texels = K1Texels::new(table, cells.words_per_vertex, &cells.bits);
        K1Shortcuts { cells, cones, texels }
    }

    /// Whether world direction `wo_world` (unit) surely falls in an all-k = 1 cell of vertex
    /// `v`, by its cone (a vertex that never self-reflects: always).
    #[inline]
    pub(crate) fn by_cone(&self, v: usize, wo_world: Vec3) -> bool {
        self.cones[v].surely_k1(wo_world)
    }

    /// As [`K1Shortcuts::by_cone`], by the texel of `wo_local` (in v's frame) in v's bitmap.
    #[inline]
    pub(crate) fn by_texel(&self, v: usize, wo_local: Vec3) -> bool {
        self.texels.surely_k1(v, wo_local)
    }

    /// Whether `cell` of vertex `v` has four k = 1 corners.
    #[inline]
    pub(crate) fn in_cell(&self, v: usize, cell: &CellCoords) -> bool {
        self.cells.all_k1(v, cell)
    }
}

/// Which sample cells of each vertex have four k = 1 corners (first measured in docs/figures.md,
/// "table-pixel on the CPU", 2026-12-18: 1.20 → 1.13 × envmap in the default view).
#[derive(Clone, Debug, Default)]
struct K1Cells {
    azimuths: usize,
    words_per_vertex: usize,
    /// Bit `j · azimuths + a` of vertex v's words: cell (upper ring j − 1, azimuth a) has four
    /// k = 1 corners. Zero words for vertices that never self-reflect (never asked) and for the
    /// single-ring layout.
    bits: Vec<u64>,
}

impl K1Cells {
    fn new(table: &Table) -> K1Cells {
        let SampleLayout::LatLong { azimuths, .. } = table.header.params.layout;
        let (words_per_vertex, bits) = k1_cell_bits(table);
        K1Cells { azimuths: azimuths as usize, words_per_vertex, bits }
    }

    /// Whether `cell` of vertex `v` has four k = 1 corners.
    #[inline]
    fn all_k1(&self, v: usize, cell: &CellCoords) -> bool {
        let c = (cell.r0 + 1) as usize * self.azimuths + cell.a0 as usize;
        self.bits[v * self.words_per_vertex + c / 64] >> (c % 64) & 1 != 0
    }
}

/// A cone of world directions, `axis` (unit) and the cosine of its half-angle, that holds
/// every view direction above the vertex's tangent plane (normal `n`) whose sample cell has a
/// k ≠ 1 corner: outside it, `table-pixel` needs no cell at all (on the reference close-ups a
/// third to two thirds of the corners' lookups end here). Below the tangent plane a view
/// direction's cell is that of its projection on the horizon, which the cone does not bound.
#[derive(Clone, Copy, Debug)]
struct K1Cone {
    axis: Vec3,
    cos_half: f32,
    n: Vec3,
}

impl K1Cone {
    /// Whether `wo_world` (unit) surely falls in a cell whose corners are all k = 1.
    #[inline]
    fn surely_k1(&self, wo_world: Vec3) -> bool {
        wo_world.dot(self.axis) < self.cos_half && wo_world.dot(self.n) >= 0.0
    }
}

/// Each vertex's [`K1Cone`]: around the caps that bound its cells with a k ≠ 1 corner. A cell's
/// cap is centred on its middle direction, its radius the farthest of 9 points along each edge
/// plus half the longest step between them (a point between two of them is that close to one);
/// the cone's axis is the mean of the centres, its half-angle the farthest cap's edge from it
/// plus 1e-3 rad (the lookup's angles are within 5e-7 rad, the cone's cosine rounded down). A
/// vertex that never self-reflects gets a cone that holds nothing; one whose caps spread over
/// half the sphere, one that holds everything.
fn k1_cones(table: &Table, frames: &[Frame], cells: &K1Cells) -> Vec<K1Cone> {
    const MAX_CONE_CELLS: u32 = 64 * 64;
    use glam::DVec3;
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    const EDGE_POINTS: usize = 9;
    let SampleLayout::LatLong { azimuths, rings } = table.header.params.layout;
    let (d_theta, d_phi) = (FRAC_PI_2 / rings as f64, TAU / azimuths as f64);
    let local = |theta: f64, phi: f64| DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
    // Cell (upper ring j − 1, azimuth a) spans θ in [j Δθ, (j + 1) Δθ] and φ in [a Δφ, (a + 1) Δφ]
    // (K1Cells' numbering); its centre and radius in the vertex's frame
    let cap = |j: u32, a: u32| -> (DVec3, f64) {
        let (t0, p0) = (j as f64 * d_theta, a as f64 * d_phi);
        let centre = local(t0 + 0.5 * d_theta, p0 + 0.5 * d_phi);
        let steps = (EDGE_POINTS - 1) as f64;
        let mut far = 0.0f64;
        for i in 0..EDGE_POINTS {
            let f = i as f64 / steps;
            for q in [local(t0 + f * d_theta, p0), local(t0 + f * d_theta, p0 + d_phi), local(t0, p0 + f * d_phi), local(t0 + d_theta, p0 + f * d_phi)] {
                far = far.max(q.dot(centre).clamp(-1.0, 1.0).acos());
            }
        }
        let step = (d_theta / steps).max(d_phi / steps * (t0 + d_theta).min(FRAC_PI_2).sin());
        (centre, far + 0.5 * step)
    };
    // Past 64 × 64 cells (the finest preset is 32 × 32) the caps and the walk over a vertex's
    // cells would cost more than they save: the cones then hold everything
    let coned = rings >= 2 && rings * azimuths <= MAX_CONE_CELLS;
    let caps: Vec<(DVec3, f64)> = if coned { (0..rings * azimuths).map(|c| cap(c / azimuths, c % azimuths)).collect() } else { vec![] };
    let holds = |everything: bool| K1Cone { axis: Vec3::Z, cos_half: if everything { -2.0 } else { 2.0 }, n: Vec3::ZERO };
    (0..table.vertex_count())
        .into_par_iter()
        .map(|v| {
            if !table.may_self_reflect(v) {
                return holds(false);
            }
            if !coned {
                return holds(true);
            }
            // In the vertex's frame (a rotation, to round-off far inside the margin), then the
            // axis to the world
            let mine = || caps.iter().enumerate().filter(|&(c, _)| cells.bits[v * cells.words_per_vertex + c / 64] >> (c % 64) & 1 == 0).map(|(_, cap)| cap);
            let axis = mine().fold(DVec3::ZERO, |sum, (c, _)| sum + *c).normalize_or_zero();
            // (the polynomial acos: its 5e-7 rad are far inside the margin)
            let half = mine().map(|(c, r)| f64::from(crate::scalar::acos(c.dot(axis).clamp(-1.0, 1.0) as f32)) + r).fold(0.0, f64::max) + 1e-3;
            if axis == DVec3::ZERO || half >= PI {
                return holds(true);
            }
            let f = &frames[v];
            let axis = (f.t.as_dvec3() * axis.x + f.b.as_dvec3() * axis.y + f.n.as_dvec3() * axis.z).normalize();
            K1Cone { axis: axis.as_vec3(), cos_half: (half.cos() - 1e-6) as f32, n: f.n }
        })
        .collect()
}

/// Per vertex, one bit per sample cell (bit `j · azimuths + a`: the cell below ring j − 1 (−1:
/// the zenith) at azimuth a, as `SampleLayout::cell` forms it): whether the cell's four corner
/// samples all have k = 1, so that a lookup in it is the k = 1 group alone. Returns the u64
/// words per vertex and the words, zero for vertices without self-reflection and for the
/// single-ring layout (which has no such cells). The CPU's `table-pixel` shortcut reads them,
/// and the GPU's lookup (table_lookup.wgsl), which skips the cell's table fetches.
pub fn k1_cell_bits(table: &Table) -> (usize, Vec<u64>) {
    let SampleLayout::LatLong { azimuths, rings } = table.header.params.layout;
    let words_per_vertex = ((rings * azimuths) as usize).div_ceil(64);
    let mut bits = vec![0u64; words_per_vertex * table.vertex_count()];
    if rings < 2 {
        return (words_per_vertex, bits);
    }
    // Sample index of ring r (−1: the zenith), azimuth a, as SampleLayout::cell numbers them
    let index = |r: i32, a: u32| if r < 0 { 0 } else { 1 + r as u32 * azimuths + a % azimuths } as usize;
    bits.par_chunks_mut(words_per_vertex).enumerate().for_each(|(v, words)| {
        if !table.may_self_reflect(v) {
            return;
        }
        let k = table.k_of(v);
        for j in 0..rings {
            for a in 0..azimuths {
                let r = j as i32 - 1;
                if [index(r, a), index(r, a + 1), index(r + 1, a), index(r + 1, a + 1)].iter().all(|&s| k[s] == 1) {
                    let c = (j * azimuths + a) as usize;
                    words[c / 64] |= 1 << (c % 64);
                }
            }
        }
    });
    (words_per_vertex, bits)
}

/// Per vertex, the bits of its hemi-octahedral texel map (`K1Texels`), from the table's cell
/// bits (`cell_bits`, as [`k1_cell_bits`] returns them): the words per vertex (⌈256 / 64⌉) and
/// the words, zero for a vertex that never self-reflects and for a layout without a map. Texel
/// t of local direction w is row ⌊8 (w.x + w.y) / s⌋ + 8, column ⌊8 (w.x − w.y) / s⌋ + 8, each
/// clamped to 0–15, with s = |w.x| + |w.y| + max(w.z, 0). The GPU's lookup
/// (table_lookup.wgsl) reads them after the cell bits.
pub fn k1_texel_bits(table: &Table, cell_bits: &[u64]) -> (usize, Vec<u64>) {
    let SampleLayout::LatLong { azimuths, rings } = table.header.params.layout;
    let cell_words = ((rings * azimuths) as usize).div_ceil(64);
    let texels = K1Texels::new(table, cell_words, cell_bits);
    let words = K1Texels::SIDE * K1Texels::SIDE / 64;
    if texels.side == 0 {
        return (words, vec![0; words * table.vertex_count()]);
    }
    (words, texels.bits)
}

/// Per vertex, one bit per texel of an N × N hemi-octahedral map of its frame (a local
/// direction w goes to (w.x, w.y) / (|w.x| + |w.y| + max(w.z, 0)), the diamond turned into the
/// unit square), set where every cell a direction in the texel can fall in has four k = 1 corners. Finding a
/// texel takes one division where finding a cell takes two square roots, a division and two
/// polynomials. Which cells a texel can meet is the same for every vertex (both maps are in the
/// vertex's frame), so it is found once: the cells of a grid of points over the texel grown by
/// 1e-4 (against round-off in the pixel's texel), each with its 8 neighbours (a cell meeting the
/// texel lies within one grid step of a point, and a step is shorter than any cell from ring 2
/// down, checked), and near the zenith, where cells narrow to a point, all the cells of rings
/// −1 to 2. A layout too fine for the grid gets no map (every texel clear).
#[derive(Clone, Debug, Default)]
struct K1Texels {
    side: usize,
    words_per_vertex: usize,
    bits: Vec<u64>,
}

impl K1Texels {
    /// Texels a side: 16 × 16, 32 bytes a vertex, as many as the cell bits. Measured on the
    /// spout close-up against 1.25 × envmap: 32 × 32, 1.30 ×; the cone and the texel bits of a
    /// vertex in one 64-byte record, 1.32 × (the cones, read for every corner, no longer share
    /// cache lines with their neighbours').
    const SIDE: usize = 16;

    fn new(table: &Table, cw: usize, cell_bits: &[u64]) -> K1Texels {
        let Some(meets) = texel_cells(table.header.params.layout, Self::SIDE) else {
            return K1Texels::default();
        };
        let texels = Self::SIDE * Self::SIDE;
        let words_per_vertex = texels.div_ceil(64);
        let mut bits = vec![0u64; words_per_vertex * table.vertex_count()];
        bits.par_chunks_mut(words_per_vertex).enumerate().for_each(|(v, words)| {
            if !table.may_self_reflect(v) {
                return;
            }
            let all_k1 = &cell_bits[v * cw..(v + 1) * cw];
            for (t, met) in meets.chunks(cw).enumerate() {
                if met.iter().zip(all_k1).all(|(m, k1)| m & !k1 == 0) {
                    words[t / 64] |= 1 << (t % 64);
                }
            }
        });
        K1Texels { side: Self::SIDE, words_per_vertex, bits }
    }

    #[inline]
    fn surely_k1(&self, v: usize, w: Vec3) -> bool {
        if self.side == 0 {
            return false;
        }
        let Some(t) = texel(w, self.side) else { return false };
        self.bits[v * self.words_per_vertex + t / 64] >> (t % 64) & 1 != 0
    }
}

/// The texel (row-major, `side` a side) of local direction `w` in the hemi-octahedral map, or
/// `None` for the zero vector and non-finite ones. Below the horizon w goes where its
/// projection on the horizon goes, as in [`SampleLayout::cell_coords`].
#[inline]
fn texel(w: Vec3, side: usize) -> Option<usize> {
    let sum = w.x.abs() + w.y.abs() + w.z.max(0.0);
    if !(sum > 0.0 && sum.is_finite()) {
        return None;
    }
    let scale = 0.5 * side as f32 / sum;
    let half = 0.5 * side as f32;
    // Float to integer saturates: a hair below 0 is texel 0
    let (a, b) = ((w.x + w.y) * scale + half, (w.x - w.y) * scale + half);
    Some((a as usize).min(side - 1) * side + (b as usize).min(side - 1))
}

/// For each texel of the `side` × `side` map, the cells (as [`K1Cells`] numbers them, in its
/// words) a direction in it can fall in; `None` where the layout's cells are too small for the
/// grid of points (see [`K1Texels`]).
fn texel_cells(layout: SampleLayout, side: usize) -> Option<Vec<u64>> {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let SampleLayout::LatLong { azimuths, rings } = layout;
    let (azimuths, rings) = (azimuths as usize, rings as usize);
    if rings < 4 {
        return None;
    }
    let words = (rings * azimuths).div_ceil(64);
    let grow = 1e-4;
    // The local direction at (a, b) in the unit square
    let at = |a: f64, b: f64| {
        let (mut x, mut y) = (a + b - 1.0, a - b);
        let l1 = x.abs() + y.abs();
        if l1 > 1.0 {
            (x, y) = (x / l1, y / l1);
        }
        glam::DVec3::new(x, y, 1.0 - x.abs() - y.abs()).normalize()
    };
    // The shortest cell edge from ring 2 down (the zenith's cells are handled whole)
    let (d_theta, d_phi) = (FRAC_PI_2 / rings as f64, TAU / azimuths as f64);
    let shortest = d_theta.min(d_phi * (2.0 * d_theta).sin());
    let points = (8..=64).step_by(8).find(|&points| {
        // The longest step between neighbouring points, along either axis of the square, or
        // diagonally, is where the map stretches most: at the square's middle edges
        let step = (1.0 / side as f64 + 2.0 * grow) / points as f64;
        let worst = [(0.5, 0.0), (0.5, 0.5), (0.0, 0.5), (0.25, 0.25)]
            .iter()
            .flat_map(|&(a, b)| [(step, 0.0), (0.0, step), (step, step)].map(|(da, db)| at(a, b).angle_between(at(a + da, b + db))))
            .fold(0.0, f64::max);
        2.0 * worst < shortest
    })?;
    let mut meets = vec![0u64; side * side * words];
    let set = |mask: &mut [u64], j: usize, a: usize| mask[(j * azimuths + a) / 64] |= 1 << ((j * azimuths + a) % 64);
    for t in 0..side * side {
        let (ta, tb) = ((t / side) as f64 / side as f64 - grow, (t % side) as f64 / side as f64 - grow);
        let span = 1.0 / side as f64 + 2.0 * grow;
        let mut found = vec![false; rings * azimuths];
        for i in 0..=points {
            for k in 0..=points {
                let d = at((ta + span * i as f64 / points as f64).clamp(0.0, 1.0), (tb + span * k as f64 / points as f64).clamp(0.0, 1.0));
                let c = layout.cell_coords(d.as_vec3());
                found[(c.r0 + 1) as usize * azimuths + c.a0 as usize] = true;
            }
        }
        let mask = &mut meets[t * words..(t + 1) * words];
        for j in 0..rings {
            for a in 0..azimuths {
                if !found[j * azimuths + a] {
                    continue;
                }
                if j <= 2 {
                    (0..4.min(rings)).for_each(|jj| (0..azimuths).for_each(|aa| set(mask, jj, aa)));
                }
                for jj in j.saturating_sub(1)..=(j + 1).min(rings - 1) {
                    for da in [azimuths - 1, 0, 1] {
                        set(mask, jj, (a + da) % azimuths);
                    }
                }
            }
        }
    }
    Some(meets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glam::Vec3;
    use crate::table::{uniform, BakeParams, TableHeader, ENCODING_DENSE, FORMAT_VERSION, TRAPPED};

    /// A dense table in `layout` with the samples' bounce counts `k` (whole vertices) and every
    /// exit 0.
    fn table_of(layout: SampleLayout, k: Vec<u8>) -> Table {
        let params = BakeParams { layout, ..BakeParams::paper() };
        let vertex_count = (k.len() / layout.count()) as u32;
        let header = TableHeader { version: FORMAT_VERSION, encoding: ENCODING_DENSE, mesh_fingerprint: 0, vertex_count, triangle_count: 0, params, rays_traced: 0 };
        Table { header, exit: vec![0; k.len()], k, masks: None }
    }


    /// A cell's bit is set exactly when its four corners (as `SampleLayout::corners` names
    /// them, zero weights included) are k = 1, for directions all over the hemisphere and below
    /// it, in the paper's layout and a coarse one, on vertices with a few scattered k ≠ 1 samples.
    #[test]
    fn a_cells_bit_is_set_exactly_when_its_four_corners_are_k1() {
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        for layout in [SampleLayout::PAPER, SampleLayout::LatLong { azimuths: 7, rings: 3 }] {
            let (s, vertices) = (layout.count(), 4);
            let mut k = vec![1u8; s * vertices];
            for v in 0..vertices {
                for _ in 0..3 {
                    k[v * s + (next() * s as f32) as usize % s] = if next() < 0.5 { 2 } else { TRAPPED };
                }
            }
            let table = table_of(layout, k);
            let cells = K1Cells::new(&table);
            let (mut set, mut clear) = (0, 0);
            for _ in 0..50_000 {
                let w = Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 1.2 - 0.2);
                let v = (next() * vertices as f32) as usize % vertices;
                let cell = layout.cell_coords(w);
                let corners_k1 = layout.corners(cell).iter().all(|&(i, _)| table.k_of(v)[i as usize] == 1);
                assert_eq!(cells.all_k1(v, &cell), corners_k1, "{layout}, vertex {v}, {w}: {cell:?}");
                if corners_k1 {
                    set += 1;
                } else {
                    clear += 1;
                }
            }
            assert!(set > 1_000 && clear > 1_000, "{layout}: {set} cells set, {clear} clear");
        }
    }

    /// Every view direction a vertex's cone rules out (above its tangent plane) falls in a cell
    /// whose four corners are k = 1, on vertices whose few k ≠ 1 samples lie together (the
    /// cone is narrow) or apart, in the paper's layout and a coarse one; and the cones rule
    /// out a good share of directions, or the shortcut would be worth nothing.
    #[test]
    fn a_direction_outside_a_vertexs_cone_lies_in_an_all_k1_cell() {
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        let unit = |next: &mut dyn FnMut() -> f32| loop {
            let d = Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 2.0 - 1.0);
            if (0.01..=1.0).contains(&d.length_squared()) {
                return d.normalize();
            }
        };
        for layout in [SampleLayout::PAPER, SampleLayout::LatLong { azimuths: 7, rings: 3 }] {
            let (s, vertices) = (layout.count(), 6);
            let mut k = vec![1u8; s * vertices];
            for v in 0..vertices {
                // Vertex 0 never self-reflects; the odd ones have a run of neighbouring samples
                for i in 0..v.min(3) {
                    let at = if v % 2 == 1 { s / 3 + i } else { (next() * s as f32) as usize % s };
                    k[v * s + at] = 2;
                }
            }
            let table = table_of(layout, k);
            let frames: Vec<Frame> = (0..vertices).map(|_| Frame::from_normal(unit(&mut next))).collect();
            let cells = K1Cells::new(&table);
            let cones = k1_cones(&table, &frames, &cells);
            let (mut out, mut above) = (0, 0);
            for _ in 0..100_000 {
                let v = (next() * vertices as f32) as usize % vertices;
                let wo = unit(&mut next);
                if wo.dot(frames[v].n) < 0.0 {
                    continue;
                }
                above += 1;
                if cones[v].surely_k1(wo) {
                    out += 1;
                    let cell = layout.cell_coords(frames[v].to_local(wo));
                    let k1 = layout.corners(cell).iter().all(|&(i, _)| table.k_of(v)[i as usize] == 1);
                    assert!(k1, "{layout}, vertex {v}: {wo} is outside its cone, in cell {cell:?} with a k ≠ 1 corner");
                }
            }
            assert!(out * 4 > above, "{layout}: the cones rule out only {out} of {above} directions");
        }
    }

    /// Every local direction whose texel a vertex's bitmap marks falls in a cell with four
    /// k = 1 corners, all over the hemisphere and below it (grazing directions included), in
    /// the paper's layout and a finer one; most directions in such cells are marked; and a
    /// layout too fine for the grid gets no map.
    #[test]
    fn a_direction_in_a_marked_texel_lies_in_an_all_k1_cell() {
        let mut next = uniform(0x5851_f42d_4c95_7f2d);
        for layout in [SampleLayout::PAPER, SampleLayout::LatLong { azimuths: 24, rings: 12 }] {
            let (s, vertices) = (layout.count(), 5);
            let mut k = vec![1u8; s * vertices];
            for v in 0..vertices {
                // Vertex 0: the zenith alone; the others a few samples, some neighbours
                k[v * s + if v == 0 { 0 } else { (next() * s as f32) as usize % s }] = 2;
                for i in 0..v {
                    k[v * s + (s / 2 + 3 * i) % s] = TRAPPED;
                }
            }
            let table = table_of(layout, k);
            let cells = K1Cells::new(&table);
            let texels = K1Texels::new(&table, cells.words_per_vertex, &cells.bits);
            assert_eq!(texels.side, K1Texels::SIDE, "{layout} gets a map");
            let (mut marked, mut k1) = (0, 0);
            for _ in 0..200_000 {
                let v = (next() * vertices as f32) as usize % vertices;
                // Uniform over the sphere's cube, a tenth of them grazing the horizon
                let z = if next() < 0.1 { (next() - 0.5) * 1e-3 } else { next() * 2.0 - 1.0 };
                let w = Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, z);
                let cell = layout.cell_coords(w);
                let corners_k1 = layout.corners(cell).iter().all(|&(i, _)| table.k_of(v)[i as usize] == 1);
                if texels.surely_k1(v, w) {
                    assert!(corners_k1, "{layout}, vertex {v}: {w} is in a marked texel, in cell {cell:?} with a k ≠ 1 corner");
                    marked += 1;
                }
                k1 += usize::from(corners_k1);
            }
            assert!(marked * 10 > k1 * 6, "{layout}: only {marked} of {k1} directions in all-k = 1 cells are marked");
        }
        assert!(texel_cells(SampleLayout::LatLong { azimuths: 512, rings: 512 }, K1Texels::SIDE).is_none());
    }

    /// The cells a texel is said to meet hold the cell of every direction that lands in it, as
    /// the pixel's own f32 arithmetic finds both (a million directions, a tenth of them grazing
    /// the horizon, a fifth near the zenith). It fails without the 8 neighbours.
    #[test]
    fn a_texels_cells_hold_every_direction_that_lands_in_it() {
        let mut next = uniform(0x2f69_3a8c_11d0_45b7);
        for layout in [SampleLayout::PAPER, SampleLayout::LatLong { azimuths: 24, rings: 12 }] {
            let SampleLayout::LatLong { azimuths, rings } = layout;
            let words = (rings * azimuths).div_ceil(64) as usize;
            let side = K1Texels::SIDE;
            let meets = texel_cells(layout, side).expect("a map");
            for _ in 0..1_000_000 {
                let z = match next() {
                    r if r < 0.1 => (next() - 0.5) * 1e-3,
                    r if r < 0.2 => 1.0 + next() * 50.0,
                    r if r < 0.3 => 1e3 * (1.0 + next() * 10.0),
                    _ => next() * 2.0 - 1.0,
                };
                let w = Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, z);
                let (Some(t), cell) = (texel(w, side), layout.cell_coords(w)) else { continue };
                let c = (cell.r0 + 1) as usize * azimuths as usize + cell.a0 as usize;
                assert!(meets[t * words + c / 64] >> (c % 64) & 1 != 0, "{layout}: {w} lands in texel {t} and cell {cell:?}, which the texel does not list");
            }
        }
    }
}
