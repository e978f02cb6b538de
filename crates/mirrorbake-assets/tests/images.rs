//! Environment maps and image files: built-in maps, every reader and writer round trip, the
//! 2:1 rule, masks, and atomic writes.

use mirrorbake_assets::{
    load_env, read_image, read_mask, write_image, write_mask_png, write_png_rgb8, BUILTIN_ENVS, DEFAULT_ENV,
};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::image::{encode_srgb8, RgbImage};
use std::path::{Path, PathBuf};

fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

/// A small image with a spread of values: dark, mid, bright and HDR (> 1).
fn test_image(width: u32, height: u32, max: f32) -> RgbImage {
    let mut img = RgbImage::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let t = (y * width + x) as f32 / (width * height - 1) as f32;
            img.set(x, y, Vec3::new(t * max, (1.0 - t) * max, (t * 7.3).fract() * max));
        }
    }
    img
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

#[test]
fn builtin_envs_are_512_by_256_finite_and_non_negative() {
    assert!(BUILTIN_ENVS.contains(&DEFAULT_ENV));
    for name in BUILTIN_ENVS {
        let env = load_env(name).unwrap();
        assert_eq!((env.width(), env.height()), (512, 256), "{name}");
        assert!(env.texels().iter().all(|t| t.is_finite() && t.min_element() >= 0.0), "{name}");
        let mean = env.texels().iter().copied().sum::<Vec3>() / env.texels().len() as f32;
        assert!(mean.max_element() > 0.01, "{name} is black: {mean}");
        assert!(env.radiance(Vec3::Y).is_finite());
    }
}

#[test]
fn builtin_envs_equal_the_shared_files() {
    for name in BUILTIN_ENVS {
        let path = shared_dir().join(format!("assets/env/{name}.exr"));
        if !path.exists() {
            eprintln!("skipped: {} is absent", path.display());
            return;
        }
        let shared = load_env(path.to_str().unwrap()).unwrap();
        assert_eq!(shared.texels(), load_env(name).unwrap().texels(), "{name}");
    }
}

#[test]
fn unknown_env_name_lists_the_builtins() {
    let e = load_env("sunset").unwrap_err().to_string();
    assert!(e.contains("sunset") && e.contains("city") && e.contains("studio"), "{e}");
}

#[test]
fn exr_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.exr");
    let mut img = test_image(13, 7, 1000.0);
    img.set(0, 0, Vec3::new(1e-8, 65504.0 * 4.0, 0.1));
    write_image(&path, &img, 3.0).unwrap(); // the exposure does not touch EXR output
    assert_eq!(read_image(&path).unwrap(), img);
}

#[test]
fn png_round_trip_is_within_8_bit_quantisation() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.PNG");
    let img = test_image(16, 9, 1.0);
    write_image(&path, &img, 0.0).unwrap();
    let back = read_image(&path).unwrap();
    assert_eq!((back.width, back.height), (16, 9));
    for (a, b) in img.pixels.iter().zip(&back.pixels) {
        for c in 0..3 {
            // The 8-bit code survives exactly, so the linear value is within half a code
            assert_eq!(encode_srgb8(a[c]), encode_srgb8(b[c]), "{a} vs {b}");
        }
        assert!((*a - *b).abs().max_element() < 0.01, "{a} vs {b}");
    }
}

#[test]
fn png_exposure_doubles_per_stop() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = RgbImage::new(2, 1);
    img.set(0, 0, Vec3::splat(0.25));
    img.set(1, 0, Vec3::splat(4.0));
    let path = dir.path().join("exposed.png");
    write_image(&path, &img, 1.0).unwrap();
    let back = read_image(&path).unwrap();
    assert_eq!(encode_srgb8(back.get(0, 0).x), encode_srgb8(0.5));
    assert_eq!(back.get(1, 0), Vec3::ONE); // clamped
}

#[test]
fn png_rgb8_is_written_as_given() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rgb8.png");
    let rgb: Vec<u8> = (0..4 * 2 * 3).map(|i| (i * 10) as u8).collect();
    write_png_rgb8(&path, 4, 2, &rgb).unwrap();
    let back = read_image(&path).unwrap();
    let codes: Vec<u8> = back.pixels.iter().flat_map(|p| p.to_array().map(encode_srgb8)).collect();
    assert_eq!(codes, rgb);
    let e = write_png_rgb8(&path, 5, 2, &rgb).unwrap_err().to_string();
    assert!(e.contains("rgb8.png") && e.contains("24 bytes"), "{e}");
}

#[test]
fn env_maps_load_from_exr_hdr_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let img = test_image(8, 4, 5.0);
    let exr = dir.path().join("env.exr");
    write_image(&exr, &img, 0.0).unwrap();
    assert_eq!(load_env(exr.to_str().unwrap()).unwrap().texels(), img.pixels.as_slice());

    // Radiance HDR: RGBE keeps about 1 % relative precision
    let hdr = dir.path().join("env.hdr");
    let mut bytes = Vec::new();
    let rgb: Vec<image::Rgb<f32>> = img.pixels.iter().map(|p| image::Rgb(p.to_array())).collect();
    image::codecs::hdr::HdrEncoder::new(&mut bytes).encode(&rgb, 8, 4).unwrap();
    std::fs::write(&hdr, bytes).unwrap();
    let env = load_env(hdr.to_str().unwrap()).unwrap();
    for (a, b) in img.pixels.iter().zip(env.texels()) {
        assert!((*a - *b).abs().max_element() <= 0.01 * a.max_element() + 1e-3, "{a} vs {b}");
    }

    // 8-bit PNG: decoded from sRGB
    let png = dir.path().join("env.png");
    write_png_rgb8(&png, 8, 4, &[188; 8 * 4 * 3]).unwrap();
    let env = load_env(png.to_str().unwrap()).unwrap();
    let expected = mirrorbake_core::image::decode_srgb8(188);
    assert!((expected - 0.5).abs() < 0.005);
    assert!(env.texels().iter().all(|t| *t == Vec3::splat(expected)), "{}", env.texels()[0]);
}

