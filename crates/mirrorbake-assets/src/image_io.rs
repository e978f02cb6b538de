//! Image files: linear RGB in ([`read_image`]: EXR and Radiance HDR as stored, PNG/JPEG decoded
//! from sRGB), coverage masks ([`read_mask`]), and output by extension ([`write_image`]: `.png`
//! tone-mapped with SPEC's `linear × 2^exposure`, clamp, sRGB; `.exr` linear f32, lossless ZIP).
//! Every write goes through [`mirrorbake_core::output::write_output`]: the bytes are encoded in
//! memory, then written to a temporary file in the target's directory and renamed over the
//! target (a failed write leaves the old file intact), or written through to standard output
//! (`-`), a device or a FIFO.

use crate::error::{extension, read_bytes, AssetError};
use exr::prelude::{self as exrp, ReadChannels, ReadLayers, WritableImage};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::image::{decode_srgb8, RgbImage};
use mirrorbake_core::table::format::write_atomic;
use std::io::Cursor;
use std::path::Path;

/// Reads a linear-RGB image: `.exr` (R, G, B channels, any type, alpha ignored), `.hdr`
/// (Radiance), `.png`/`.jpg`/`.jpeg` (8- or 16-bit, decoded from sRGB to linear).
///
/// # Errors
/// If the file cannot be read or decoded, or its extension is none of these.
pub fn read_image(path: &Path) -> Result<RgbImage, AssetError> {
    let file = path.display().to_string();
    match extension(path).as_str() {
        "exr" => decode_exr_rgb(&file, &read_bytes(path)?),
        "hdr" => decode_hdr(&file, &read_bytes(path)?),
        "png" | "jpg" | "jpeg" => decode_srgb(&file, &read_bytes(path)?),
        ext => Err(AssetError::UnknownFormat { file, extension: ext.to_string(), expected: ".exr, .hdr, .png, .jpg" }),
    }
}

/// Reads a coverage mask as `(width, height, values)`, row-major from the top, values in [0, 1]
/// (clamped): a `.png`'s first channel / 255 (or / 65535 for 16-bit), an `.exr`'s first channel
/// in the file's (alphabetical) channel order, e.g. `Y` for the reference masks.
///
/// # Errors
/// If the file cannot be read or decoded, or its extension is neither.
pub fn read_mask(path: &Path) -> Result<(u32, u32, Vec<f32>), AssetError> {
    let file = path.display().to_string();
    let (w, h, values) = match extension(path).as_str() {
        "exr" => {
            let bytes = read_bytes(path)?;
            check_exr_header(&file, &bytes)?;
            let image = exrp::read()
                .no_deep_data()
                .largest_resolution_level()
                .all_channels()
                .first_valid_layer()
                .all_attributes()
                .from_buffered(Cursor::new(bytes))
                .map_err(|e| AssetError::parse(&file, format!("not a valid EXR file: {e}")))?;
            let layer = image.layer_data;
            let size = layer.size;
            let channel = layer.channel_data.list.first().ok_or_else(|| AssetError::parse(&file, "EXR has no channels"))?;
            let values = channel.sample_data.values_as_f32().collect::<Vec<f32>>();
            (size.0 as u32, size.1 as u32, values)
        }
        "png" => {
            let img = limited_decode(&file, &read_bytes(path)?, Some(image::ImageFormat::Png), "PNG file")?;
            let (w, h) = (img.width(), img.height());
            let values = match img {
                image::DynamicImage::ImageLuma16(_)
                | image::DynamicImage::ImageLumaA16(_)
                | image::DynamicImage::ImageRgb16(_)
                | image::DynamicImage::ImageRgba16(_) => {
                    img.to_rgb16().pixels().map(|p| p.0[0] as f32 / 65535.0).collect()
                }
                _ => img.to_rgb8().pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
            };
            (w, h, values)
        }
        ext => return Err(AssetError::UnknownFormat { file, extension: ext.to_string(), expected: ".exr, .png" }),
    };
    Ok((w, h, values.into_iter().map(|v| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }).collect()))
}

/// Writes `img` by extension: `.png` → 8-bit sRGB after `× 2^exposure_stops` and clamping
/// ([`RgbImage::to_srgb8`]); `.exr` → linear 32-bit float R, G, B, ZIP-compressed (lossless;
/// the exposure is not applied). Atomic (see the module docs).
///
/// # Errors
/// If the extension is neither, or the file cannot be written.
pub fn write_image(path: &Path, img: &RgbImage, exposure_stops: f32) -> Result<(), AssetError> {
    let file = path.display().to_string();
    let bytes = match output_image_format(path)? {
        ImageFormat::Png => encode_png_rgb8(&file, img.width, img.height, &img.to_srgb8(exposure_stops))?,
        ImageFormat::Exr => encode_exr_rgb(&file, img)?,
    };
    write_file(path, &bytes)
}

