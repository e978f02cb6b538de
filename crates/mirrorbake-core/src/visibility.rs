//! Direction masks: per triangle and side, the directions in which a mirror ray leaving that
//! triangle can hit the object again (`hybrid`'s flag; docs/hybrid.md says why it cannot miss).
//!
//! The directions above a triangle are a hemisphere in the triangle's own frame (z along its
//! geometric normal on the side the ray leaves from, x along its first edge). The hemisphere is
//! mapped to the square [-1, 1]² by the hemi-octahedral map and the square cut into
//! [`GRID`] × [`GRID`] cells; a mask is one bit per cell. Each cell is a spherical quadrilateral
//! whose edges are great circles (the map is a central projection onto octahedron faces, and
//! every cell edge lies within one face), so a cell is exactly the convex cone over its four
//! corner directions: the bake (`mirrorbake_bake::visibility`) tests whole cells with four
//! planes, and a render finds the cell of its exact mirror direction with a few flops.
//!
//! This module is what every renderer shares: the map ([`cell_of_local`]), the frame
//! ([`triangle_frame`]), the stored masks ([`DirectionMasks`]) and their test
//! ([`DirectionMasks::may_hit`]). WGSL (`mirrorbake-gpu/src/shaders/direction_masks.wgsl`) and GLSL
//! (`web/src/shaders/table.glsl.js`) repeat `cell_of_local` and `triangle_frame` line for line.

use crate::glam::Vec3;
use crate::mesh::Mesh;

/// Cells per side of the hemi-octahedral square. 16 × 16 = 256 cells of about 0.025 sr (9°
/// across): the study's trade between traced share and mask bytes (docs/hybrid.md).
pub const GRID: u32 = 16;
/// Cells per mask.
pub const CELLS: u32 = GRID * GRID;
/// u32 words per mask.
pub const WORDS: usize = (CELLS / 32) as usize;
/// Pool entry 0: no direction hits the object (most triangles of a convex part).
pub const EMPTY: u32 = 0;
/// Pool entry 1: every direction may hit (the inside of a closed mesh).
pub const FULL: u32 = 1;

/// One mask: bit `j · GRID + i` is cell (i, j).
pub type Mask = [u32; WORDS];

/// The frame a triangle's mask is expressed in, for rays leaving `side` 0 (the winding's front,
/// `Mesh::face_normal`) or 1 (the back): (x, y, z), orthonormal, z the normal on that side.
/// `None` for a degenerate triangle (every direction is then traced).
#[inline]
pub fn triangle_frame(mesh: &Mesh, t: usize, side: usize) -> Option<(Vec3, Vec3, Vec3)> {
    let [a, b, _] = mesh.triangles()[t].map(|i| mesh.positions()[i as usize]);
    let n = mesh.face_normal(t);
    let x = (b - a).normalize_or_zero();
    if n == Vec3::ZERO || x == Vec3::ZERO {
        return None;
    }
    let z = if side == 0 { n } else { -n };
    let x = (x - z * x.dot(z)).normalize_or_zero();
    if x == Vec3::ZERO {
        return None;
    }
    Some((x, z.cross(x), z))
}

/// The cell of a direction given in a triangle's frame, for z ≥ 0; `None` below the horizon.
#[inline]
pub fn cell_of_local(d: Vec3) -> Option<u32> {
    if !(d.z >= 0.0) {
        return None;
    }
    let s = d.x.abs() + d.y.abs() + d.z;
    if !(s > 0.0) {
        return None;
    }
    let (u, v) = (d.x / s, d.y / s);
    let cell = |c: f32| (((c + 1.0) * (GRID as f32 * 0.5)) as u32).min(GRID - 1);
    Some(cell(v - u) * GRID + cell(u + v))
}

/// The (unnormalised) direction of grid point (i, j), 0 ≤ i, j ≤ GRID, in the triangle's frame:
/// the inverse of the map [`cell_of_local`] cuts cells with.
pub fn grid_direction(i: u32, j: u32) -> Vec3 {
    let a = 2.0 * i as f64 / GRID as f64 - 1.0; // u + v
    let b = 2.0 * j as f64 / GRID as f64 - 1.0; // v − u
    let (u, v) = ((a - b) * 0.5, (a + b) * 0.5);
    let z = (1.0 - u.abs() - v.abs()).max(0.0);
    Vec3::new(u as f32, v as f32, z as f32)
}

/// Every triangle's masks, both sides: `index[2 t + side]` names an entry of the pool, whose
/// words are `words[WORDS · entry ..][..WORDS]`. Entries 0 and 1 are [`EMPTY`] and [`FULL`];
/// equal masks share an entry.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DirectionMasks {
    pub index: Vec<u32>,
    pub words: Vec<u32>,
}

impl DirectionMasks {
    /// Builds the pool from per triangle-side masks (`masks[2 t + side]`), sharing equal ones in
    /// first-seen order, so the result does not depend on how the masks were computed.
    pub fn from_masks(masks: &[Mask]) -> DirectionMasks {
        let mut words = vec![0u32; WORDS];
        words.extend_from_slice(&[u32::MAX; WORDS]);
        let mut seen: std::collections::HashMap<Mask, u32> = std::collections::HashMap::new();
        seen.insert([0; WORDS], EMPTY);
        seen.insert([u32::MAX; WORDS], FULL);
        let index = masks
            .iter()
            .map(|m| {
                *seen.entry(*m).or_insert_with(|| {
                    words.extend_from_slice(m);
                    (words.len() / WORDS - 1) as u32
                })
            })
            .collect();
        DirectionMasks { index, words }
    }

