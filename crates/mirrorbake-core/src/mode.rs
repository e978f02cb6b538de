//! The rendering modes every renderer offers (SPEC "Modes every renderer offers").

use serde::{Deserialize, Serialize};
use std::str::FromStr;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Blinn–Newell environment mapping: one reflection, no self-reflection.
    Envmap,
    /// The paper: the lookup once per vertex per frame, interpolated across triangles.
    TableVertex,
    /// The lookup per pixel against each of the triangle's three vertex tables, blended
    /// barycentrically; k = 1 uses the pixel's own reflection.
    TablePixel,
    /// Whitted mirror recursion up to K reflections: the ground truth.
    Raytrace,
    /// The tables flag where self-reflection can happen; only those pixels are ray traced.
    Hybrid,
}

impl Mode {
    pub const ALL: [Mode; 5] = [Mode::Envmap, Mode::TableVertex, Mode::TablePixel, Mode::Raytrace, Mode::Hybrid];

    pub fn name(&self) -> &'static str {
        match self {
            Mode::Envmap => "envmap",
            Mode::TableVertex => "table-vertex",
            Mode::TablePixel => "table-pixel",
            Mode::Raytrace => "raytrace",
            Mode::Hybrid => "hybrid",
        }
    }

    /// Whether the mode reads a baked table.
    pub fn needs_table(&self) -> bool {
        matches!(self, Mode::TableVertex | Mode::TablePixel | Mode::Hybrid)
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        Mode::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            format!("unknown mode '{s}': expected one of {}", Mode::ALL.map(|m| m.name()).join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn names_round_trip() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>().unwrap(), m);
        }
        assert!("phong".parse::<Mode>().unwrap_err().contains("table-pixel"));
    }
}
