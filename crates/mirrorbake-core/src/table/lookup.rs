//! The render-time lookup (paper 2.2; SPEC steps 4–6): express the view direction in the
//! vertex's frame, take the 4 corners of its sample cell with bilinear weights, fetch their
//! (k, exit direction), and group them by k so directions are only interpolated within one
//! bounce count.

use super::k1::K1Shortcuts;
use super::{Table, TableError, TRAPPED};
use crate::dirs::CellCoords;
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
    /// `table-pixel`'s ways to see that a corner's cell is all k = 1 without its lookup.
    k1: K1Shortcuts,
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
        let k1 = K1Shortcuts::new(&table, &frames);
        Ok(BakedMesh { mesh, table, frames, exit_dirs, never_self_reflects, k1 })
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
        // The k ≥ 2 groups' (scale, direction), read from the environment after the corners:
        // their reads, back to back, overlap their cache misses (the exit directions spread
        // over the whole map)
        let mut reads = [(Vec3::ZERO, Vec3::ZERO); 12];
        let mut n_reads = 0;
        for &(v, w) in corners {
            // A view direction in a cell whose corners are all k = 1 (table/k1.rs: by the
            // vertex's cone, by its texel, by the cell itself): the k = 1 group alone, weight 1
            if self.k1.by_cone(v, wo_world) {
                k1_weight += w;
                continue;
            }
            let wo_local = self.frames[v].to_local(wo_world);
            if self.k1.by_texel(v, wo_local) {
                k1_weight += w;
                continue;
            }
            let cell = layout.cell_coords(wo_local);
            if self.k1.in_cell(v, &cell) {
                k1_weight += w;
                continue;
            }
            let (lookup, sums) = self.lookup_in_cell(v, cell, k1_dir_world, &later);
            for (g, t) in lookup.groups().iter().zip(sums) {
                match g.k {
                    1 => k1_weight += w * g.weight,
                    TRAPPED => {}
                    // Σ_i w_i T_i · L(d_g): the group's light times its samples' mean throughput
                    _ if n_reads < reads.len() => {
                        reads[n_reads] = (w * t, g.dir_world);
                        n_reads += 1;
                    }
                    _ => sum += w * t * env(g.dir_world),
                }
            }
        }
        for &(scale, d) in &reads[..n_reads] {
            sum += scale * env(d);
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


#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::{uniform, BakeParams, TableHeader, ENCODING_DENSE, FORMAT_VERSION};

    /// `table-pixel`'s blend, with its shortcuts (table/k1.rs), is the blend of every corner's
    /// full lookup ([`BakedMesh::lookup_with_k1`]) to round-off: on a mesh with random normals,
    /// its vertices' k ≠ 1 samples in a cluster or scattered (or none), for random triangles,
    /// points and view directions (in front of and behind each corner's tangent plane), under
    /// an environment that differs everywhere, so that a shortcut taken where a corner's cell
    /// self-reflects shows.
    #[test]
    fn the_blend_with_its_shortcuts_is_the_blend_of_full_lookups() {
        let mut next = uniform(0x0123_4567_89ab_cdef);
        let unit = |next: &mut dyn FnMut() -> f32| Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize_or(Vec3::Z);
        let n = 40;
        let positions: Vec<Vec3> = (0..n).map(|_| Vec3::new(next(), next(), next())).collect();
        let normals: Vec<Vec3> = (0..n).map(|_| unit(&mut next)).collect();
        let triangles: Vec<[u32; 3]> = (0..n as u32 - 2).map(|i| [i, i + 1, i + 2]).collect();
        let mesh = Mesh::new("random", positions, Some(normals), triangles).unwrap();
        let params = BakeParams::paper();
        let s = params.layout.count();
        let mut k = vec![1u8; n * s];
        let mut exit = vec![0u16; n * s];
        for v in 0..n {
            let (start, count, spread) = (((next() * s as f32) as usize) % s, v % 4 * 6, if v % 2 == 0 { 1 } else { 37 });
            for i in 0..count {
                let at = v * s + (start + i * spread) % s;
                k[at] = [2, 3, TRAPPED][i % 3];
                exit[at] = ((next() * params.quantizer.count() as f32) as u32 % params.quantizer.count()) as u16;
            }
        }
        let header = TableHeader { version: FORMAT_VERSION, encoding: ENCODING_DENSE, mesh_fingerprint: mesh.fingerprint(), vertex_count: n as u32, triangle_count: mesh.triangle_count() as u32, params, rays_traced: 0 };
        let triangles = mesh.triangles().to_vec();
        let baked = BakedMesh::new(mesh, Table { header, k, exit, masks: None }, "random.mbt").unwrap();
        let env = |d: Vec3| Vec3::new(1.5 + d.x, (2.0 * d.y).sin() + 1.2, (d.z + 1.1) * (d.x + 1.3));
        let (mut shortcut, mut self_reflecting) = (0, 0);
        for _ in 0..100_000 {
            let t = triangles[(next() * triangles.len() as f32) as usize % triangles.len()];
            let (b1, b2) = (next(), next());
            let (b1, b2) = if b1 + b2 > 1.0 { (1.0 - b1, 1.0 - b2) } else { (b1, b2) };
            let corners = [(t[0] as usize, 1.0 - b1 - b2), (t[1] as usize, b1), (t[2] as usize, b2)];
            let (wo, k1_dir) = (unit(&mut next), unit(&mut next));
            let got = baked.blend_radiance(&corners, wo, k1_dir, env);
            let want: Vec3 = corners.iter().map(|&(v, w)| w * baked.lookup_with_k1(v, wo, k1_dir).radiance(env)).sum();
            assert!((got - want).abs().max_element() <= 1e-4 * want.abs().max_element().max(1.0), "triangle {t:?} at ({b1}, {b2}), wo {wo}: {got} with the shortcuts, {want} without");
            for &(v, _) in &corners {
                let reflects = baked.lookup_with_k1(v, wo, k1_dir).is_self_reflecting();
                self_reflecting += usize::from(reflects);
                shortcut += usize::from(!reflects && baked.k1.by_cone(v, wo));
            }
        }
        // Both kinds of corner are common, and the cone takes some of the others
        assert!(self_reflecting > 10_000 && shortcut > 10_000, "{self_reflecting} self-reflecting corners, {shortcut} by the cone");
    }
}
