//! The render-time lookup (paper 2.2; SPEC steps 4–6): express the view direction in the
//! vertex's frame, take the 4 corners of its sample cell with bilinear weights, fetch their
//! (k, exit direction), and group them by k so directions are only interpolated within one
//! bounce count.

use super::{Table, TableError, TRAPPED};
use crate::dirs::SampleLayout;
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
        let frames = mesh.normals().iter().map(|&n| Frame::from_normal(n)).collect();
        let q = h.params.quantizer;
        let exit_dirs = (0..q.count()).map(|i| q.decode(i)).collect();
        let never_self_reflects: Vec<bool> = (0..table.vertex_count()).map(|v| !table.may_self_reflect(v)).collect();
        let k1_cells = K1Cells::new(&table);
        Ok(BakedMesh { mesh, table, frames, exit_dirs, never_self_reflects, k1_cells })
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
        let row = vertex * self.table.header.params.layout.count();
        let mut sums = [Vec3::ZERO; 4];
        let frame = &self.frames[vertex];
        let corners = self.table.header.params.layout.cell(frame.to_local(wo_world));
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
        for &(v, w) in corners {
            // All corners k = 1: the lookup is the k = 1 group alone, of weight 1
            if self.never_self_reflects[v] || self.k1_cells.all_k1(v, self.frames[v].to_local(wo_world)) {
                k1_weight += w;
                continue;
            }
            let (lookup, sums) = self.lookup_weighing(v, wo_world, k1_dir_world, &later);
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

/// Which sample cells of each vertex have four k = 1 corners, and a way to find a view
/// direction's cell without acos or atan2: where the cell's corners are all k = 1 the lookup is
/// the k = 1 group alone (weight 1, the pixel's own reflection), so `table-pixel` needs neither
/// the bilinear weights nor the grouping there, and costs what `envmap` costs. Measured in
/// docs/figures.md ("table-pixel on the CPU"): 1.20 → 1.13 × envmap in the default view.
///
/// The ring is found by comparing cos θ with the rings' cosines, the azimuth with a polynomial
/// atan2 (error below 1e-6 rad). Within [`K1Cells::MARGIN`] of a cell's edge, where that and
/// [`SampleLayout::cell`] could round into neighbouring cells, it gives up and the full lookup
/// runs; so the cell is always the one `SampleLayout::cell` finds (tested below).
#[derive(Clone, Debug, Default)]
struct K1Cells {
    azimuths: u32,
    /// cos(j · Δθ) for j = 1..rings, Δθ = (π/2) / rings: the rings below the zenith's cells.
    ring_cos: Vec<f32>,
    words_per_vertex: usize,
    /// Bit `j · azimuths + a` of vertex v's words: cell (upper ring j − 1, azimuth a) has four
    /// k = 1 corners. Zero words for vertices that never self-reflect (never asked).
    bits: Vec<u64>,
}

impl K1Cells {
    /// Distance from a cell edge, as a fraction of the cell (and in cos θ), inside which the
    /// shortcut defers to the full lookup: far above the error of the polynomial and of acos.
    const MARGIN: f32 = 1e-3;

    fn new(table: &Table) -> K1Cells {
        let SampleLayout::LatLong { azimuths, rings } = table.header.params.layout;
        if rings < 2 {
            return K1Cells::default();
        }
        let step = std::f32::consts::FRAC_PI_2 / rings as f32;
        let ring_cos = (1..rings).map(|j| (j as f32 * step).cos()).collect();
        let (words_per_vertex, bits) = k1_cell_bits(table);
        K1Cells { azimuths, ring_cos, words_per_vertex, bits }
    }

    /// Whether `wo_local`'s cell at vertex `v` surely has four k = 1 corners.
    #[inline]
    fn all_k1(&self, v: usize, wo_local: Vec3) -> bool {
        match self.cell(wo_local) {
            Some(c) => self.bits[v * self.words_per_vertex + c / 64] >> (c % 64) & 1 != 0,
            None => false,
        }
    }

    /// The cell `j · azimuths + a` of `wo_local` (upper ring j − 1, azimuth a), or `None` near an
    /// edge, near the zenith, or for a layout without the shortcut.
    #[inline]
    fn cell(&self, wo_local: Vec3) -> Option<usize> {
        if self.ring_cos.is_empty() {
            return None;
        }
        let len2 = wo_local.length_squared();
        if !(len2 > 0.0 && len2.is_finite()) {
            return None;
        }
        let w = wo_local / len2.sqrt();
        // Directions below the horizon are clamped onto it, as SampleLayout::cell does
        let z = w.z.clamp(0.0, 1.0);
        let mut j = 0;
        for &c in &self.ring_cos {
            if (z - c).abs() < Self::MARGIN * 0.1 {
                return None;
            }
            if z > c {
                break;
            }
            j += 1;
        }
        // Near the zenith the azimuth is ill-conditioned (and meaningless at it)
        if w.x.abs().max(w.y.abs()) < 1e-3 {
            return None;
        }
        let a = atan2_approx(w.y, w.x).rem_euclid(std::f32::consts::TAU) * (self.azimuths as f32 / std::f32::consts::TAU);
        let frac = a - a.floor();
        if !(Self::MARGIN..=1.0 - Self::MARGIN).contains(&frac) {
            return None;
        }
        let a0 = (a.floor() as u32) % self.azimuths;
        Some(j * self.azimuths as usize + a0 as usize)
    }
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

/// atan2 by Abramowitz & Stegun's polynomial 4.4.49 for atan on [0, 1] (error 2e-8 rad, so
/// f32 round-off dominates) and octant folding: only to pick a cell away from its edges.
#[inline]
fn atan2_approx(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let a = ax.min(ay) / ax.max(ay);
    let s = a * a;
    let p = [-0.333_331_45, 0.199_935_51, -0.142_088_99, 0.106_562_64, -0.075_289_64, 0.042_909_61, -0.016_165_737, 0.002_866_225_7];
    let mut r = a * (1.0 + s * p.iter().rev().fold(0.0, |acc, &c| acc * s + c));
    if ay > ax {
        r = std::f32::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = std::f32::consts::PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::{BakeParams, TableHeader, ENCODING_DENSE, FORMAT_VERSION};

    #[test]
    fn the_polynomial_atan2_is_within_1e_6_rad() {
        let mut worst = 0.0f32;
        for i in 0..100_000 {
            let t = i as f32 / 100_000.0 * std::f32::consts::TAU;
            let (y, x) = t.sin_cos();
            worst = worst.max((atan2_approx(y, x) - y.atan2(x)).abs());
        }
        assert!(worst < 1e-6, "{worst}");
    }

    /// The shortcut's cell is the one SampleLayout::cell takes its corners from, for directions
    /// all over the hemisphere and below it, whenever it finds one; and it finds one for most.
    #[test]
    fn the_shortcut_finds_the_cell_the_lookup_finds() {
        let params = BakeParams::paper();
        let SampleLayout::LatLong { azimuths, .. } = params.layout;
        let s = params.layout.count();
        // One vertex whose samples are all k = 1 but one: every cell is found by its bits
        let mut k = vec![1u8; s];
        k[100] = 2;
        let header = TableHeader { version: FORMAT_VERSION, encoding: ENCODING_DENSE, mesh_fingerprint: 0, vertex_count: 1, triangle_count: 0, params, rays_traced: 0 };
        let table = Table { header, k, exit: vec![0; s], masks: None };
        let cells = K1Cells::new(&table);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let (mut found, mut tried) = (0, 0);
        for _ in 0..200_000 {
            let w = Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 1.2 - 0.2);
            tried += 1;
            let exact = params.layout.cell(w);
            let Some(c) = cells.cell(w) else { continue };
            found += 1;
            let (j, a) = (c / azimuths as usize, c % azimuths as usize);
            let index = |r: i64, a: usize| if r < 0 { 0 } else { 1 + r as u32 * azimuths + (a as u32 % azimuths) };
            let r = j as i64 - 1;
            let mut want = [index(r, a), index(r, a + 1), index(r + 1, a), index(r + 1, a + 1)];
            let mut got = exact.map(|(i, _)| i);
            want.sort_unstable();
            got.sort_unstable();
            assert_eq!(want, got, "{w}: cell {c}");
            // The bits say all-k = 1 exactly when no corner is sample 100
            assert_eq!(cells.all_k1(0, w), !want.contains(&100), "{w}");
        }
        assert!(found * 100 >= tried * 95, "the shortcut found only {found} of {tried} cells");
    }
}
