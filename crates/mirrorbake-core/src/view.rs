//! A view: everything besides mesh, table and environment that fixes an image, so a render can
//! be replayed exactly (`--scene FILE`, JSON or TOML).

use crate::camera::Camera;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct View {
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
    /// Samples per pixel, stratified over the pixel and box-filtered.
    pub spp: u32,
    /// K: reflections counted on the object.
    pub max_bounces: u8,
    /// Tone mapping for 8-bit output: linear × 2^exposure.
    pub exposure: f32,
    /// Environment rotation about +Y, degrees.
    pub env_rotate_deg: f32,
}

impl View {
    /// Stratified sub-pixel offsets in [0, 1)² for `spp` samples: an n × m grid of cell centres,
    /// n = ⌈√spp⌉ columns, filled row by row (deterministic, so images are reproducible).
    pub fn pixel_offsets(spp: u32) -> Vec<(f32, f32)> {
        let spp = spp.max(1);
        let cols = (spp as f32).sqrt().ceil() as u32;
        let rows = spp.div_ceil(cols);
        (0..spp)
            .map(|i| {
                let (cx, cy) = (i % cols, i / cols);
                // Jitter-free strata: the last row may be partial, so it is spread evenly.
                let in_row = if cy + 1 == rows { spp - cy * cols } else { cols };
                ((cx as f32 + 0.5) / in_row as f32, (cy as f32 + 0.5) / rows as f32)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn one_sample_is_the_pixel_centre_and_strata_cover_the_pixel() {
        assert_eq!(View::pixel_offsets(1), vec![(0.5, 0.5)]);
        for spp in [2, 4, 6, 16, 256] {
            let o = View::pixel_offsets(spp);
            assert_eq!(o.len(), spp as usize);
            let mean = o.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
            assert!((mean.0 / spp as f32 - 0.5).abs() < 1e-4 && (mean.1 / spp as f32 - 0.5).abs() < 1e-4, "{spp}");
            assert!(o.iter().all(|p| p.0 > 0.0 && p.0 < 1.0 && p.1 > 0.0 && p.1 < 1.0));
        }
    }
}
