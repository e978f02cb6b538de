//! The object's material (SPEC.md, "Metals"): the perfect mirror (reflectance 1, the default and
//! the paper's), or a conductor with a complex index of refraction η = n + i·k per RGB channel
//! whose full unpolarised Fresnel reflectance multiplies every reflection on the object.
//!
//! ```
//! use mirrorbake_core::material::Material;
//! let gold = Material::preset("gold").unwrap();
//! let f = gold.reflectance(1.0); // normal incidence: ((n − 1)² + k²) / ((n + 1)² + k²)
//! assert!(f.x > f.y && f.y > f.z); // red reflects most: gold's colour
//! assert_eq!(Material::Mirror.reflectance(0.3), mirrorbake_core::glam::Vec3::ONE);
//! ```

use glam::Vec3;

/// A preset: name, η (real part n) and k per R, G, B, and where the numbers come from.
pub struct Preset {
    pub name: &'static str,
    pub eta: [f32; 3],
    pub k: [f32; 3],
    pub source: &'static str,
}

/// The presets of `--metal NAME`. R, G, B stand for 650, 550 and 450 nm.
pub const PRESETS: &[Preset] = &[
    Preset { name: "mirror", eta: [0.0; 3], k: [0.0; 3], source: "the perfect mirror: reflectance 1 (no Fresnel), the paper's and round one's material" },
    Preset { name: "gold", eta: [0.183, 0.421, 1.373], k: [3.424, 2.346, 1.770], source: "SPEC.md and the Mitsuba 3 reference teapot_gold_city_k8 (Johnson & Christy 1972 at 650/550/450 nm)" },
    Preset { name: "copper", eta: [0.200, 0.924, 1.102], k: [3.912, 2.452, 2.142], source: "SPEC.md (Mitsuba 3's Cu preset reduced to RGB)" },
    Preset { name: "silver", eta: [0.16262, 0.14512, 0.13550], k: [4.0728, 3.1900, 2.1997], source: "Johnson & Christy 1972 (refractiveindex.info), sampled at 650/550/450 nm" },
    Preset { name: "aluminium", eta: [1.5196, 0.96565, 0.53124], k: [7.6635, 6.4581, 5.0699], source: "Rakić 1995 (refractiveindex.info), sampled at 650/550/450 nm" },
    Preset { name: "chrome", eta: [3.6400, 2.9008, 1.9906], k: [4.3511, 4.2311, 3.7505], source: "Johnson & Christy 1974 (refractiveindex.info), sampled at 650/550/450 nm" },
];

/// The object's material.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Material {
    /// Reflectance 1 at every angle (the default).
    #[default]
    Mirror,
    /// A conductor: complex index of refraction `eta + i·k` per RGB channel.
    Conductor { eta: Vec3, k: Vec3 },
}

impl Material {
    /// The preset `name` (case-insensitive; `aluminum` is `aluminium`).
    ///
    /// # Errors
    /// An unknown name, with the list of presets.
    pub fn preset(name: &str) -> Result<Material, String> {
        let lower = name.trim().to_ascii_lowercase();
        let lower = if lower == "aluminum" { "aluminium".to_string() } else { lower };
        let p = PRESETS.iter().find(|p| p.name == lower).ok_or_else(|| format!("unknown metal '{name}': the presets are {}", preset_names()))?;
        if p.name == "mirror" {
            return Ok(Material::Mirror);
        }
        Ok(Material::Conductor { eta: Vec3::from(p.eta), k: Vec3::from(p.k) })
    }

    /// A conductor of any η and k.
    ///
    /// # Errors
    /// A negative, NaN or infinite component, or η = k = 0 in a channel (no such conductor:
    /// its reflectance is undefined).
    pub fn conductor(eta: Vec3, k: Vec3) -> Result<Material, String> {
        for (what, v) in [("eta", eta), ("k", k)] {
            if let Some(c) = v.to_array().iter().position(|x| !x.is_finite() || *x < 0.0) {
                return Err(format!("{what} = {},{},{}: the {} channel must be a finite number ≥ 0", v.x, v.y, v.z, ["red", "green", "blue"][c]));
            }
        }
        if let Some(c) = (0..3).find(|&c| eta[c] == 0.0 && k[c] == 0.0) {
            return Err(format!("eta and k are both 0 in the {} channel: no conductor has that index (use --metal mirror for reflectance 1)", ["red", "green", "blue"][c]));
        }
        Ok(Material::Conductor { eta, k })
    }

    /// Whether this is the perfect mirror (every mode's round-one behaviour).
    pub fn is_mirror(&self) -> bool {
        matches!(self, Material::Mirror)
    }

    /// The RGB reflectance of one reflection at `cos_theta` = |d · n| (shading normal).
    #[inline]
    pub fn reflectance(&self, cos_theta: f32) -> Vec3 {
        match *self {
            Material::Mirror => Vec3::ONE,
            Material::Conductor { eta, k } => Vec3::new(fresnel_conductor(cos_theta, eta.x, k.x), fresnel_conductor(cos_theta, eta.y, k.y), fresnel_conductor(cos_theta, eta.z, k.z)),
        }
    }

    /// Reflectance at normal incidence (F0), per channel.
    pub fn f0(&self) -> Vec3 {
        self.reflectance(1.0)
    }
}

impl std::fmt::Display for Material {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Material::Mirror => write!(f, "mirror"),
            Material::Conductor { eta, k } => {
                if let Some(p) = PRESETS.iter().find(|p| Vec3::from(p.eta) == *eta && Vec3::from(p.k) == *k) {
                    write!(f, "{}", p.name)
                } else {
                    write!(f, "conductor eta {},{},{} k {},{},{}", eta.x, eta.y, eta.z, k.x, k.y, k.z)
                }
            }
        }
    }
}

/// "mirror, gold, copper, …": for messages and `--help`.
pub fn preset_names() -> String {
    PRESETS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
}

/// The full unpolarised conductor Fresnel reflectance of one channel (SPEC.md, "Metals"; the
/// formula of Mitsuba 3's `fresnel_conductor`), evaluated in f64 so grazing angles and large k
/// lose nothing. `cos_theta` is clamped to [0, 1].
pub fn fresnel_conductor(cos_theta: f32, eta: f32, k: f32) -> f32 {
    let (c, n, k) = ((cos_theta as f64).clamp(0.0, 1.0), eta as f64, k as f64);
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let t = n * n - k * k - s2;
    let a2b2 = (t * t + 4.0 * n * n * k * k).sqrt();
    let a = ((a2b2 + t) * 0.5).max(0.0).sqrt();
    let rs = (a2b2 + c2 - 2.0 * a * c) / (a2b2 + c2 + 2.0 * a * c);
    let ac_s2 = 2.0 * a * c * s2;
    let rp = rs * (a2b2 * c2 + s2 * s2 - ac_s2) / (a2b2 * c2 + s2 * s2 + ac_s2);
    let f = 0.5 * (rs + rp);
    if f.is_finite() {
        f as f32
    } else {
        // c = 0 with a²+b² = 0 cannot happen for a valid conductor; grazing incidence is 1
        1.0
    }
}