/// The formats [`write_image`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Exr,
}

/// What [`write_image`] writes to `path`: by extension (`.png`, `.exr`); a stream without one
/// (`-` for standard output, `/dev/stdout`, a device, a FIFO) gets PNG.
///
/// # Errors
/// Any other extension on a file, or a directory (see [`mirrorbake_core::output::classify`]).
pub fn output_image_format(path: &Path) -> Result<ImageFormat, AssetError> {
    let file = path.display().to_string();
    match extension(path).as_str() {
        "png" => Ok(ImageFormat::Png),
        "exr" => Ok(ImageFormat::Exr),
        ext => {
            let target = mirrorbake_core::output::classify(path).map_err(|source| AssetError::Write { file: file.clone(), source })?;
            if ext.is_empty() && target.is_stream() {
                Ok(ImageFormat::Png)
            } else {
                Err(AssetError::UnknownFormat { file, extension: ext.to_string(), expected: ".png, .exr (or no extension for a stream such as - or /dev/stdout: PNG)" })
            }
        }
    }
}

/// Writes an already 8-bit, interleaved RGB picture (`width × height × 3` bytes) as PNG, atomically.
///
/// # Errors
/// If `rgb` has the wrong length or the file cannot be written.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), AssetError> {
    let file = path.display().to_string();
    let bytes = encode_png_rgb8(&file, width, height, rgb)?;
    write_file(path, &bytes)
}

/// Writes a coverage mask (values in [0, 1], clamped, row-major) as an 8-bit grey PNG, atomically.
///
/// # Errors
/// If `values.len() != width × height` or the file cannot be written.
pub fn write_mask_png(path: &Path, width: u32, height: u32, values: &[f32]) -> Result<(), AssetError> {
    let file = path.display().to_string();
    if values.len() != width as usize * height as usize {
        return Err(AssetError::Encode { file, reason: format!("{} values for a {width}×{height} mask", values.len()) });
    }
    let grey: Vec<u8> = values.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8).collect();
    let mut bytes = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut bytes),
        &grey,
        width,
        height,
        image::ExtendedColorType::L8,
    )
    .map_err(|e| AssetError::Encode { file, reason: e.to_string() })?;
    write_file(path, &bytes)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), AssetError> {
    write_atomic(path, bytes).map_err(|source| AssetError::Write { file: path.display().to_string(), source })
}

fn encode_png_rgb8(file: &str, width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, AssetError> {
    if rgb.len() != width as usize * height as usize * 3 {
        return Err(AssetError::Encode {
            file: file.to_string(),
            reason: format!("{} bytes for a {width}×{height} RGB picture", rgb.len()),
        });
    }
    let mut bytes = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut bytes),
        rgb,
        width,
        height,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| AssetError::Encode { file: file.to_string(), reason: e.to_string() })?;
    Ok(bytes)
}

fn encode_exr_rgb(file: &str, img: &RgbImage) -> Result<Vec<u8>, AssetError> {
    let w = img.width as usize;
    let channels = exrp::SpecificChannels::rgb(|exrp::Vec2(x, y): exrp::Vec2<usize>| {
        let p = img.pixels[y * w + x];
        (p.x, p.y, p.z)
    });
    let layer = exrp::Layer::new(
        (w, img.height as usize),
        exrp::LayerAttributes::default(),
        exrp::Encoding::SMALL_LOSSLESS,
        channels,
    );
    let mut bytes = Cursor::new(Vec::new());
    exrp::Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| AssetError::Encode { file: file.to_string(), reason: e.to_string() })?;
    Ok(bytes.into_inner())
}

