//! The environment map convention (SPEC "Environment map"): equirectangular, width = 2 × height,
//! `u = fract(atan2(x, −z) / 2π)`, `v = acos(y) / π`, (0, 0) the top-left corner; bilinear with
//! texel centres at ((i + 0.5) / W, (j + 0.5) / H), wrapping in u and clamping in v. Linear RGB.

use crate::scalar;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Direction (toward the environment) → (u, v) in [0, 1)².
#[inline]
pub fn dir_to_uv(d: Vec3) -> Vec2 {
    let u = scalar::wrap_once(d.x.atan2(-d.z) / (2.0 * PI), 1.0);
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    Vec2::new(if u >= 1.0 { 0.0 } else { u }, v)
}

/// [`dir_to_uv`] with the angles from [`scalar::atan2`] and [`scalar::acos`] (within 1e-6 rad
/// of it, 1e-3 of a texel of a 4k map): what [`EnvMap::radiance`] reads with, every pixel
/// of every mode, at a third of libm's cost. `dir_to_uv` stays libm's, so the exit quantizer
/// (which rounds with it) and the tables do not depend on the polynomials.
#[inline]
fn lookup_uv(d: Vec3) -> Vec2 {
    let u = scalar::wrap_once(scalar::atan2(d.x, -d.z) / (2.0 * PI), 1.0);
    let v = scalar::acos(d.y.clamp(-1.0, 1.0)) / PI;
    Vec2::new(if u >= 1.0 { 0.0 } else { u }, v)
}

/// (u, v) → unit direction; the inverse of [`dir_to_uv`].
#[inline]
pub fn uv_to_dir(uv: Vec2) -> Vec3 {
    let phi = uv.x * 2.0 * PI;
    let theta = uv.y * PI;
    let s = theta.sin();
    Vec3::new(s * phi.sin(), theta.cos(), -s * phi.cos())
}

/// An equirectangular linear-RGB environment map.
#[derive(Clone, Debug)]
pub struct EnvMap {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
    /// Rotation about +Y in radians, applied to lookups (SPEC: `--env-rotate`).
    rotation_rad: f32,
    rot_cos: f32,
    rot_sin: f32,
}

/// Why an environment map was refused.
#[derive(Debug, thiserror::Error)]
pub enum EnvMapError {
    #[error("{file}: environment map is {width}×{height}; it must be equirectangular with width = 2 × height")]
    NotTwoToOne { file: String, width: usize, height: usize },
    #[error("{file}: {texels} texels for a {width}×{height} image")]
    SizeMismatch { file: String, width: usize, height: usize, texels: usize },
}

impl EnvMap {
    /// # Errors
    /// If the image is not 2:1 or `texels.len() != width * height`.
    pub fn new(source: &str, width: usize, height: usize, texels: Vec<Vec3>) -> Result<EnvMap, EnvMapError> {
        if width == 0 || height == 0 || width != 2 * height {
            return Err(EnvMapError::NotTwoToOne { file: source.to_string(), width, height });
        }
        if texels.len() != width * height {
            return Err(EnvMapError::SizeMismatch { file: source.to_string(), width, height, texels: texels.len() });
        }
        Ok(EnvMap { width, height, texels, rotation_rad: 0.0, rot_cos: 1.0, rot_sin: 0.0 })
    }

    /// The same map rotated about +Y by `degrees` (a direction `d` reads what `R_y(−θ) d` read before).
    pub fn with_rotation_deg(mut self, degrees: f32) -> EnvMap {
        self.rotation_rad = degrees.to_radians();
        self.rot_cos = self.rotation_rad.cos();
        self.rot_sin = self.rotation_rad.sin();
        self
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }
    pub fn texels(&self) -> &[Vec3] {
        &self.texels
    }
    pub fn rotation_rad(&self) -> f32 {
        self.rotation_rad
    }

