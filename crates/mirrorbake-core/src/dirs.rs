//! The two direction grids of the method (SPEC "The method of the paper"):
//!
//! - [`SampleLayout`]: the S incident sample rays per vertex, in the vertex's local frame
//!   (paper 2.1.1). The paper's S = 257 reads as 16 azimuths × 16 elevation rings + the zenith,
//!   so that the "4 nearest sample rays" of any direction are the corners of one grid cell
//!   (paper 2.2, step 4).
//! - [`ExitQuantizer`]: the D = 256 × 127 + 2 = 32,514 world directions an exit direction is
//!   rounded to, so that one index fits in 16 bits (paper 2.1.3).
//!
//! Both layouts are our reading of the paper, kept configurable.

use crate::env::{dir_to_uv, uv_to_dir};
use crate::scalar;
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// The incident sample directions of one vertex, expressed as `wo` (toward the viewer, away from
/// the surface) in the local frame (t, b, n): z ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleLayout {
    /// Index 0 is the zenith (wo = n). Then `rings` rings of `azimuths` samples each, ring `r` at
    /// polar angle θ = (r + 1) · (π/2) / rings (the last ring lies on the horizon), sample `a` at
    /// azimuth φ = a · 2π / azimuths measured from t toward b. Index = 1 + r · azimuths + a.
    LatLong { azimuths: u32, rings: u32 },
}

/// Where a direction falls in the lat-long sample grid ([`SampleLayout::cell_coords`]): the
/// cell below ring `r0` (−1: the zenith) from azimuth `a0`, and the fractions toward ring
/// r0 + 1 and azimuth a0 + 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellCoords {
    pub r0: i32,
    pub fr: f32,
    pub a0: u32,
    pub fa: f32,
}

/// Up to four sample indices and their bilinear weights (summing to 1).
pub type SampleWeights = [(u32, f32); 4];

impl SampleLayout {
    /// The paper's layout: 16 × 16 + 1 = 257 samples.
    pub const PAPER: SampleLayout = SampleLayout::LatLong { azimuths: 16, rings: 16 };

    /// Number of samples S.
    pub fn count(&self) -> usize {
        match *self {
            SampleLayout::LatLong { azimuths, rings } => azimuths as usize * rings as usize + 1,
        }
    }

    /// The local `wo` of sample `index` (unit, z ≥ 0).
    pub fn direction(&self, index: u32) -> Vec3 {
        match *self {
            SampleLayout::LatLong { azimuths, rings } => {
                if index == 0 {
                    return Vec3::Z;
                }
                let ring = (index - 1) / azimuths;
                let az = (index - 1) % azimuths;
                let theta = (ring + 1) as f32 * FRAC_PI_2 / rings as f32;
                let phi = az as f32 * TAU / azimuths as f32;
                let (st, ct) = theta.sin_cos();
                // The horizon ring gets z = 0 exactly, not cos(π/2) ≈ −4e−8.
                let ct = if ring + 1 == rings { 0.0 } else { ct };
                Vec3::new(st * phi.cos(), st * phi.sin(), ct)
            }
        }
    }

    /// The grid cell around local direction `wo_local` (need not be unit) and its bilinear
    /// weights in (θ, φ). Directions below the horizon are clamped onto it. Between the zenith
    /// and the first ring the cell is a triangle: its upper two corners are both the zenith.
    #[inline]
    pub fn cell(&self, wo_local: Vec3) -> SampleWeights {
        self.corners(self.cell_coords(wo_local))
    }

