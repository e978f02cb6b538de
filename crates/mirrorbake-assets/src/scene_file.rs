//! Scene files (`mirrorbake render --scene`, `bench render --scene`): a JSON or TOML file with
//! any of the view's fields, and the one place where a view is put together from it.
//!
//! [`SceneFile::read`] reads a file (TOML when its extension is `.toml`, else JSON) and
//! [`SceneFile::parse`] its text; every field is optional and an unknown field is an error.
//! [`SceneFile::view`] resolves a [`View`]: values given outside the file ([`ViewOverrides`], the
//! command line's flags) over the file's over automatic framing, then checks the result
//! (image size, K, spp, finite numbers, a camera that can be built) so that whatever it returns
//! renders. Every error names the file or the setting that is wrong; nothing here panics, which
//! the `scene_file` fuzz target holds it to (docs/hostile-input.md).

use mirrorbake_core::camera::{Camera, CameraError};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::view::View;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The largest image side a view may ask for (as the CLI's `--size`).
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// The fields of a scene file. Every field is optional.
#[derive(Deserialize, Default, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub mesh: Option<String>,
    pub env: Option<String>,
    pub table: Option<PathBuf>,
    pub mode: Option<String>,
    pub origin: Option<[f32; 3]>,
    pub target: Option<[f32; 3]>,
    pub up: Option<[f32; 3]>,
    pub fov: Option<f32>,
    pub camera: Option<SceneCamera>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    #[serde(alias = "max_reflections")]
    pub max_bounces: Option<u32>,
    pub exposure: Option<f32>,
    pub env_rotate: Option<f32>,
    /// The object's material: a preset name (`"gold"`), or `{ eta = [..], k = [..] }` (a
    /// `metal_scenes.json` entry's object, whose `name` is then ignored).
    pub metal: Option<SceneMetal>,
    /// Ignored, with `image`, `mask` and `preview` (the reference render's files): lets a
    /// `../shared/reference/scenes.json` entry be used as is.
    pub name: Option<String>,
    pub image: Option<String>,
    pub mask: Option<String>,
    pub preview: Option<String>,
}

/// A scene file's `metal`.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(untagged)]
pub enum SceneMetal {
    Preset(String),
    Conductor {
        #[serde(default)]
        name: Option<String>,
        eta: [f32; 3],
        k: [f32; 3],
    },
}

impl SceneMetal {
    /// The material it names.
    ///
    /// # Errors
    /// An unknown preset (with the list) or a bad η / k.
    pub fn material(&self) -> Result<mirrorbake_core::material::Material, String> {
        use mirrorbake_core::material::Material;
        match self {
            SceneMetal::Preset(name) => Material::preset(name),
            SceneMetal::Conductor { eta, k, .. } => Material::conductor((*eta).into(), (*k).into()),
        }
    }
}

/// A `scenes.json`-style camera object; the top-level `origin`, `target`, `up` and `fov` win
/// over it.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneCamera {
    pub origin: [f32; 3],
    pub target: [f32; 3],
    pub up: [f32; 3],
    #[serde(alias = "fov")]
    pub vfov: f32,
}

/// How a scene file's text is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneFormat {
    Json,
    Toml,
}

impl SceneFormat {
    /// TOML for a `.toml` extension (any case), JSON for anything else.
    pub fn of(path: &Path) -> SceneFormat {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")) {
            SceneFormat::Toml
        } else {
            SceneFormat::Json
        }
    }
}

/// Why a scene file could not be read.
#[derive(Debug, Error)]
pub enum SceneError {
    #[error("{file}: cannot read the scene file")]
    Read { file: String, source: std::io::Error },
    #[error("{file}: not a valid TOML scene")]
    Toml { file: String, source: toml::de::Error },
    #[error("{file}: not a valid JSON scene")]
    Json { file: String, source: serde_json::Error },
}

/// Why a view could not be resolved. The messages name the setting (as its flag, which the
/// scene file's field of the same name sets too).
#[derive(Debug, Error)]
pub enum ViewError {
    #[error("image size {width}x{height}: the image must be at least 1x1")]
    EmptyImage { width: u32, height: u32 },
    #[error("image size {width}x{height}: at most {MAX_IMAGE_SIDE} pixels a side")]
    ImageTooLarge { width: u32, height: u32 },
    #[error("--max-bounces {0}: K must lie in 1..=255")]
    MaxBounces(u32),
    #[error("--{name} {value}: not a finite number")]
    NotFinite { name: &'static str, value: f32 },
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("--spp must be at least 1")]
    ZeroSpp,
}