    /// Rotates a world direction into the map's own frame.
    #[inline]
    fn to_map(&self, d: Vec3) -> Vec3 {
        // Inverse rotation about +Y by the map's angle
        let (c, s) = (self.rot_cos, self.rot_sin);
        Vec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)
    }

    /// Radiance arriving from direction `d` (need not be unit, must be non-zero), bilinear.
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let d = self.to_map(d).normalize_or(Vec3::Y);
        self.sample_uv(lookup_uv(d))
    }

    /// Bilinear lookup at (u, v), wrapping in u and clamping in v.
    pub fn sample_uv(&self, uv: Vec2) -> Vec3 {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = uv.x * w - 0.5;
        let y = (uv.y * h - 0.5).clamp(0.0, h - 1.0);
        let x0 = scalar::floor(x);
        let y0 = scalar::floor(y);
        let fx = x - x0;
        let fy = y - y0;
        let i0 = scalar::wrap_index(x0 as i64, self.width);
        let i1 = scalar::wrap_index(i0 as i64 + 1, self.width);
        let j0 = y0 as usize;
        let j1 = (j0 + 1).min(self.height - 1);
        let t = |i: usize, j: usize| self.texels[j * self.width + i];
        (t(i0, j0) * (1.0 - fx) + t(i1, j0) * fx) * (1.0 - fy) + (t(i0, j1) * (1.0 - fx) + t(i1, j1) * fx) * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_land_where_the_spec_says() {
        // Top row is +Y, centre is +Z, u = 0.25 is +X, edges are −Z.
        assert!((dir_to_uv(Vec3::Y).y).abs() < 1e-6);
        let c = dir_to_uv(Vec3::Z);
        assert!((c - Vec2::new(0.5, 0.5)).length() < 1e-6, "{c}");
        let x = dir_to_uv(Vec3::X);
        assert!((x - Vec2::new(0.25, 0.5)).length() < 1e-6, "{x}");
        let nz = dir_to_uv(-Vec3::Z);
        assert!(nz.x < 1e-6 || nz.x > 1.0 - 1e-6, "{nz}");
        let nx = dir_to_uv(-Vec3::X);
        assert!((nx.x - 0.75).abs() < 1e-6);
    }

    #[test]
    fn the_lookups_uv_is_the_conventions_within_1e_6_rad() {
        let mut worst = 0.0f32;
        for i in 0..20_000 {
            let (a, b) = (i as f32 * 0.618_034, i as f32 * 0.414_214);
            let d = Vec3::new(a.sin() * b.cos(), a.cos(), a.sin() * b.sin()).normalize();
            let (fast, exact) = (lookup_uv(d), dir_to_uv(d));
            // As angles on the sphere: u wraps at 0 and 1, and a step in u is sin θ as long
            let du = (fast.x - exact.x).abs();
            let along = du.min(1.0 - du) * 2.0 * PI * (exact.y * PI).sin();
            worst = worst.max(along).max((fast.y - exact.y).abs() * PI);
        }
        // The polynomials' 5e-7 rad and u's own rounding in f32 (4e-7 rad at u = 1)
        assert!(worst < 1e-6, "{worst:e}");
    }

    #[test]
    fn uv_round_trips() {
        for i in 0..100 {
            let uv = Vec2::new((i as f32 * 0.137).fract(), 0.01 + 0.98 * (i as f32 * 0.071).fract());
            let back = dir_to_uv(uv_to_dir(uv));
            assert!((back - uv).length() < 1e-4, "{uv} {back}");
        }
    }

    #[test]
    fn lookup_reads_the_texel_a_direction_maps_to() {
        // 8×4 map whose texel (i, j) holds (i, j, 0): the +X direction (u = 0.25, v = 0.5) sits at
        // x = 0.25·8 − 0.5 = 1.5, y = 0.5·4 − 0.5 = 1.5: the average of texels i ∈ {1, 2}, j ∈ {1, 2}.
        let texels = (0..4).flat_map(|j| (0..8).map(move |i| Vec3::new(i as f32, j as f32, 0.0))).collect();
        let env = EnvMap::new("test", 8, 4, texels).unwrap();
        let r = env.radiance(Vec3::X);
        assert!((r - Vec3::new(1.5, 1.5, 0.0)).length() < 1e-4, "{r}");
        // Wraps in u: −Z reads between the last and first columns (x = −0.5 → 7 and 0 averaged).
        let r = env.radiance(Vec3::new(0.0, 0.0, -1.0));
        assert!((r.x - 3.5).abs() < 1e-3, "{r}");
        // Clamps in v: +Y reads row 0 only.
        assert!(env.radiance(Vec3::Y).y.abs() < 1e-6);
    }

    #[test]
    fn rotation_turns_about_y() {
        let texels = (0..4).flat_map(|j| (0..8).map(move |i| Vec3::new(i as f32, j as f32, 0.0))).collect();
        let env = EnvMap::new("test", 8, 4, texels).unwrap();
        let rotated = env.clone().with_rotation_deg(90.0);
        // After rotating the map by +90° about Y, what was seen toward +X is seen toward R_y(90°)·X = −Z.
        let a = env.radiance(Vec3::X);
        let b = rotated.radiance(Vec3::new(0.0, 0.0, -1.0));
        assert!((a - b).length() < 1e-4, "{a} {b}");
    }

    #[test]
    fn refuses_non_two_to_one() {
        let e = EnvMap::new("pano.exr", 10, 10, vec![Vec3::ZERO; 100]).unwrap_err().to_string();
        assert!(e.contains("pano.exr") && e.contains("2 × height"));
    }
}
