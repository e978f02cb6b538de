//! Image comparison: the metrics of `mirrorbake compare TEST REFERENCE [--mask MASK]
//! [--heatmap OUT.png]`, and error heatmaps a person can read.
//!
//! | metric | computed on | notes |
//! | --- | --- | --- |
//! | PSNR (dB) | tone-mapped 8-bit sRGB, R, G, B | whole image and within the mask; capped at [`PSNR_CAP_DB`] |
//! | SSIM | luma of the tone-mapped 8-bit images | Wang et al. 2004, 11×11 Gaussian window, σ = 1.5 |
//! | FLIP | tone-mapped 8-bit sRGB (LDR-FLIP, 67 pixels per degree) | mean of the error map, whole image and within the mask |
//! | mean relative error | linear radiance | within the mask; `|test − ref| / (|ref| + 0.01)` |
//!
//! Tone mapping is the SPEC's: linear × 2^exposure, clamp to [0, 1], sRGB transfer function.
//! The second image is the reference: FLIP and the relative error are not symmetric.
//!
//! A mask is a per-pixel coverage weight in [0, 1], row-major like the images: a pixel counts in
//! the masked metrics with its weight, so pixels of weight 0 are ignored and an anti-aliased
//! silhouette pixel counts in part.
//!
//! ```
//! use mirrorbake_core::{glam::Vec3, image::RgbImage};
//! use mirrorbake_render::compare::{compare, PSNR_CAP_DB};
//! let mut reference = RgbImage::new(32, 32);
//! reference.pixels.iter_mut().enumerate().for_each(|(i, p)| *p = Vec3::splat((i % 7) as f32 / 7.0));
//! let m = compare(&reference, &reference, None, 0.0).unwrap();
//! assert_eq!(m.psnr_db, PSNR_CAP_DB);
//! assert_eq!(m.ssim, 1.0);
//! assert_eq!(m.flip, 0.0);
//! ```

use std::sync::OnceLock;

use mirrorbake_core::image::RgbImage;
use serde::Serialize;

use crate::figure::RgbImage8;

/// PSNR of identical images is +∞; it is reported (and serialised) as this finite cap instead,
/// and every PSNR above it is clamped to it, so "100 dB" reads as "≥ 100 dB, identical or
/// indistinguishable at 8 bits".
pub const PSNR_CAP_DB: f64 = 100.0;

/// The ε of the relative error `|test − ref| / (|ref| + ε)`, in linear radiance units.
pub const REL_ERROR_EPSILON: f64 = 0.01;

/// FLIP's observer: pixels per degree of visual angle (a 0.7 m wide 4K monitor seen from 0.7 m).
pub const FLIP_PIXELS_PER_DEGREE: f32 = nv_flip::DEFAULT_PIXELS_PER_DEGREE;

/// SSIM window: side of the Gaussian window in pixels and its σ (Wang et al. 2004).
pub const SSIM_WINDOW: usize = 11;
pub const SSIM_SIGMA: f64 = 1.5;
/// SSIM stabilisers for 8-bit data: C1 = (0.01 · 255)², C2 = (0.03 · 255)².
pub const SSIM_C1: f64 = (0.01 * 255.0) * (0.01 * 255.0);
pub const SSIM_C2: f64 = (0.03 * 255.0) * (0.03 * 255.0);

/// The result of [`compare`]. Masked fields are `None` when no mask was given or its weights
/// sum to 0 (`masked_pixels` then tells which).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// PSNR of the tone-mapped 8-bit sRGB images over all pixels and channels, in dB, with
    /// peak 255; capped at [`PSNR_CAP_DB`] (identical images).
    pub psnr_db: f64,
    /// PSNR within the mask: the squared errors weighted by the mask; capped like `psnr_db`.
    pub psnr_masked_db: Option<f64>,
    /// Mean SSIM of the luma (0.299 R + 0.587 G + 0.114 B) of the tone-mapped 8-bit images, in
    /// [−1, 1], 1 for identical images. Full image, no mask, no automatic downsampling.
    pub ssim: f64,
    /// Mean of the LDR-FLIP error map (in [0, 1], 0 for identical images), reference = the
    /// second image.
    pub flip: f64,
    /// Mask-weighted mean of the FLIP error map.
    pub flip_masked: Option<f64>,
    /// Mask-weighted mean over pixels of the mean over R, G, B of
    /// `|test − ref| / (|ref| + 0.01)` on linear radiance (no exposure, no clamping), where the
    /// reference is the second image.
    pub mean_rel_error_masked: Option<f64>,
    /// Number of pixels of each image (width · height).
    pub pixels: u64,
    /// Sum of the mask weights: the number of pixels the masked metrics cover. `None` without a mask.
    pub masked_pixels: Option<f64>,
}

