//! The render-time lookup (paper 2.2; SPEC steps 4–6): express the view direction in the
//! vertex's frame, take the 4 corners of its sample cell with bilinear weights, fetch their
//! (k, exit direction), and group them by k so directions are only interpolated within one
//! bounce count.

use super::{Table, TableError, TRAPPED};
use crate::dirs::{CellCoords, SampleLayout};
use crate::frame::{reflect, Frame};
use crate::mesh::Mesh;
use glam::Vec3;

/// One group of the lookup: the samples of one bounce count k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Group {
    /// Sum of the bilinear weights of the group's samples: W_g.
    pub weight: f32,
    /// The bounce count k (1..=K), or [`TRAPPED`].
    pub k: u8,
    /// d_g = normalize(Σ w_i d_i), world space. Zero for a trapped group.
    pub dir_world: Vec3,
}

/// The result of one lookup: up to four groups, weights summing to 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lookup {
    groups: [Group; 4],
    len: u8,
}

impl Lookup {
    pub fn groups(&self) -> &[Group] {
        &self.groups[..self.len as usize]
    }

    /// True when any corner sample reflects on the object again (k ≥ 2 or trapped).
    pub fn is_self_reflecting(&self) -> bool {
        self.groups().iter().any(|g| g.k != 1)
    }

    /// Radiance: Σ_g W_g L_env(d_g), trapped groups black.
    #[inline]
    pub fn radiance(&self, env: impl Fn(Vec3) -> Vec3) -> Vec3 {
        self.groups().iter().filter(|g| g.k != TRAPPED).map(|g| g.weight * env(g.dir_world)).sum()
    }

    /// As [`Lookup::radiance`], each group's light also scaled by `later(k)`: the RGB
    /// throughput of the reflections after the first (a metal's; `Vec3::ONE` for the mirror).
    #[inline]
    pub fn radiance_with(&self, env: impl Fn(Vec3) -> Vec3, later: impl Fn(u8) -> Vec3) -> Vec3 {
        self.groups().iter().filter(|g| g.k != TRAPPED).map(|g| g.weight * later(g.k) * env(g.dir_world)).sum()
    }
}

/// A mesh with its table, checked to belong together, and the per-vertex frames the lookup needs.
#[derive(Clone, Debug)]
pub struct BakedMesh {
    pub mesh: Mesh,
    pub table: Table,
    frames: Vec<Frame>,
    /// The exit grid decoded once: index → world direction.
    exit_dirs: Vec<Vec3>,
    /// Per vertex: every sample has k = 1, so any lookup there is exact environment mapping.
    never_self_reflects: Vec<bool>,
    /// Per vertex and sample cell, whether the cell's corners all have k = 1: `table-pixel`'s
    /// shortcut past the full lookup.
    k1_cells: K1Cells,
    /// Per vertex, a cone of world directions outside which every view direction above the
    /// vertex's tangent plane falls in an all-k = 1 cell ([`k1_cones`]).
    k1_cones: Vec<K1Cone>,
}

impl BakedMesh {
    /// Pairs `table` with `mesh`.
    ///
    /// # Errors
    /// [`TableError::MeshMismatch`] when the table was baked from different geometry; `table_path`
    /// names the table in the message.
    pub fn new(mesh: Mesh, table: Table, table_path: &str) -> Result<BakedMesh, TableError> {
        let h = &table.header;
        if h.mesh_fingerprint != mesh.fingerprint() || h.vertex_count as usize != mesh.vertex_count() {
            return Err(TableError::MeshMismatch {
                path: table_path.to_string(),
                mesh: mesh.source().to_string(),
                table: h.mesh_fingerprint,
                mesh_fp: mesh.fingerprint(),
                table_vertices: h.vertex_count,
                mesh_vertices: mesh.vertex_count(),
            });
        }
        let frames: Vec<Frame> = mesh.normals().iter().map(|&n| Frame::from_normal(n)).collect();
        let q = h.params.quantizer;
        let exit_dirs = (0..q.count()).map(|i| q.decode(i)).collect();
        let never_self_reflects: Vec<bool> = (0..table.vertex_count()).map(|v| !table.may_self_reflect(v)).collect();
        let k1_cells = K1Cells::new(&table);
        let k1_cones = k1_cones(&table, &frames, &k1_cells);
        Ok(BakedMesh { mesh, table, frames, exit_dirs, never_self_reflects, k1_cells, k1_cones })
    }