/// Decodes an RGB(A) EXR from memory (any sample type and lossless or lossy compression the `exr`
/// crate supports), alpha dropped.
pub(crate) fn decode_exr_rgb(file: &str, bytes: &[u8]) -> Result<RgbImage, AssetError> {
    check_exr_header(file, bytes)?;
    let image = exrp::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| RgbImage::new(resolution.width() as u32, resolution.height() as u32),
            |img: &mut RgbImage, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                img.set(pos.x() as u32, pos.y() as u32, Vec3::new(r, g, b))
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| AssetError::parse(file, format!("not a readable RGB EXR file: {e}")))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// Before the `exr` crate allocates a layer: every layer within the image limit, and the file
/// long enough for the offset tables its headers promise (8 bytes per chunk).
fn check_exr_header(file: &str, bytes: &[u8]) -> Result<(), AssetError> {
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| AssetError::parse(file, format!("not a readable RGB EXR file: {e}")))?;
    let mut chunks = 0u64;
    for header in meta.headers.iter() {
        let size = header.layer_size;
        mirrorbake_core::limits::check_image(size.0 as u64, size.1 as u64).map_err(|r| AssetError::parse(file, format!("EXR layer of {r}")))?;
        chunks += header.chunk_count as u64;
    }
    if chunks.saturating_mul(8) > bytes.len() as u64 {
        return Err(AssetError::parse(file, format!("truncated EXR: its headers promise {chunks} chunks, but the file has {} bytes", bytes.len())));
    }
    Ok(())
}

/// An `image` decoder for `bytes` in `format` (`None`: guessed), refusing images past the
/// pixel limit before it allocates them.
fn limited_decode(file: &str, bytes: &[u8], format: Option<image::ImageFormat>, what: &str) -> Result<image::DynamicImage, AssetError> {
    let bad = |e: image::ImageError| AssetError::parse(file, format!("not a valid {what}: {e}"));
    let reader = || -> Result<image::ImageReader<Cursor<&[u8]>>, AssetError> {
        let mut r = image::ImageReader::new(Cursor::new(bytes));
        match format {
            Some(f) => r.set_format(f),
            None => r = r.with_guessed_format().map_err(|e| AssetError::parse(file, format!("not a valid {what}: {e}")))?,
        }
        let max = mirrorbake_core::limits::get().max_image_pixels;
        let mut limits = image::Limits::default();
        // The decoded buffer, at most 16 bytes a pixel (RGBA f32), bounds every allocation
        limits.max_alloc = Some(max.saturating_mul(16));
        limits.max_image_width = Some(u32::try_from(max).unwrap_or(u32::MAX));
        limits.max_image_height = Some(u32::try_from(max).unwrap_or(u32::MAX));
        r.limits(limits);
        Ok(r)
    };
    let (w, h) = reader()?.into_dimensions().map_err(bad)?;
    mirrorbake_core::limits::check_image(w as u64, h as u64).map_err(|r| AssetError::parse(file, format!("{what} of {r}")))?;
    reader()?.decode().map_err(bad)
}

fn decode_hdr(file: &str, bytes: &[u8]) -> Result<RgbImage, AssetError> {
    let img = limited_decode(file, bytes, Some(image::ImageFormat::Hdr), "Radiance HDR file")?.to_rgb32f();
    let pixels = img.pixels().map(|p| Vec3::from_array(p.0)).collect();
    Ok(RgbImage { width: img.width(), height: img.height(), pixels })
}

fn decode_srgb(file: &str, bytes: &[u8]) -> Result<RgbImage, AssetError> {
    let img = limited_decode(file, bytes, None, "PNG/JPEG image")?;
    let (width, height) = (img.width(), img.height());
    let sixteen_bit = matches!(
        img,
        image::DynamicImage::ImageLuma16(_)
            | image::DynamicImage::ImageLumaA16(_)
            | image::DynamicImage::ImageRgb16(_)
            | image::DynamicImage::ImageRgba16(_)
    );
    let pixels = if sixteen_bit {
        let decode = |v: u16| {
            let s = v as f32 / 65535.0;
            if s <= 0.040_45 { s / 12.92 } else { ((s + 0.055) / 1.055).powf(2.4) }
        };
        img.to_rgb16().pixels().map(|p| Vec3::new(decode(p.0[0]), decode(p.0[1]), decode(p.0[2]))).collect()
    } else {
        let lut: Vec<f32> = (0..=255u8).map(decode_srgb8).collect();
        img.to_rgb8().pixels().map(|p| Vec3::new(lut[p.0[0] as usize], lut[p.0[1] as usize], lut[p.0[2] as usize])).collect()
    };
    Ok(RgbImage { width, height, pixels })
}

/// Decodes any image [`read_image`] reads, from memory, choosing by `extension` (lower case).
pub(crate) fn decode_by_extension(file: &str, extension: &str, bytes: &[u8]) -> Result<RgbImage, AssetError> {
    match extension {
        "exr" => decode_exr_rgb(file, bytes),
        "hdr" => decode_hdr(file, bytes),
        "png" | "jpg" | "jpeg" => decode_srgb(file, bytes),
        ext => Err(AssetError::UnknownFormat {
            file: file.to_string(),
            extension: ext.to_string(),
            expected: ".exr, .hdr, .png, .jpg",
        }),
    }
}