/// Why two images cannot be compared.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum CompareError {
    #[error(
        "image sizes differ: test is {test_width}x{test_height}, reference is {reference_width}x{reference_height}"
    )]
    SizeMismatch { test_width: u32, test_height: u32, reference_width: u32, reference_height: u32 },
    #[error("mask has {mask_len} values but the images are {width}x{height} ({expected} pixels)")]
    MaskSize { mask_len: usize, width: u32, height: u32, expected: usize },
    #[error("images are empty ({width}x{height})")]
    Empty { width: u32, height: u32 },
}

/// Compares `test` against `reference` (see the module docs for each metric). `mask`, if
/// given, holds one coverage weight per pixel, row-major; weights are clamped to [0, 1] and
/// non-finite weights count as 0. `exposure` (stops, default 0) applies to both images before
/// the 8-bit tone mapping of PSNR, SSIM and FLIP; the relative error ignores it.
pub fn compare(
    test: &RgbImage,
    reference: &RgbImage,
    mask: Option<&[f32]>,
    exposure: f32,
) -> Result<Metrics, CompareError> {
    check_sizes(test, reference)?;
    let weights = mask.map(|m| mask_weights(m, test.width, test.height)).transpose()?;
    let weight_sum = weights.as_ref().map(|w| w.iter().sum::<f64>());
    let masked = weights.as_deref().filter(|_| weight_sum.is_some_and(|s| s > 0.0));

    // Tone-map both images to 8-bit sRGB
    let test8 = test.to_srgb8(exposure);
    let ref8 = reference.to_srgb8(exposure);

    // PSNR over the image and within the mask
    let sq_err: Vec<f64> = test8
        .chunks_exact(3)
        .zip(ref8.chunks_exact(3))
        .map(|(a, b)| (0..3).map(|c| (a[c] as f64 - b[c] as f64).powi(2)).sum::<f64>() / 3.0)
        .collect();
    let psnr_db = psnr_from_mse(mean(&sq_err));
    let psnr_masked_db = masked.map(|w| psnr_from_mse(weighted_mean(&sq_err, w)));

    // SSIM on luma
    let ssim = ssim_luma(&luma8(&test8), &luma8(&ref8), test.width as usize, test.height as usize);

    // FLIP error map, reference first
    let flip_map = flip_map8(&test8, &ref8, test.width, test.height);
    let flip = mean(&flip_map);
    let flip_masked = masked.map(|w| weighted_mean(&flip_map, w));

    // Relative error on linear radiance within the mask
    let mean_rel_error_masked = masked.map(|w| {
        let rel: Vec<f64> = test
            .pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(a, b)| {
                (0..3)
                    .map(|c| (a[c] as f64 - b[c] as f64).abs() / ((b[c] as f64).abs() + REL_ERROR_EPSILON))
                    .sum::<f64>()
                    / 3.0
            })
            .collect();
        weighted_mean(&rel, w)
    });

    Ok(Metrics {
        psnr_db,
        psnr_masked_db,
        ssim,
        flip,
        flip_masked,
        mean_rel_error_masked,
        pixels: test.width as u64 * test.height as u64,
        masked_pixels: weight_sum,
    })
}

/// The per-pixel LDR-FLIP error map (values in [0, 1], row-major) of the tone-mapped images.
pub fn flip_error_map(test: &RgbImage, reference: &RgbImage, exposure: f32) -> Result<Vec<f32>, CompareError> {
    check_sizes(test, reference)?;
    let map = flip_map8(&test.to_srgb8(exposure), &reference.to_srgb8(exposure), test.width, test.height);
    Ok(map.into_iter().map(|v| v as f32).collect())
}