    /// True when every sample of `vertex` has k = 1: its lookups are exact environment mapping.
    pub fn never_self_reflects(&self, vertex: usize) -> bool {
        self.never_self_reflects[vertex]
    }

    pub fn frame(&self, vertex: usize) -> &Frame {
        &self.frames[vertex]
    }

    /// The paper's lookup at `vertex` for world-space `wo` (unit, toward the viewer); k = 1 uses
    /// the exact `reflect(−wo, n)` about the vertex normal.
    pub fn lookup(&self, vertex: usize, wo_world: Vec3) -> Lookup {
        let n = self.frames[vertex].n;
        self.lookup_with_k1(vertex, wo_world, reflect(-wo_world, n))
    }

    /// As [`BakedMesh::lookup`], with the k = 1 direction given by the caller (per-pixel
    /// evaluation uses the pixel's own reflection, SPEC `table-pixel`).
    pub fn lookup_with_k1(&self, vertex: usize, wo_world: Vec3, k1_dir_world: Vec3) -> Lookup {
        self.lookup_weighing(vertex, wo_world, k1_dir_world, |_| Vec3::ZERO).0
    }

    /// As [`BakedMesh::lookup_with_k1`], also summing `value(sample)` (the index into the
    /// table's samples, `v · S + s`) weighted by the bilinear weights, per group: Σ w_i value_i.
    #[inline]
    pub fn lookup_weighing(&self, vertex: usize, wo_world: Vec3, k1_dir_world: Vec3, value: impl Fn(usize) -> Vec3) -> (Lookup, [Vec3; 4]) {
        let cell = self.table.header.params.layout.cell_coords(self.frames[vertex].to_local(wo_world));
        self.lookup_in_cell(vertex, cell, k1_dir_world, value)
    }

    /// As [`BakedMesh::lookup_weighing`], in the cell already found for the view direction.
    #[inline]
    fn lookup_in_cell(&self, vertex: usize, cell: CellCoords, k1_dir_world: Vec3, value: impl Fn(usize) -> Vec3) -> (Lookup, [Vec3; 4]) {
        let row = vertex * self.table.header.params.layout.count();
        let mut sums = [Vec3::ZERO; 4];
        let corners = self.table.header.params.layout.corners(cell);
        let k = self.table.k_of(vertex);
        let exit = self.table.exit_of(vertex);
        // Group the corners by k: d_g = normalize(Σ w_i d_i), W_g = Σ w_i
        let mut groups = [Group { weight: 0.0, k: 0, dir_world: Vec3::ZERO }; 4];
        let mut len = 0usize;
        for (s, w) in corners {
            if w <= 0.0 {
                continue;
            }
            let ks = k[s as usize];
            let d = match ks {
                TRAPPED => Vec3::ZERO,
                1 => k1_dir_world,
                _ => self.exit_dirs[exit[s as usize] as usize],
            };
            match groups[..len].iter().position(|g| g.k == ks) {
                Some(i) => {
                    groups[i].weight += w;
                    groups[i].dir_world += w * d;
                    sums[i] += w * value(row + s as usize);
                }
                None => {
                    groups[len] = Group { weight: w, k: ks, dir_world: w * d };
                    sums[len] = w * value(row + s as usize);
                    len += 1;
                }
            }
        }
        for g in &mut groups[..len] {
            g.dir_world = g.dir_world.normalize_or_zero();
        }
        // k = 1 corners all share one exact direction; a zero sum means opposite exits cancelled:
        // fall back to the exact reflection, the only direction the group can stand for.
        for g in &mut groups[..len] {
            if g.k != TRAPPED && g.dir_world == Vec3::ZERO {
                g.dir_world = k1_dir_world;
            }
        }
        (Lookup { groups, len: len as u8 }, sums)
    }

    /// True when any of `vertex`'s corner samples for `wo_world` has k ≠ 1: self-reflection is
    /// possible there (the flag `hybrid` uses).
    pub fn may_self_reflect(&self, vertex: usize, wo_world: Vec3) -> bool {
        let corners = self.table.header.params.layout.cell(self.frames[vertex].to_local(wo_world));
        let k = self.table.k_of(vertex);
        corners.iter().any(|&(s, w)| w > 0.0 && k[s as usize] != 1)
    }

