//! Image comparison, figures and plots: closed forms and known answers.

use mirrorbake_core::glam::Vec3;
use mirrorbake_core::image::{decode_srgb8, RgbImage};
use mirrorbake_render::compare::{
    abs_error_heatmap, compare, flip_error_map, flip_heatmap, magma, magma_colorbar, CompareError, PSNR_CAP_DB,
};
use mirrorbake_render::figure::{
    from_png_bytes, grid, side_by_side, to_base64_png, to_png_bytes, FigureStyle, LabelPosition, RgbImage8,
};
use mirrorbake_render::plot::{line_plot, plot, scatter_plot, PlotOptions, Series, PALETTE};

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// A linear image whose 8-bit tone mapping (exposure 0) is exactly `codes(x, y)`.
fn from_codes(width: u32, height: u32, codes: impl Fn(u32, u32) -> [u8; 3]) -> RgbImage {
    let mut img = RgbImage::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let c = codes(x, y);
            img.set(x, y, Vec3::new(decode_srgb8(c[0]), decode_srgb8(c[1]), decode_srgb8(c[2])));
        }
    }
    img
}

/// A textured test pattern with codes in [40, 200]: smooth gradients plus a checker.
fn pattern(x: u32, y: u32) -> [u8; 3] {
    let checker = if (x / 8 + y / 8) % 2 == 0 { 30 } else { 0 };
    [(40 + x * 2 % 100 + checker) as u8, (60 + y * 3 % 110 + checker) as u8, (40 + (x + y) % 130) as u8]
}

/// Deterministic noise in [−1, 1] (a hash of the pixel and channel).
fn noise(x: u32, y: u32, c: u32) -> f64 {
    let mut h =
        (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ c as u64;
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h % 20_001) as f64 / 10_000.0 - 1.0
}

fn noisy(amplitude: f64) -> impl Fn(u32, u32) -> [u8; 3] {
    move |x, y| {
        let p = pattern(x, y);
        [0, 1, 2].map(|c| (p[c] as f64 + amplitude * noise(x, y, c as u32)).round().clamp(0.0, 255.0) as u8)
    }
}

fn offset(d: u8) -> impl Fn(u32, u32) -> [u8; 3] {
    move |x, y| pattern(x, y).map(|v| v + d)
}

fn brightness(img: &RgbImage8, x0: u32, x1: u32) -> f64 {
    let mut sum = 0.0;
    for y in 0..img.height {
        for x in x0..x1 {
            sum += img.get(x, y).iter().map(|&v| v as f64).sum::<f64>();
        }
    }
    sum / ((x1 - x0) * img.height) as f64
}

const W: u32 = 64;
const H: u32 = 48;

// ---------------------------------------------------------------------------------------------
// Metrics
// ---------------------------------------------------------------------------------------------

#[test]
fn test01_identical_images_give_psnr_cap_ssim_one_flip_zero() {
    let a = from_codes(W, H, pattern);
    let mask = vec![1.0; (W * H) as usize];
    let m = compare(&a, &a.clone(), Some(&mask), 0.0).unwrap();
    assert_eq!(m.psnr_db, PSNR_CAP_DB);
    assert_eq!(m.psnr_masked_db, Some(PSNR_CAP_DB));
    assert_eq!(m.ssim, 1.0);
    assert_eq!(m.flip, 0.0);
    assert_eq!(m.flip_masked, Some(0.0));
    assert_eq!(m.mean_rel_error_masked, Some(0.0));
    assert_eq!(m.pixels, (W * H) as u64);
    assert_eq!(m.masked_pixels, Some((W * H) as f64));
}

#[test]
fn test02_constant_offset_gives_closed_form_psnr() {
    let reference = from_codes(W, H, pattern);
    for d in [1u8, 3, 10, 50] {
        let test = from_codes(W, H, offset(d));
        let m = compare(&test, &reference, None, 0.0).unwrap();
        let expected = 20.0 * (255.0 / d as f64).log10();
        assert!((m.psnr_db - expected).abs() < 1e-9, "d = {d}: {} dB, expected {expected}", m.psnr_db);
        assert_eq!(m.psnr_masked_db, None);
        assert_eq!(m.masked_pixels, None);
    }
}