    /// The corner samples and bilinear weights of the cell at `c` (from [`SampleLayout::cell_coords`]).
    #[inline]
    pub fn corners(&self, c: CellCoords) -> SampleWeights {
        match *self {
            SampleLayout::LatLong { azimuths, rings } => {
                let index = |ring: i32, az: u32| if ring < 0 { 0 } else { 1 + ring as u32 * azimuths + az };
                let a1 = scalar::wrap_index(i64::from(c.a0) + 1, azimuths as usize) as u32;
                if rings == 1 {
                    // Only the zenith and the horizon ring.
                    return [(0, (1.0 - c.fr) * (1.0 - c.fa)), (0, (1.0 - c.fr) * c.fa), (index(0, c.a0), c.fr * (1.0 - c.fa)), (index(0, a1), c.fr * c.fa)];
                }
                [
                    (index(c.r0, c.a0), (1.0 - c.fr) * (1.0 - c.fa)),
                    (index(c.r0, a1), (1.0 - c.fr) * c.fa),
                    (index(c.r0 + 1, c.a0), c.fr * (1.0 - c.fa)),
                    (index(c.r0 + 1, a1), c.fr * c.fa),
                ]
            }
        }
    }

    /// Calls `f` with every sample index of the cell around `wo_local` grown by `dilation` cells
    /// on every side (0 gives the cell's own corners). Indices may repeat near the zenith.
    pub fn for_each_near(&self, wo_local: Vec3, dilation: u32, mut f: impl FnMut(u32)) {
        match *self {
            SampleLayout::LatLong { azimuths, rings } => {
                let c = self.cell_coords(wo_local);
                let d = dilation as i32;
                let lo = (c.r0 - d).max(-1);
                let hi = (c.r0 + 1 + d).min(rings as i32 - 1);
                let az_span = (2 + 2 * dilation).min(azimuths);
                for ring in lo..=hi {
                    if ring < 0 {
                        f(0);
                        continue;
                    }
                    for i in 0..az_span {
                        let az = (c.a0 as i64 - d as i64 + i as i64).rem_euclid(azimuths as i64) as u32;
                        f(1 + ring as u32 * azimuths + az);
                    }
                }
            }
        }
    }

    /// Grid coordinates of `wo_local`: upper ring r0 (−1 = the zenith) with the fraction fr
    /// toward ring r0 + 1, and azimuth a0 with the fraction fa toward a0 + 1. Directions below
    /// the horizon are clamped onto it. The angles come from [`scalar::acos`] and
    /// [`scalar::atan2`] (within 5e-7 rad of libm's, a cell being 0.1 rad in the paper's layout).
    #[inline(always)]
    pub fn cell_coords(&self, wo_local: Vec3) -> CellCoords {
        let SampleLayout::LatLong { azimuths, rings } = *self;
        let w = wo_local.normalize_or(Vec3::Z);
        let theta = scalar::acos(w.z.clamp(0.0, 1.0));
        let phi = scalar::wrap_once(scalar::atan2(w.y, w.x), TAU);
        let a = phi / (TAU / azimuths as f32);
        let a0f = scalar::floor(a);
        let fa = a - a0f;
        let a0 = scalar::wrap_index(a0f as i64, azimuths as usize) as u32;
        if rings == 1 {
            return CellCoords { r0: -1, fr: (theta / FRAC_PI_2).clamp(0.0, 1.0), a0, fa };
        }
        // Ring coordinate: −1 at the zenith, r at ring r, rings − 1 at the horizon.
        let c = (theta / (FRAC_PI_2 / rings as f32) - 1.0).clamp(-1.0, rings as f32 - 1.0);
        let r0 = scalar::floor(c).min(rings as f32 - 2.0).max(-1.0);
        CellCoords { r0: r0 as i32, fr: (c - r0).clamp(0.0, 1.0), a0, fa }
    }