    /// As [`BakedMesh::may_self_reflect`], checking also the samples up to `dilation` cells
    /// around the view direction's cell: conservative against self-reflection that falls
    /// between samples.
    pub fn may_self_reflect_dilated(&self, vertex: usize, wo_world: Vec3, dilation: u32) -> bool {
        if self.never_self_reflects[vertex] {
            return false;
        }
        let k = self.table.k_of(vertex);
        let mut any = false;
        self.table.header.params.layout.for_each_near(self.frames[vertex].to_local(wo_world), dilation, |s| any |= k[s as usize] != 1);
        any
    }

    /// `table-pixel`'s blend: Σ_v w_v Σ_g W_g L(d_g) over the given (vertex, weight) corners.
    /// Every corner's k = 1 group points along the same exact `k1_dir_world`, so they are
    /// summed first and the environment is read once for all of them: where no corner
    /// self-reflects this costs one lookup, like `envmap`.
    pub fn blend_radiance(&self, corners: &[(usize, f32)], wo_world: Vec3, k1_dir_world: Vec3, env: impl Fn(Vec3) -> Vec3) -> Vec3 {
        self.blend_radiance_with(corners, wo_world, k1_dir_world, env, |_| Vec3::ONE)
    }

    /// As [`BakedMesh::blend_radiance`], the light of each k ≥ 2 group scaled by the bilinear
    /// mean of `later(sample)` over the group's samples (`v · S + s`): per-sample throughputs
    /// of the reflections after the first (docs/metals.md compares the representations).
    pub fn blend_radiance_per_sample(&self, corners: &[(usize, f32)], wo_world: Vec3, k1_dir_world: Vec3, env: impl Fn(Vec3) -> Vec3, later: impl Fn(usize) -> Vec3) -> Vec3 {
        let mut k1_weight = 0.0;
        let mut sum = Vec3::ZERO;
        let layout = self.table.header.params.layout;
        for &(v, w) in corners {
            // A view direction outside the vertex's cone (two dot products), or in a cell whose
            // corners are all k = 1: the lookup is the k = 1 group alone, of weight 1
            if self.k1_cones[v].surely_k1(wo_world) {
                k1_weight += w;
                continue;
            }
            let cell = layout.cell_coords(self.frames[v].to_local(wo_world));
            if self.k1_cells.all_k1(v, &cell) {
                k1_weight += w;
                continue;
            }
            let (lookup, sums) = self.lookup_in_cell(v, cell, k1_dir_world, &later);
            for (g, t) in lookup.groups().iter().zip(sums) {
                match g.k {
                    1 => k1_weight += w * g.weight,
                    TRAPPED => {}
                    // Σ_i w_i T_i · L(d_g): the group's light times its samples' mean throughput
                    _ => sum += w * t * env(g.dir_world),
                }
            }
        }
        if k1_weight > 0.0 {
            sum += k1_weight * env(k1_dir_world);
        }
        sum
    }

    /// As [`BakedMesh::blend_radiance`], the light of each k ≥ 2 group scaled by `later(k)`
    /// (the throughput of the reflections after the first): the per-sample blend with every
    /// sample's value its own k's (one group has one k, so the mean is `later(k)` itself).
    #[inline]
    pub fn blend_radiance_with(&self, corners: &[(usize, f32)], wo_world: Vec3, k1_dir_world: Vec3, env: impl Fn(Vec3) -> Vec3, later: impl Fn(u8) -> Vec3) -> Vec3 {
        self.blend_radiance_per_sample(corners, wo_world, k1_dir_world, env, |i| later(self.table.k[i]))
    }
}