#[test]
fn test03_exposure_applies_before_tone_mapping() {
    // One stop down on both: 2× the radiance at exposure −1 maps to the same codes
    let reference = from_codes(W, H, pattern);
    let test = from_codes(W, H, offset(5));
    let double = |img: &RgbImage| RgbImage { pixels: img.pixels.iter().map(|p| *p * 2.0).collect(), ..img.clone() };
    let m0 = compare(&test, &reference, None, 0.0).unwrap();
    let m1 = compare(&double(&test), &double(&reference), None, -1.0).unwrap();
    assert!((m0.psnr_db - m1.psnr_db).abs() < 1e-9);
    assert!((m0.flip - m1.flip).abs() < 1e-6);
}

#[test]
fn test04_masked_psnr_only_sees_masked_pixels() {
    let reference = from_codes(W, H, pattern);
    let inside = |x: u32, _y: u32| x < W / 2;
    let mask: Vec<f32> = (0..W * H).map(|i| if inside(i % W, i / W) { 1.0 } else { 0.0 }).collect();

    // Offset of 4 codes inside the mask; outside, either the same offset or garbage
    let clean = from_codes(W, H, offset(4));
    let corrupt = from_codes(W, H, |x, y| if inside(x, y) { offset(4)(x, y) } else { [255, 0, 255] });
    let expected = 20.0 * (255.0f64 / 4.0).log10();
    let m_clean = compare(&clean, &reference, Some(&mask), 0.0).unwrap();
    let m_corrupt = compare(&corrupt, &reference, Some(&mask), 0.0).unwrap();
    assert!((m_clean.psnr_masked_db.unwrap() - expected).abs() < 1e-9);
    assert!((m_corrupt.psnr_masked_db.unwrap() - expected).abs() < 1e-9);
    assert!(m_corrupt.psnr_db < m_clean.psnr_db - 10.0, "the corruption shows in the full-image PSNR");
    assert!(m_corrupt.flip_masked.unwrap() < m_corrupt.flip);
    assert_eq!(m_corrupt.masked_pixels, Some((W * H / 2) as f64));
}

#[test]
fn test05_mask_weights_count_fractionally() {
    // Two pixels: error of 10 codes (weight 1) and 20 codes (weight 0.5), a third of weight 0
    let reference = from_codes(3, 1, |_, _| [100, 100, 100]);
    let test = from_codes(3, 1, |x, _| [[110; 3], [120; 3], [0; 3]][x as usize]);
    let m = compare(&test, &reference, Some(&[1.0, 0.5, 0.0]), 0.0).unwrap();
    let mse = (1.0 * 100.0 + 0.5 * 400.0) / 1.5;
    let expected = 10.0 * (255.0f64 * 255.0 / mse).log10();
    assert!((m.psnr_masked_db.unwrap() - expected).abs() < 1e-9);
    assert_eq!(m.masked_pixels, Some(1.5));

    // A mask of only zeros covers nothing
    let m = compare(&test, &reference, Some(&[0.0, 0.0, 0.0]), 0.0).unwrap();
    assert_eq!((m.psnr_masked_db, m.flip_masked, m.mean_rel_error_masked), (None, None, None));
    assert_eq!(m.masked_pixels, Some(0.0));
}

#[test]
fn test06_ssim_decreases_with_noise_and_is_symmetric() {
    let reference = from_codes(W, H, pattern);
    let mut last = 1.0;
    for amplitude in [2.0, 10.0, 30.0, 80.0] {
        let test = from_codes(W, H, noisy(amplitude));
        let ab = compare(&test, &reference, None, 0.0).unwrap().ssim;
        let ba = compare(&reference, &test, None, 0.0).unwrap().ssim;
        assert!(ab < last, "noise {amplitude}: SSIM {ab} not below {last}");
        assert!((ab - ba).abs() < 1e-12, "SSIM not symmetric: {ab} vs {ba}");
        last = ab;
    }
    assert!(last < 0.7, "heavy noise still gives SSIM {last}");
}