/// The FLIP error map coloured with the magma colour map: black where the images agree,
/// through purple and orange to pale yellow at error 1. Same size as the images.
pub fn flip_heatmap(test: &RgbImage, reference: &RgbImage, exposure: f32) -> Result<RgbImage8, CompareError> {
    let map = flip_error_map(test, reference, exposure)?;
    Ok(colorize(&map, test.width, test.height, 1.0))
}

/// The absolute difference of linear luminance (Rec. 709: 0.2126 R + 0.7152 G + 0.0722 B,
/// after × 2^exposure) coloured with magma: a difference of 0 is black, a difference of `scale`
/// or more is the bright end of the map. `scale` ≤ 0 or non-finite falls back to 1.
pub fn abs_error_heatmap(
    test: &RgbImage,
    reference: &RgbImage,
    exposure: f32,
    scale: f32,
) -> Result<RgbImage8, CompareError> {
    check_sizes(test, reference)?;
    let scale = if scale.is_finite() && scale > 0.0 { scale } else { 1.0 };
    let gain = exposure.exp2();
    let lum = |p: mirrorbake_core::glam::Vec3| 0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z;
    let diff: Vec<f32> =
        test.pixels.iter().zip(&reference.pixels).map(|(&a, &b)| (lum(a) - lum(b)).abs() * gain).collect();
    Ok(colorize(&diff, test.width, test.height, scale))
}

/// The magma colour map (FLIP's, from `nv-flip`) at `t` in [0, 1] (clamped; NaN is 0).
pub fn magma(t: f32) -> [u8; 3] {
    static LUT: OnceLock<Vec<u8>> = OnceLock::new();
    let lut = LUT.get_or_init(|| nv_flip::magma_lut().to_vec());
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let i = 3 * (t * 255.0).round() as usize;
    [lut[i], lut[i + 1], lut[i + 2]]
}

/// A horizontal colour bar of the magma map, error 0 at the left to 1 at the right, to print
/// beside a heatmap.
pub fn magma_colorbar(width: u32, height: u32) -> RgbImage8 {
    let row: Vec<u8> =
        (0..width).flat_map(|x| magma(if width > 1 { x as f32 / (width - 1) as f32 } else { 0.0 })).collect();
    RgbImage8 { width, height, data: row.repeat(height as usize) }
}

/// Coverage weights from a mask image as loaded (linear values, e.g. an EXR): the mean of its
/// three channels per pixel, clamped to [0, 1].
pub fn mask_from_image(mask: &RgbImage) -> Vec<f32> {
    mask.pixels.iter().map(|p| ((p.x + p.y + p.z) / 3.0).clamp(0.0, 1.0)).collect()
}

// ---------------------------------------------------------------------------------------------

fn check_sizes(test: &RgbImage, reference: &RgbImage) -> Result<(), CompareError> {
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err(CompareError::SizeMismatch {
            test_width: test.width,
            test_height: test.height,
            reference_width: reference.width,
            reference_height: reference.height,
        });
    }
    if test.width == 0 || test.height == 0 {
        return Err(CompareError::Empty { width: test.width, height: test.height });
    }
    Ok(())
}