    /// Parses `paper`, `latlong:AxR` (azimuths × rings) or a preset name.
    ///
    /// # Errors
    /// A message saying what was expected.
    pub fn parse(s: &str) -> Result<SampleLayout, String> {
        let layout = match s {
            "paper" => SampleLayout::PAPER,
            "coarse" => SampleLayout::LatLong { azimuths: 8, rings: 8 },
            "fine" => SampleLayout::LatLong { azimuths: 32, rings: 32 },
            _ => {
                let spec = s.strip_prefix("latlong:").ok_or_else(|| {
                    format!("unknown sample layout '{s}': expected a preset (paper, coarse, fine) or latlong:AZIMUTHSxRINGS")
                })?;
                let (a, r) = spec.split_once(['x', 'X']).ok_or_else(|| format!("'{s}': expected latlong:AZIMUTHSxRINGS, e.g. latlong:16x16"))?;
                let azimuths: u32 = a.trim().parse().map_err(|_| format!("'{s}': azimuth count '{a}' is not a whole number"))?;
                let rings: u32 = r.trim().parse().map_err(|_| format!("'{s}': ring count '{r}' is not a whole number"))?;
                SampleLayout::LatLong { azimuths, rings }
            }
        };
        layout.validate()?;
        Ok(layout)
    }

    /// # Errors
    /// Zero or absurd counts.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            SampleLayout::LatLong { azimuths, rings } => {
                if azimuths < 3 || rings < 1 {
                    return Err(format!("sample layout needs at least 3 azimuths and 1 ring (got {azimuths} × {rings})"));
                }
                if azimuths > 4096 || rings > 4096 {
                    return Err(format!("sample layout {azimuths} × {rings} is absurd: at most 4096 azimuths and 4096 rings"));
                }
                Ok(())
            }
        }
    }
}

impl std::fmt::Display for SampleLayout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SampleLayout::LatLong { azimuths, rings } => write!(f, "latlong:{azimuths}x{rings}"),
        }
    }
}

/// Rounds world directions to the nearest of `azimuths × rings + 2` lat-long directions (the
/// paper: 256 × 127 + 2 = 32,514, a 16-bit index). The grid follows the environment map's
/// convention: θ from +Y, φ = atan2(x, −z). Index 0 is +Y, the last is −Y, ring r (θ = (r + 1)
/// π / (rings + 1)) and azimuth a (φ = a · 2π / azimuths) sit at 1 + r · azimuths + a.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExitQuantizer {
    pub azimuths: u32,
    pub rings: u32,
}

impl ExitQuantizer {
    pub const PAPER: ExitQuantizer = ExitQuantizer { azimuths: 256, rings: 127 };

    pub fn count(&self) -> u32 {
        self.azimuths * self.rings + 2
    }

    /// Index of the grid direction nearest (in θ, then φ) to `d` (need not be unit).
    pub fn encode(&self, d: Vec3) -> u32 {
        let uv = dir_to_uv(d.normalize_or(Vec3::Y));
        let ring = (uv.y * (self.rings + 1) as f32).round() as i64;
        if ring <= 0 {
            return 0;
        }
        if ring > self.rings as i64 {
            return self.count() - 1;
        }
        let az = ((uv.x * self.azimuths as f32).round() as i64).rem_euclid(self.azimuths as i64) as u32;
        1 + (ring as u32 - 1) * self.azimuths + az
    }

    /// The unit direction of index `i`; indices past the end decode as −Y.
    pub fn decode(&self, i: u32) -> Vec3 {
        if i == 0 {
            return Vec3::Y;
        }
        if i >= self.count() - 1 {
            return Vec3::NEG_Y;
        }
        let ring = (i - 1) / self.azimuths;
        let az = (i - 1) % self.azimuths;
        uv_to_dir(Vec2::new(az as f32 / self.azimuths as f32, (ring + 1) as f32 / (self.rings + 1) as f32))
    }