#[test]
fn test07_ssim_works_on_images_smaller_than_its_window() {
    let reference = from_codes(5, 4, pattern);
    let test = from_codes(5, 4, noisy(40.0));
    assert_eq!(compare(&reference, &reference, None, 0.0).unwrap().ssim, 1.0);
    let s = compare(&test, &reference, None, 0.0).unwrap().ssim;
    assert!(s.is_finite() && s < 1.0);
}

#[test]
fn test08_ssim_matches_scikit_image() {
    // Golden values from scikit-image 0.26 on the same 8-bit images:
    //   luma = rgb @ [0.299, 0.587, 0.114]
    //   structural_similarity(luma_t, luma_r, gaussian_weights=True, sigma=1.5,
    //                         use_sample_covariance=False, data_range=255)
    //   peak_signal_noise_ratio(rgb_r, rgb_t, data_range=255)
    let r = |x: u32, y: u32, c: u32| ((x * (3 + c) + y * 5 + (x * y * (7 + c)) % 53) % 256) as u8;
    let t =
        |x: u32, y: u32, c: u32| (r(x, y, c) as i32 + ((x * 31 + y * 17 + c * 5) % 9) as i32 - 4).clamp(0, 255) as u8;
    let reference = from_codes(97, 61, |x, y| [0, 1, 2].map(|c| r(x, y, c)));
    let test = from_codes(97, 61, |x, y| [0, 1, 2].map(|c| t(x, y, c)));
    let m = compare(&test, &reference, None, 0.0).unwrap();
    assert!((m.ssim - 0.997_770_106_489).abs() < 1e-9, "SSIM {}", m.ssim);
    assert!((m.psnr_db - 39.935_720_135_716).abs() < 1e-9, "PSNR {}", m.psnr_db);
}

#[test]
fn test09_flip_grows_with_a_larger_difference() {
    let reference = from_codes(W, H, pattern);
    let flips: Vec<f64> = [2u8, 10, 40]
        .iter()
        .map(|&d| compare(&from_codes(W, H, offset(d)), &reference, None, 0.0).unwrap().flip)
        .collect();
    assert!(flips[0] > 0.0);
    assert!(flips[0] < flips[1] && flips[1] < flips[2], "{flips:?}");
    assert!(flips[2] <= 1.0);
}

#[test]
fn test10_mean_relative_error_closed_form() {
    // |a − b| / (|b| + 0.01), averaged over channels, b the reference
    let reference = RgbImage { width: 2, height: 1, pixels: vec![Vec3::new(0.49, 0.99, 0.09), Vec3::splat(1.0)] };
    let test = RgbImage { width: 2, height: 1, pixels: vec![Vec3::new(0.59, 0.99, 0.0), Vec3::splat(f32::NAN)] };
    let m = compare(&test, &reference, Some(&[1.0, 0.0]), 0.0).unwrap();
    let expected = (0.1 / 0.5 + 0.0 + 0.09 / 0.1) / 3.0;
    let got = m.mean_rel_error_masked.unwrap();
    assert!((got - expected).abs() < 1e-6, "{got} vs {expected}");

    // Swapping test and reference changes the denominator
    let swapped = compare(&reference, &test, Some(&[1.0, 0.0]), 0.0).unwrap().mean_rel_error_masked.unwrap();
    let expected_swapped = (0.1 / 0.6 + 0.0 + 0.09 / 0.01) / 3.0;
    assert!((swapped - expected_swapped).abs() < 1e-5, "{swapped} vs {expected_swapped}");

    // Exposure does not touch it
    let m2 = compare(&test, &reference, Some(&[1.0, 0.0]), 3.0).unwrap();
    assert_eq!(m2.mean_rel_error_masked, m.mean_rel_error_masked);
}

