//! Environment maps (SPEC "Environment map"): equirectangular, width = 2 × height, linear RGB.
//! [`load_env`] reads a file (EXR, Radiance HDR, or sRGB PNG/JPEG) or decodes a built-in map.
//! The built-ins are Poly Haven HDRIs at 512 × 256 (CC0; see `data/env/NOTICE.txt`), embedded in
//! the binary so mirrorbake works without `../shared`.

use crate::error::{extension, read_bytes, AssetError};
use crate::image_io::{decode_by_extension, decode_exr_rgb};
use mirrorbake_core::env::EnvMap;
use std::path::Path;

/// The environment map used when none is chosen.
pub const DEFAULT_ENV: &str = "city";
/// The names [`load_env`] knows without a file.
pub const BUILTIN_ENVS: &[&str] = &["city", "studio"];

const CITY_EXR: &[u8] = include_bytes!("../data/env/city.exr");
const STUDIO_EXR: &[u8] = include_bytes!("../data/env/studio.exr");

/// Loads an environment map: a built-in name (see [`BUILTIN_ENVS`]) or a `.exr`, `.hdr`, `.png`,
/// `.jpg`/`.jpeg` file (extension case-insensitive). Built-in names win over files of that name.
///
/// # Errors
/// An [`AssetError`] naming the file: it cannot be read or decoded, its extension is unknown, or
/// the image is not 2:1.
pub fn load_env(spec: &str) -> Result<EnvMap, AssetError> {
    if let Some(env) = builtin_env(spec) {
        return env;
    }
    let path = Path::new(spec);
    let ext = extension(path);
    if ext.is_empty() && !path.exists() {
        return Err(AssetError::NotFound { name: spec.to_string(), known: BUILTIN_ENVS.join(", ") });
    }
    let file = path.display().to_string();
    if !matches!(ext.as_str(), "exr" | "hdr" | "png" | "jpg" | "jpeg") {
        return Err(AssetError::UnknownFormat { file, extension: ext, expected: ".exr, .hdr, .png, .jpg" });
    }
    let img = decode_by_extension(&file, &ext, &read_bytes(path)?)?;
    Ok(EnvMap::new(&file, img.width as usize, img.height as usize, img.pixels)?)
}

/// Decodes the built-in map `name`, or `None` if there is none of that name.
pub fn builtin_env(name: &str) -> Option<Result<EnvMap, AssetError>> {
    let bytes = match name {
        "city" => CITY_EXR,
        "studio" => STUDIO_EXR,
        _ => return None,
    };
    Some(decode_exr_rgb(name, bytes).and_then(|img| Ok(EnvMap::new(name, img.width as usize, img.height as usize, img.pixels)?)))
}