/// Values that win over the scene file (the command line's flags); `None` leaves the file's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewOverrides {
    pub origin: Option<Vec3>,
    pub target: Option<Vec3>,
    pub up: Option<Vec3>,
    /// Vertical field of view, degrees.
    pub fov: Option<f32>,
    /// (width, height) in pixels.
    pub size: Option<(u32, u32)>,
    pub spp: Option<u32>,
    pub max_bounces: Option<u32>,
    /// Stops.
    pub exposure: Option<f32>,
    /// Degrees about +Y.
    pub env_rotate: Option<f32>,
}

impl SceneFile {
    /// Reads and parses a scene file: TOML for a `.toml` extension, JSON otherwise.
    ///
    /// # Errors
    /// [`SceneError`] naming `path`: it cannot be read (or is not UTF-8), or it is not a valid
    /// scene (the cause says where: a syntax error, a field of the wrong type, an unknown field).
    pub fn read(path: &Path) -> Result<SceneFile, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read { file: file.clone(), source })?;
        SceneFile::parse(&file, &text, SceneFormat::of(path))
    }

    /// Parses a scene file's text; `file` names it in errors.
    ///
    /// # Errors
    /// [`SceneError::Toml`] or [`SceneError::Json`], whose cause says what is wrong and where.
    pub fn parse(file: &str, text: &str, format: SceneFormat) -> Result<SceneFile, SceneError> {
        match format {
            SceneFormat::Toml => toml::from_str(text).map_err(|source| SceneError::Toml { file: file.to_string(), source }),
            SceneFormat::Json => serde_json::from_str(text).map_err(|source| SceneError::Json { file: file.to_string(), source }),
        }
    }

    /// The view: `over` over this file over automatic framing (`auto`, given the field of view,
    /// frames the mesh). Defaults: fov 35°, 512 × 512, 1 spp, K = 8, exposure 0, no rotation,
    /// up +Y.
    ///
    /// # Errors
    /// [`ViewError`]: an empty image or a side over [`MAX_IMAGE_SIDE`], K outside 1..=255, a
    /// non-finite exposure or rotation, a camera that cannot be built (non-finite, fov outside
    /// (0°, 180°), origin = target, up along the view), or 0 spp.
    pub fn view(&self, over: &ViewOverrides, auto: impl FnOnce(f32) -> Camera) -> Result<View, ViewError> {
        let cam = self.camera.as_ref();
        let fov = over.fov.or(cam.map(|c| c.vfov)).or(self.fov).unwrap_or(35.0);
        let auto = auto(fov);
        let from_file = |a: Option<[f32; 3]>, c: Option<[f32; 3]>| a.or(c).map(Vec3::from);
        let camera = Camera {
            origin: over.origin.or(from_file(self.origin, cam.map(|c| c.origin))).unwrap_or(auto.origin),
            target: over.target.or(from_file(self.target, cam.map(|c| c.target))).unwrap_or(auto.target),
            up: over.up.or(from_file(self.up, cam.map(|c| c.up))).unwrap_or(Vec3::Y),
            fov_y_deg: fov,
        };
        let (width, height) = over.size.unwrap_or((self.width.unwrap_or(512), self.height.unwrap_or(512)));
        if width == 0 || height == 0 {
            return Err(ViewError::EmptyImage { width, height });
        }
        if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(ViewError::ImageTooLarge { width, height });
        }
        let max_bounces = over.max_bounces.or(self.max_bounces).unwrap_or(8);
        if max_bounces == 0 || max_bounces > 255 {
            return Err(ViewError::MaxBounces(max_bounces));
        }
        let view = View {
            camera,
            width,
            height,
            spp: over.spp.or(self.spp).unwrap_or(1),
            max_bounces: max_bounces as u8,
            exposure: over.exposure.or(self.exposure).unwrap_or(0.0),
            env_rotate_deg: over.env_rotate.or(self.env_rotate).unwrap_or(0.0),
        };
        for (name, value) in [("exposure", view.exposure), ("env-rotate", view.env_rotate_deg)] {
            if !value.is_finite() {
                return Err(ViewError::NotFinite { name, value });
            }
        }
        view.camera.try_build(width, height)?;
        if view.spp == 0 {
            return Err(ViewError::ZeroSpp);
        }
        Ok(view)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn auto(fov: f32) -> Camera {
        Camera { origin: Vec3::new(0.0, 0.0, 5.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: fov }
    }

    #[test]
    fn json_and_toml_read_the_same_fields() {
        let json = r#"{"mesh": "corner", "origin": [5, 4, 6], "target": [1, 1, 1], "fov": 40, "width": 40, "height": 30, "spp": 2, "max_reflections": 3}"#;
        let toml = "mesh = \"corner\"\norigin = [5, 4, 6]\ntarget = [1, 1, 1]\nfov = 40\nwidth = 40\nheight = 30\nspp = 2\nmax_bounces = 3\n";
        let a = SceneFile::parse("a.json", json, SceneFormat::Json).unwrap();
        let b = SceneFile::parse("b.toml", toml, SceneFormat::Toml).unwrap();
        assert_eq!(a, b);
        let v = a.view(&ViewOverrides::default(), auto).unwrap();
        assert_eq!((v.width, v.height, v.spp, v.max_bounces), (40, 30, 2, 3));
        assert_eq!(v.camera.origin, Vec3::new(5.0, 4.0, 6.0));
        assert_eq!(v.camera.fov_y_deg, 40.0);
    }

    #[test]
    fn flags_win_over_the_file_and_the_file_over_framing() {
        let f = SceneFile::parse("s.json", r#"{"camera": {"origin": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "vfov": 20}, "spp": 4}"#, SceneFormat::Json).unwrap();
        let v = f.view(&ViewOverrides { spp: Some(9), ..Default::default() }, auto).unwrap();
        assert_eq!((v.camera.origin, v.camera.fov_y_deg, v.spp), (Vec3::new(1.0, 2.0, 3.0), 20.0, 9));
        let v = SceneFile::default().view(&ViewOverrides::default(), auto).unwrap();
        assert_eq!((v.camera.origin, v.width, v.height, v.spp, v.max_bounces), (Vec3::new(0.0, 0.0, 5.0), 512, 512, 1, 8));
    }

    #[test]
    fn bad_files_name_the_file_and_the_field() {
        let e = SceneFile::parse("s.json", r#"{"widht": 3}"#, SceneFormat::Json).unwrap_err();
        assert_eq!(e.to_string(), "s.json: not a valid JSON scene");
        assert!(std::error::Error::source(&e).unwrap().to_string().contains("widht"), "{:?}", e);
        let e = SceneFile::parse("s.toml", "width = -1\n", SceneFormat::Toml).unwrap_err();
        assert_eq!(e.to_string(), "s.toml: not a valid TOML scene");
        let e = SceneFile::read(Path::new("/nonexistent/s.toml")).unwrap_err();
        assert_eq!(e.to_string(), "/nonexistent/s.toml: cannot read the scene file");
    }

    #[test]
    fn views_that_cannot_render_are_refused() {
        let view = |toml: &str| SceneFile::parse("s.toml", toml, SceneFormat::Toml).unwrap().view(&ViewOverrides::default(), auto).map(|_| ()).map_err(|e| e.to_string());
        assert_eq!(view("width = 0"), Err("image size 0x512: the image must be at least 1x1".into()));
        assert_eq!(view("width = 100000"), Err("image size 100000x512: at most 16384 pixels a side".into()));
        assert_eq!(view("max_bounces = 256"), Err("--max-bounces 256: K must lie in 1..=255".into()));
        assert_eq!(view("spp = 0"), Err("--spp must be at least 1".into()));
        assert_eq!(view("exposure = nan"), Err("--exposure NaN: not a finite number".into()));
        assert_eq!(view("env_rotate = -inf"), Err("--env-rotate -inf: not a finite number".into()));
        assert!(view("fov = inf").is_err());
        assert!(view("fov = 180").is_err());
        assert!(view("origin = [0, 0, 0]\ntarget = [0, 0, 0]").is_err());
        assert!(view("up = [0, 0, 1]\norigin = [0, 0, 5]").is_err());
        assert_eq!(view("width = 16384\nheight = 1"), Ok(()));
    }
}
