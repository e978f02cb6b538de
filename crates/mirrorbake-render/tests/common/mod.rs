//! What the tests against `../shared/reference` share: finding the folder, and the 2 × 2 box
//! that brings a render to half the reference's resolution.
#![allow(dead_code)]

use mirrorbake_core::image::RgbImage;
use std::path::PathBuf;

/// `../shared` when it holds `reference/FILE`, else `None` after saying the test is skipped.
pub fn shared(file: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared");
    if p.join("reference").join(file).exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found (the shared reference renders)", p.join("reference").join(file).display());
        None
    }
}

/// The mean of each 2 × 2 block: the same box filter over the same pixel area as a render at
/// half the resolution.
pub fn downsample2(img: &RgbImage) -> RgbImage {
    let mut out = RgbImage::new(img.width / 2, img.height / 2);
    for y in 0..out.height {
        for x in 0..out.width {
            let s = img.get(2 * x, 2 * y) + img.get(2 * x + 1, 2 * y) + img.get(2 * x, 2 * y + 1) + img.get(2 * x + 1, 2 * y + 1);
            out.set(x, y, s * 0.25);
        }
    }
    out
}