    /// Largest angle, radians, between a direction and its decoded index (half a cell diagonal
    /// at the equator, where cells are widest).
    pub fn max_error_rad(&self) -> f32 {
        let dt = PI / (self.rings + 1) as f32 * 0.5;
        let dp = TAU / self.azimuths as f32 * 0.5;
        (dt * dt + dp * dp).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fib(i: usize, n: usize) -> Vec3 {
        let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
        let phi = i as f32 * 2.399_963;
        let r = (1.0 - z * z).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    #[test]
    fn paper_layout_has_257_samples_on_the_hemisphere() {
        let l = SampleLayout::PAPER;
        assert_eq!(l.count(), 257);
        for i in 0..257 {
            let d = l.direction(i);
            assert!((d.length() - 1.0).abs() < 1e-6 && d.z >= 0.0);
        }
        assert_eq!(ExitQuantizer::PAPER.count(), 32_514);
    }

    #[test]
    fn cell_weights_reproduce_samples_and_sum_to_one() {
        let l = SampleLayout::PAPER;
        for i in 0..257u32 {
            let w = l.cell(l.direction(i));
            let at_i: f32 = w.iter().filter(|(j, _)| *j == i).map(|(_, w)| w).sum();
            assert!((at_i - 1.0).abs() < 1e-4, "sample {i}: {w:?}");
        }
        for i in 0..500 {
            let mut d = fib(i, 500);
            d.z = d.z.abs();
            let w = l.cell(d);
            let sum: f32 = w.iter().map(|(_, w)| w).sum();
            assert!((sum - 1.0).abs() < 1e-5);
            assert!(w.iter().all(|(j, w)| (*j as usize) < l.count() && *w >= 0.0));
            // The cell's corners surround d: every corner with weight is within one cell of it.
            for (j, wt) in w {
                if wt > 1e-3 {
                    let angle = l.direction(j).dot(d.normalize()).clamp(-1.0, 1.0).acos();
                    // One paper cell spans 5.6° in θ and 22.5° in φ: its diagonal is < 0.41 rad.
                    assert!(angle < 0.41, "corner {j} is {angle} rad from {d}");
                }
            }
        }
    }

    #[test]
    fn neighbourhood_contains_the_cell_and_grows() {
        let l = SampleLayout::PAPER;
        for i in 0..200 {
            let mut d = fib(i, 200);
            d.z = d.z.abs();
            let mut near0 = vec![];
            l.for_each_near(d, 0, |j| near0.push(j));
            for (j, w) in l.cell(d) {
                assert!(w == 0.0 || near0.contains(&j), "{d}: corner {j} not in {near0:?}");
            }
            let mut near1 = vec![];
            l.for_each_near(d, 1, |j| near1.push(j));
            assert!(near0.iter().all(|j| near1.contains(j)) && near1.len() > near0.len());
        }
    }

    #[test]
    fn below_horizon_clamps_to_horizon_ring() {
        let l = SampleLayout::PAPER;
        let w = l.cell(Vec3::new(1.0, 0.0, -0.3));
        let horizon_start = 1 + 15 * 16;
        assert!(w.iter().all(|(j, wt)| *wt < 1e-6 || *j >= horizon_start), "{w:?}");
    }

    #[test]
    fn quantizer_round_trips_within_half_a_cell() {
        let q = ExitQuantizer::PAPER;
        let bound = q.max_error_rad() * 1.001;
        for i in 0..20_000 {
            let d = fib(i, 20_000);
            let back = q.decode(q.encode(d));
            let angle = back.dot(d).clamp(-1.0, 1.0).acos();
            assert!(angle <= bound, "{d} -> {back}: {angle} > {bound}");
        }
        for i in [0, 1, 255, 256, 32_512, 32_513] {
            assert_eq!(q.encode(q.decode(i)), i);
        }
        assert!(q.count() <= u16::MAX as u32 + 1);
    }

    #[test]
    fn parse_presets_and_layouts() {
        assert_eq!(SampleLayout::parse("paper").unwrap().count(), 257);
        assert_eq!(SampleLayout::parse("latlong:8x8").unwrap().count(), 65);
        assert!(SampleLayout::parse("latlong:0x8").is_err());
        assert!(SampleLayout::parse("latlong:99999x8").is_err());
        assert!(SampleLayout::parse("spiral").unwrap_err().contains("spiral"));
    }
}