fn mask_weights(mask: &[f32], width: u32, height: u32) -> Result<Vec<f64>, CompareError> {
    let expected = width as usize * height as usize;
    if mask.len() != expected {
        return Err(CompareError::MaskSize { mask_len: mask.len(), width, height, expected });
    }
    Ok(mask.iter().map(|&w| if w.is_finite() { w.clamp(0.0, 1.0) as f64 } else { 0.0 }).collect())
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Σ w·v / Σ w; the caller ensures Σ w > 0. Pixels of weight 0 are skipped, so a NaN there
/// cannot leak in.
fn weighted_mean(v: &[f64], w: &[f64]) -> f64 {
    let (num, den) = v.iter().zip(w).filter(|(_, &w)| w > 0.0).fold((0.0, 0.0), |(n, d), (&v, &w)| (n + w * v, d + w));
    num / den
}

fn psnr_from_mse(mse: f64) -> f64 {
    if mse <= 0.0 {
        return PSNR_CAP_DB;
    }
    (10.0 * (255.0 * 255.0 / mse).log10()).min(PSNR_CAP_DB)
}

/// LDR-FLIP of two interleaved 8-bit sRGB images of the same size.
fn flip_map8(test8: &[u8], ref8: &[u8], width: u32, height: u32) -> Vec<f64> {
    let reference = nv_flip::FlipImageRgb8::with_data(width, height, ref8);
    let test = nv_flip::FlipImageRgb8::with_data(width, height, test8);
    nv_flip::flip(reference, test, FLIP_PIXELS_PER_DEGREE).to_vec().into_iter().map(f64::from).collect()
}

fn colorize(values: &[f32], width: u32, height: u32, scale: f32) -> RgbImage8 {
    RgbImage8 { width, height, data: values.iter().flat_map(|&v| magma(v / scale)).collect() }
}

// ---------------------------------------------------------------------------------------------
// SSIM (Wang, Bovik, Sheikh, Simoncelli 2004, "Image quality assessment: from error visibility
// to structural similarity"), as their reference `ssim.m`: 11×11 Gaussian window with σ = 1.5,
// "valid" filtering (only windows wholly inside the image), the mean of the SSIM map.
//
// Written here rather than taken from a crate: `dssim` is AGPL and measures a different
// (multi-scale, Lab) quantity, and `image-compare` works on `image::GrayImage` through its own
// conventions (8×8 windows, rayon, its own C constants) and would pull its dependency tree in
// for ~40 lines of arithmetic. Images smaller than 11 pixels on a side use a window as large as
// the image's shorter side (the same Gaussian, truncated and renormalised).
// ---------------------------------------------------------------------------------------------

/// Luma (ITU-R BT.601, as MATLAB's `rgb2gray`) of interleaved 8-bit RGB, on the 0–255 scale.
fn luma8(rgb8: &[u8]) -> Vec<f64> {
    rgb8.chunks_exact(3).map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64).collect()
}

fn ssim_luma(a: &[f64], b: &[f64], width: usize, height: usize) -> f64 {
    // Build the normalised 1D Gaussian
    let size = SSIM_WINDOW.min(width).min(height);
    let centre = (size as f64 - 1.0) / 2.0;
    let mut kernel: Vec<f64> =
        (0..size).map(|i| (-((i as f64 - centre).powi(2)) / (2.0 * SSIM_SIGMA * SSIM_SIGMA)).exp()).collect();
    let total: f64 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);

    // Filter the local moments
    let filter = |img: &[f64]| filter_valid(img, width, height, &kernel);
    let mu_a = filter(a);
    let mu_b = filter(b);
    let aa = filter(&a.iter().map(|v| v * v).collect::<Vec<_>>());
    let bb = filter(&b.iter().map(|v| v * v).collect::<Vec<_>>());
    let ab = filter(&a.iter().zip(b).map(|(x, y)| x * y).collect::<Vec<_>>());

    // Average the SSIM map
    let n = mu_a.len();
    let sum: f64 = (0..n)
        .map(|i| {
            let (ma, mb) = (mu_a[i], mu_b[i]);
            let var_a = aa[i] - ma * ma;
            let var_b = bb[i] - mb * mb;
            let cov = ab[i] - ma * mb;
            ((2.0 * ma * mb + SSIM_C1) * (2.0 * cov + SSIM_C2))
                / ((ma * ma + mb * mb + SSIM_C1) * (var_a + var_b + SSIM_C2))
        })
        .sum();
    sum / n as f64
}

/// Separable "valid" correlation with a symmetric 1D kernel: output is
/// (width − k + 1) × (height − k + 1).
fn filter_valid(img: &[f64], width: usize, height: usize, kernel: &[f64]) -> Vec<f64> {
    let k = kernel.len();
    let (ow, oh) = (width + 1 - k, height + 1 - k);
    // Filter rows
    let mut rows = vec![0.0; ow * height];
    for y in 0..height {
        let src = &img[y * width..(y + 1) * width];
        for x in 0..ow {
            rows[y * ow + x] = kernel.iter().zip(&src[x..x + k]).map(|(w, v)| w * v).sum();
        }
    }
    // Filter columns
    let mut out = vec![0.0; ow * oh];
    for y in 0..oh {
        for (i, w) in kernel.iter().enumerate() {
            let src = &rows[(y + i) * ow..(y + i + 1) * ow];
            for (o, v) in out[y * ow..(y + 1) * ow].iter_mut().zip(src) {
                *o += w * v;
            }
        }
    }
    out
}