    pub fn triangle_count(&self) -> usize {
        self.index.len() / 2
    }

    /// Masks stored in the pool, [`EMPTY`] and [`FULL`] included.
    pub fn entries(&self) -> usize {
        self.words.len() / WORDS
    }

    /// Bytes as stored and uploaded: the index (u32 per triangle and side) and the pool.
    pub fn bytes(&self) -> usize {
        4 * (self.index.len() + self.words.len())
    }

    /// The mask of triangle `t`'s `side`.
    #[inline]
    pub fn mask(&self, t: usize, side: usize) -> &[u32] {
        let e = self.index[2 * t + side] as usize;
        &self.words[e * WORDS..(e + 1) * WORDS]
    }

    /// Whether a mirror ray leaving triangle `t` on `side` along `r` (world, unit) may hit the
    /// object: its cell's bit, or true for a degenerate triangle or a direction below the
    /// triangle (the renderers trace those anyway: smooth normals can reflect into the surface).
    #[inline]
    pub fn may_hit(&self, mesh: &Mesh, t: usize, side: usize, r: Vec3) -> bool {
        let e = self.index[2 * t + side];
        if e == EMPTY {
            // Still below the horizon is traced: the mask covers the hemisphere only.
            return triangle_frame(mesh, t, side).is_none_or(|(_, _, z)| !(r.dot(z) >= 0.0));
        }
        if e == FULL {
            return true;
        }
        let Some((x, y, z)) = triangle_frame(mesh, t, side) else {
            return true;
        };
        match cell_of_local(Vec3::new(r.dot(x), r.dot(y), r.dot(z))) {
            Some(c) => self.words[e as usize * WORDS + (c / 32) as usize] >> (c % 32) & 1 != 0,
            None => true,
        }
    }

    /// Checks the structure against a mesh of `triangles` triangles; `Err` says what is wrong.
    pub fn validate(&self, triangles: usize) -> Result<(), String> {
        if self.index.len() != 2 * triangles {
            return Err(format!(
                "{} mask indices for {triangles} triangles (2 per triangle expected)",
                self.index.len()
            ));
        }
        if self.words.len() % WORDS != 0 || self.words.len() < 2 * WORDS {
            return Err(format!(
                "{} mask words: not {WORDS} per mask with the empty and full masks first",
                self.words.len()
            ));
        }
        if self.words[..WORDS].iter().any(|&w| w != 0)
            || self.words[WORDS..2 * WORDS].iter().any(|&w| w != u32::MAX)
        {
            return Err("mask pool entries 0 and 1 must be the empty and the full mask".into());
        }
        let n = self.entries() as u32;
        if let Some((i, &e)) = self.index.iter().enumerate().find(|(_, &e)| e >= n) {
            return Err(format!(
                "triangle {} side {}: mask {e} of a pool of {n}",
                i / 2,
                i % 2
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_is_reached_and_grid_points_bound_their_cells() {
        // Sample the hemisphere densely: each direction's cell must be the one whose grid corners
        // surround its map coordinates, and every cell must be hit.
        let mut seen = vec![false; CELLS as usize];
        for a in 0..400 {
            for b in 0..100 {
                let phi = a as f32 / 400.0 * std::f32::consts::TAU;
                let theta = (b as f32 + 0.5) / 100.0 * std::f32::consts::FRAC_PI_2;
                let d = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                );
                let c = cell_of_local(d).unwrap();
                seen[c as usize] = true;
                // d lies inside the cone over its cell's four corners (four plane tests).
                let (i, j) = (c % GRID, c / GRID);
                let corners = [
                    grid_direction(i, j),
                    grid_direction(i + 1, j),
                    grid_direction(i + 1, j + 1),
                    grid_direction(i, j + 1),
                ];
                let centre: Vec3 = corners.iter().map(|c| c.normalize()).sum();
                for e in 0..4 {
                    let mut n = corners[e].cross(corners[(e + 1) % 4]);
                    if n.dot(centre) < 0.0 {
                        n = -n;
                    }
                    assert!(
                        n.normalize().dot(d) > -1e-5,
                        "direction {d} outside edge {e} of its cell {c}"
                    );
                }
            }
        }
        assert!(
            seen.iter().all(|&s| s),
            "unreached cells: {}",
            seen.iter().filter(|&&s| !s).count()
        );
        assert_eq!(cell_of_local(Vec3::new(0.0, 0.0, -1.0)), None);
    }

    #[test]
    fn the_pool_shares_equal_masks_and_keeps_empty_and_full_first() {
        let mut a = [0u32; WORDS];
        a[3] = 5;
        let masks = vec![[0; WORDS], a, [u32::MAX; WORDS], a, [0; WORDS], [1; WORDS]];
        let m = DirectionMasks::from_masks(&masks);
        assert_eq!(m.index, vec![EMPTY, 2, FULL, 2, EMPTY, 3]);
        assert_eq!(m.entries(), 4);
        assert_eq!(m.mask(1, 1), &a);
        m.validate(3).unwrap();
        assert!(m.validate(2).is_err());
    }
}
