//! `mirrorbake compare A B [--mask MASK] [--heatmap OUT.png]`: how far image A is from the
//! reference B, as one JSON line.

use anyhow::{Context, Result};
use mirrorbake_render::compare::{compare, flip_heatmap};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The image to judge (EXR, HDR, PNG, JPEG).
    pub test: PathBuf,
    /// The reference image, e.g. a `raytrace` render.
    pub reference: PathBuf,
    /// Coverage mask (PNG or EXR, first channel in [0, 1]): the masked metrics weigh pixels by it.
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// Write the FLIP error map, magma-coloured, to this PNG (`-`: standard output; the JSON line then goes to standard error).
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// Exposure in stops applied to both images before 8-bit tone mapping. Default: 0.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: f32,
    /// Exit with status 1 when the masked (else whole-image) PSNR is below this many dB.
    #[arg(long)]
    pub min_psnr: Option<f64>,
}

pub fn run(a: Args) -> Result<()> {
    if let Some(path) = &a.heatmap {
        mirrorbake_core::output::preflight(path).with_context(|| format!("{}: cannot write", path.display()))?;
    }
    let test = mirrorbake_assets::read_image(&a.test)?;
    let reference = mirrorbake_assets::read_image(&a.reference)?;
    let mask = match &a.mask {
        Some(p) => {
            let (w, h, m) = mirrorbake_assets::read_mask(p)?;
            if (w, h) != (reference.width, reference.height) {
                anyhow::bail!("{}: mask is {w}x{h} but {} is {}x{}", p.display(), a.reference.display(), reference.width, reference.height);
            }
            Some(m)
        }
        None => None,
    };
    let metrics = compare(&test, &reference, mask.as_deref(), a.exposure)
        .with_context(|| format!("comparing {} with {}", a.test.display(), a.reference.display()))?;
    if let Some(path) = &a.heatmap {
        let map = flip_heatmap(&test, &reference, a.exposure)?;
        mirrorbake_assets::write_png_rgb8(path, map.width, map.height, &map.data)?;
    }
    let line = serde_json::to_string(&metrics)?;
    match &a.heatmap {
        Some(path) => super::report(path, &line),
        None => println!("{line}"),
    }
    if let Some(min) = a.min_psnr {
        let psnr = metrics.psnr_masked_db.unwrap_or(metrics.psnr_db);
        if psnr < min {
            anyhow::bail!("PSNR {psnr:.2} dB is below --min-psnr {min}");
        }
    }
    Ok(())
}
