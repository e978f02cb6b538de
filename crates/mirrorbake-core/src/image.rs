//! A linear-RGB float image (row-major, row 0 at the top) and the SPEC's tone mapping for 8-bit
//! output: linear × 2^exposure, clamp to [0, 1], sRGB transfer function.

use glam::Vec3;

#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

impl RgbImage {
    pub fn new(width: u32, height: u32) -> RgbImage {
        // Zeroed memory from the allocator: pages stay unmapped until a decoder writes them, so
        // a file whose header claims more pixels than it holds costs only what it holds.
        RgbImage { width, height, pixels: bytemuck::zeroed_vec(width as usize * height as usize) }
    }
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[y as usize * self.width as usize + x as usize]
    }
    #[inline]
    pub fn set(&mut self, x: u32, y: u32, v: Vec3) {
        let w = self.width as usize;
        self.pixels[y as usize * w + x as usize] = v;
    }

    /// Tone-mapped 8-bit sRGB, interleaved RGB.
    pub fn to_srgb8(&self, exposure_stops: f32) -> Vec<u8> {
        let scale = exposure_stops.exp2();
        self.pixels.iter().flat_map(|p| (*p * scale).to_array().map(encode_srgb8)).collect()
    }
}

/// Linear [0, 1] (clamped) → sRGB-encoded 8-bit value.
#[inline]
pub fn encode_srgb8(linear: f32) -> u8 {
    let c = if linear.is_nan() { 0.0 } else { linear.clamp(0.0, 1.0) };
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// sRGB-encoded 8-bit value → linear.
#[inline]
pub fn decode_srgb8(v: u8) -> f32 {
    let s = v as f32 / 255.0;
    if s <= 0.040_45 { s / 12.92 } else { ((s + 0.055) / 1.055).powf(2.4) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_code() {
        for v in 0..=255u8 {
            assert_eq!(encode_srgb8(decode_srgb8(v)), v);
        }
        assert_eq!(encode_srgb8(0.5), 188);
        assert_eq!(encode_srgb8(7.0), 255);
        assert_eq!(encode_srgb8(-1.0), 0);
    }

    #[test]
    fn exposure_doubles_per_stop() {
        let mut img = RgbImage::new(1, 1);
        img.set(0, 0, Vec3::splat(0.25));
        assert_eq!(img.to_srgb8(1.0), RgbImage { width: 1, height: 1, pixels: vec![Vec3::splat(0.5)] }.to_srgb8(0.0));
    }
}