/// Which sample cells of each vertex have four k = 1 corners: where the view direction's cell
/// is one of them the lookup is the k = 1 group alone (weight 1, the pixel's own reflection),
/// so `table-pixel` needs neither the corners' samples nor the grouping there. Measured in
/// docs/figures.md ("table-pixel on the CPU"): 1.20 → 1.13 × envmap in the default view.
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
/// k ≠ 1 corner: outside it, `table-pixel` needs no cell at all. On the reference close-ups a
/// third of the corners' lookups end here (docs/figures.md, "table-pixel on the CPU,
/// 2026-12-22"). Below the tangent plane a view direction's cell is that of its projection on
/// the horizon, which the cone does not bound.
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
    use glam::DVec3;
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    const EDGE_POINTS: usize = 9;
    let SampleLayout::LatLong { azimuths, rings } = table.header.params.layout;
    let (d_theta, d_phi) = (FRAC_PI_2 / rings as f64, TAU / azimuths as f64);
    let local = |theta: f64, phi: f64| DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
    // Cell (upper ring j − 1, azimuth a) spans θ in [j Δθ, (j + 1) Δθ] and φ in [a Δφ, (a + 1) Δφ]
    // (K1Cells' numbering); its centre and radius in the vertex's frame
    let cap = |j: u32, a: u32| {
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
    let holds = |everything: bool| K1Cone { axis: Vec3::Z, cos_half: if everything { -2.0 } else { 2.0 }, n: Vec3::ZERO };
    (0..table.vertex_count())
        .map(|v| {
            if !table.may_self_reflect(v) {
                return holds(false);
            }
            if rings < 2 {
                return holds(true);
            }
            let f = &frames[v];
            let to_world = |d: DVec3| (f.t.as_dvec3() * d.x + f.b.as_dvec3() * d.y + f.n.as_dvec3() * d.z).normalize();
            let caps: Vec<(DVec3, f64)> = (0..rings * azimuths)
                .filter(|&c| cells.bits[v * cells.words_per_vertex + c as usize / 64] >> (c % 64) & 1 == 0)
                .map(|c| {
                    let (centre, radius) = cap(c / azimuths, c % azimuths);
                    (to_world(centre), radius)
                })
                .collect();
            let axis = caps.iter().fold(DVec3::ZERO, |sum, (c, _)| sum + *c).normalize_or_zero();
            let half = caps.iter().map(|(c, r)| c.dot(axis).clamp(-1.0, 1.0).acos() + r).fold(0.0, f64::max) + 1e-3;
            if axis == DVec3::ZERO || half >= PI {
                return holds(true);
            }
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
    for (v, words) in bits.chunks_mut(words_per_vertex).enumerate() {
        if !table.may_self_reflect(v) {
            continue;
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
    }
    (words_per_vertex, bits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::{BakeParams, TableHeader, ENCODING_DENSE, FORMAT_VERSION};

    /// Uniform numbers in [0, 1) from a xorshift generator seeded with `state`.
    fn uniform(mut state: u64) -> impl FnMut() -> f32 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// A cell's bit is set exactly when its four corners (as `SampleLayout::corners` names
    /// them, zero weights included) are k = 1, for directions all over the hemisphere and below
    /// it, in the paper's layout and a coarse one, on vertices with a few scattered k ≠ 1 samples.
    #[test]
    fn a_cells_bit_is_set_exactly_when_its_four_corners_are_k1() {
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        for layout in [SampleLayout::PAPER, SampleLayout::LatLong { azimuths: 7, rings: 3 }] {
            let params = BakeParams { layout, ..BakeParams::paper() };
            let (s, vertices) = (layout.count(), 4);
            let mut k = vec![1u8; s * vertices];
            for v in 0..vertices {
                for _ in 0..3 {
                    k[v * s + (next() * s as f32) as usize % s] = if next() < 0.5 { 2 } else { TRAPPED };
                }
            }
            let header = TableHeader { version: FORMAT_VERSION, encoding: ENCODING_DENSE, mesh_fingerprint: 0, vertex_count: vertices as u32, triangle_count: 0, params, rays_traced: 0 };
            let table = Table { header, k, exit: vec![0; s * vertices], masks: None };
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
            let params = BakeParams { layout, ..BakeParams::paper() };
            let (s, vertices) = (layout.count(), 6);
            let mut k = vec![1u8; s * vertices];
            for v in 0..vertices {
                // Vertex 0 never self-reflects; the odd ones have a run of neighbouring samples
                for i in 0..v.min(3) {
                    let at = if v % 2 == 1 { s / 3 + i } else { (next() * s as f32) as usize % s };
                    k[v * s + at] = 2;
                }
            }
            let header = TableHeader { version: FORMAT_VERSION, encoding: ENCODING_DENSE, mesh_fingerprint: 0, vertex_count: vertices as u32, triangle_count: 0, params, rays_traced: 0 };
            let table = Table { header, k, exit: vec![0; s * vertices], masks: None };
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
}