#[test]
fn test11_size_mismatches_are_errors_naming_both_sizes() {
    let a = RgbImage::new(4, 3);
    let b = RgbImage::new(3, 4);
    let err = compare(&a, &b, None, 0.0).unwrap_err();
    assert_eq!(
        err,
        CompareError::SizeMismatch { test_width: 4, test_height: 3, reference_width: 3, reference_height: 4 }
    );
    let msg = err.to_string();
    assert!(msg.contains("4x3") && msg.contains("3x4"), "{msg}");
    assert!(flip_heatmap(&a, &b, 0.0).is_err());
    assert!(abs_error_heatmap(&a, &b, 0.0, 1.0).is_err());
    assert!(flip_error_map(&a, &b, 0.0).is_err());

    let err = compare(&a, &a, Some(&[1.0; 11]), 0.0).unwrap_err();
    assert!(matches!(err, CompareError::MaskSize { mask_len: 11, expected: 12, .. }), "{err:?}");

    let empty = RgbImage::new(0, 5);
    assert!(matches!(compare(&empty, &empty, None, 0.0), Err(CompareError::Empty { .. })));
}

#[test]
fn test12_metrics_serialise_with_finite_psnr() {
    let a = from_codes(W, H, pattern);
    let json = serde_json::to_value(compare(&a, &a, None, 0.0).unwrap()).unwrap();
    assert_eq!(json["psnr_db"], serde_json::json!(PSNR_CAP_DB));
    assert!(json["psnr_masked_db"].is_null());
    assert_eq!(json["pixels"], serde_json::json!(W * H));
}

// ---------------------------------------------------------------------------------------------
// Heatmaps
// ---------------------------------------------------------------------------------------------

#[test]
fn test13_flip_heatmap_is_image_sized_and_dark_where_images_agree() {
    let reference = from_codes(W, H, pattern);
    let test = from_codes(W, H, |x, y| if x < W / 2 { pattern(x, y) } else { noisy(60.0)(x, y) });
    let heat = flip_heatmap(&test, &reference, 0.0).unwrap();
    assert_eq!((heat.width, heat.height, heat.data.len()), (W, H, (3 * W * H) as usize));
    // FLIP's filters spread the error a few pixels: look away from the boundary
    let agree = brightness(&heat, 0, W / 2 - 12);
    let differ = brightness(&heat, W / 2 + 4, W);
    assert!(agree + 50.0 < differ, "agree {agree}, differ {differ}");
    assert_eq!(heat.get(0, 0), magma(0.0));
    assert_eq!(magma(0.0), [0, 0, 4], "magma starts near black");
}

#[test]
fn test14_abs_error_heatmap_uses_the_stated_scale() {
    let reference = RgbImage { width: 3, height: 1, pixels: vec![Vec3::splat(0.5); 3] };
    let test = RgbImage { width: 3, height: 1, pixels: vec![Vec3::splat(0.5), Vec3::splat(0.7), Vec3::splat(2.0)] };
    let heat = abs_error_heatmap(&test, &reference, 0.0, 0.5).unwrap();
    assert_eq!(heat.get(0, 0), magma(0.0));
    assert_eq!(heat.get(1, 0), magma(0.4));
    assert_eq!(heat.get(2, 0), magma(1.0), "differences past the scale saturate");

    let bar = magma_colorbar(256, 3);
    assert_eq!((bar.width, bar.height), (256, 3));
    assert_eq!((bar.get(0, 2), bar.get(102, 1), bar.get(255, 0)), (magma(0.0), magma(0.4), magma(1.0)));
}

// ---------------------------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------------------------

#[test]
fn test15_side_by_side_size_and_labels() {
    let a = RgbImage8::filled(40, 30, [0, 0, 0]);
    let b = RgbImage8::filled(50, 20, [10, 200, 10]);
    let style = FigureStyle::default();
    let fig = side_by_side(&[("envmap", &a), ("ours", &b)], &style);
    let strip = style.label_strip_height();
    assert_eq!((fig.width, fig.height), (40 + style.gap + 50, 30 + strip));
    assert_eq!(fig.data.len(), (3 * fig.width * fig.height) as usize);

    // The panels are copied as they are
    assert_eq!(fig.get(5, 5), [0, 0, 0]);
    assert_eq!(fig.get(40 + style.gap + 49, 19), [10, 200, 10]);

    // Each label strip has white text on a dark background
    let bright_in = |x0: u32, x1: u32| {
        (30..fig.height).flat_map(|y| (x0..x1).map(move |x| (x, y))).filter(|&(x, y)| fig.get(x, y) == [255; 3]).count()
    };
    assert!(bright_in(0, 40) > 20, "no label under panel 1");
    assert!(bright_in(40 + style.gap, fig.width) > 20, "no label under panel 2");
    assert_eq!(fig.get(0, fig.height - 1), style.background);

    // Labels above instead
    let above = FigureStyle { label_position: LabelPosition::Above, ..FigureStyle::default() };
    let fig = side_by_side(&[("envmap", &a)], &above);
    assert_eq!(fig.get(5, strip + 5), [0, 0, 0]);
    assert!((0..strip).any(|y| (0..40).any(|x| fig.get(x, y) == [255; 3])));
}