#[test]
fn env_that_is_not_two_to_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("square.exr");
    write_image(&path, &test_image(10, 10, 1.0), 0.0).unwrap();
    let e = load_env(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(e.contains("square.exr") && e.contains("10×10") && e.contains("2 × height"), "{e}");
}

#[test]
fn bad_image_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("junk.exr");
    std::fs::write(&garbage, b"not an exr at all").unwrap();
    for (path, what) in [
        (garbage.clone(), "junk.exr"),
        (dir.path().join("absent.png"), "cannot read"),
        (dir.path().join("picture.bmp"), "unknown file type"),
    ] {
        let e = read_image(&path).unwrap_err().to_string();
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(e.contains(name) && e.contains(what), "{e}");
        let e = load_env(path.to_str().unwrap()).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(what), "{e}");
    }
    let e = read_mask(&garbage).unwrap_err().to_string();
    assert!(e.contains("junk.exr"), "{e}");
    let e = write_image(&dir.path().join("out.tiff"), &RgbImage::new(1, 1), 0.0).unwrap_err().to_string();
    assert!(e.contains("out.tiff") && e.contains("unknown file type"), "{e}");
}

#[test]
fn masks_round_trip_through_png_and_exr() {
    let dir = tempfile::tempdir().unwrap();
    let values: Vec<f32> = (0..12).map(|i| i as f32 / 11.0).collect();
    let png = dir.path().join("mask.png");
    write_mask_png(&png, 4, 3, &values).unwrap();
    let (w, h, back) = read_mask(&png).unwrap();
    assert_eq!((w, h), (4, 3));
    for (a, b) in values.iter().zip(&back) {
        assert!((a - b).abs() <= 0.5 / 255.0 + 1e-6, "{a} vs {b}");
    }
    // EXR: the first channel (B, alphabetically, for an RGB file), clamped to [0, 1]
    let exr = dir.path().join("mask.exr");
    let mut img = RgbImage::new(2, 1);
    img.set(0, 0, Vec3::new(0.0, 0.0, 0.25));
    img.set(1, 0, Vec3::new(0.0, 0.0, 3.0));
    write_image(&exr, &img, 0.0).unwrap();
    assert_eq!(read_mask(&exr).unwrap(), (2, 1, vec![0.25, 1.0]));
}

#[test]
fn reference_masks_and_images_load() {
    let dir = shared_dir().join("reference");
    let (mask, image) = (dir.join("teapot_studio_k1_mask.exr"), dir.join("teapot_studio_k1.exr"));
    if !mask.exists() || !image.exists() {
        eprintln!("skipped: {} is absent", dir.display());
        return;
    }
    let (w, h, values) = read_mask(&mask).unwrap();
    let img = read_image(&image).unwrap();
    assert_eq!((w, h), (img.width, img.height));
    assert!(values.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(values.contains(&0.0) && values.contains(&1.0), "a mask covers part of the image");
    assert!(img.pixels.iter().all(|p| p.is_finite()));
}

#[test]
fn writes_are_atomic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame.png");
    let img = test_image(4, 4, 1.0);
    write_image(&path, &img, 0.0).unwrap();
    write_image(&path, &img, -1.0).unwrap(); // overwrite
    write_image(&dir.path().join("frame.exr"), &img, 0.0).unwrap();
    write_mask_png(&dir.path().join("mask.png"), 4, 4, &[0.5; 16]).unwrap();
    // No temporary file is left behind
    assert_eq!(names_in(dir.path()), ["frame.exr", "frame.png", "mask.png"]);

    // A failed write keeps the old file: bad input is refused before anything is written ...
    let old = std::fs::read(&path).unwrap();
    assert!(write_png_rgb8(&path, 4, 4, &[0; 5]).is_err());
    assert!(write_mask_png(&path, 4, 4, &[0.0; 3]).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), old);
    // ... and a failed rename (onto a non-empty directory) removes its temporary file
    let blocker = dir.path().join("blocker.png");
    std::fs::create_dir(&blocker).unwrap();
    std::fs::write(blocker.join("keep"), b"x").unwrap();
    let e = write_image(&blocker, &img, 0.0).unwrap_err().to_string();
    assert!(e.contains("blocker.png") && e.contains("cannot write"), "{e}");
    assert_eq!(names_in(dir.path()), ["blocker.png", "frame.exr", "frame.png", "mask.png"]);
    assert_eq!(names_in(&blocker), ["keep"]);

    // A missing directory is an error naming the file, and creates nothing
    let missing = dir.path().join("no/such/dir/out.exr");
    let e = write_image(&missing, &img, 0.0).unwrap_err().to_string();
    assert!(e.contains("out.exr") && e.contains("cannot write"), "{e}");
    assert!(!dir.path().join("no").exists());
}