#[test]
fn test16_grid_size() {
    let a = RgbImage8::filled(20, 10, [255, 0, 0]);
    let b = RgbImage8::filled(30, 15, [0, 0, 255]);
    let style = FigureStyle::default();
    let fig = grid(&[vec![("a", &a), ("b", &b)], vec![("b", &b)]], &style);
    let strip = style.label_strip_height();
    assert_eq!(fig.width, 30 + style.gap + 30);
    assert_eq!(fig.height, (15 + strip) + style.gap + (15 + strip));
}

#[test]
fn test17_png_bytes_decode_back_to_the_same_pixels() {
    let img = from_codes(W, H, pattern);
    let img8 = RgbImage8::from_linear(&img, 0.0);
    assert_eq!(img8.data, img.to_srgb8(0.0));
    let png = to_png_bytes(&img8);
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(from_png_bytes(&png).unwrap(), img8);
    assert!(to_base64_png(&img8).starts_with("iVBORw0KGgo"), "base64 of the PNG signature");
}

// ---------------------------------------------------------------------------------------------
// Plots
// ---------------------------------------------------------------------------------------------

fn has_color(img: &RgbImage8, color: [u8; 3]) -> bool {
    img.data.chunks_exact(3).any(|p| p == color)
}

#[test]
fn test18_plot_has_the_requested_size_and_is_not_blank() {
    let series = [
        Series { label: "table-vertex".into(), points: vec![(1.0, 20.0), (10.0, 25.0), (100.0, 27.0)] },
        Series { label: "table-pixel".into(), points: vec![(1.0, 30.0), (10.0, 38.0), (1000.0, 45.0)] },
    ];
    let img = scatter_plot("PSNR vs samples", "samples", "PSNR (dB)", &series, true);
    assert_eq!((img.width, img.height), (800, 500));
    assert!(has_color(&img, PALETTE[0]) && has_color(&img, PALETTE[1]), "each series has its colour");
    let dark = img.data.chunks_exact(3).filter(|p| p.iter().all(|&v| v < 60)).count();
    assert!(dark > 500, "axes and text are drawn ({dark} dark pixels)");

    let options = PlotOptions { width: 320, height: 200, lines: true, log_y: true, ..PlotOptions::default() };
    let small = plot("", "x", "y", &series, &options);
    assert_eq!((small.width, small.height), (320, 200));
    assert!(has_color(&small, PALETTE[1]));

    let lines = line_plot("t", "x", "y", &series, false);
    assert!(has_color(&lines, PALETTE[0]));

    // Without labels there is no legend: the colours come from the data alone
    let unlabelled: Vec<Series> = series.iter().map(|s| Series { label: String::new(), ..s.clone() }).collect();
    let img = scatter_plot("", "", "", &unlabelled, false);
    assert!(has_color(&img, PALETTE[0]) && has_color(&img, PALETTE[1]), "each series has its colour");
}

#[test]
fn test19_plot_copes_with_degenerate_data() {
    let cases = [
        vec![],
        vec![Series { label: "one".into(), points: vec![(3.0, 3.0)] }],
        vec![Series { label: "bad".into(), points: vec![(f64::NAN, 1.0), (-1.0, f64::INFINITY), (0.0, 0.0)] }],
    ];
    for series in &cases {
        for log_x in [false, true] {
            let img = scatter_plot("degenerate", "x", "y", series, log_x);
            assert_eq!((img.width, img.height), (800, 500));
        }
    }
}
