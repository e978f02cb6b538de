//! How a table is laid out in a version-2 file: the four choices of the header's encoding word
//! (`docs/table-format.md`, "Encoding flags"), their bit values, the named presets and the
//! `--encoding` syntax.

use std::fmt;

/// Which samples the payload stores.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Storage {
    /// Every sample: k as V × S bytes, an exit code for each (0 where k < 2).
    Dense,
    /// Only samples with k ≠ 1: a per-vertex bit mask, per-vertex offsets, their k, and exit
    /// codes for those with k ≥ 2 (k = 1 needs none: its exit is `reflect(view, n)`).
    Sparse,
}

/// How an exit direction (k ≥ 2) is coded in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ExitEncoding {
    /// The paper's 16-bit index into the lat-long grid of [`crate::dirs::ExitQuantizer`].
    LatLong16,
    /// The signed octahedral map, 2 × 8 bits ([`super::octahedral`]). Decoded back into the
    /// lat-long grid on read, since the in-memory table holds lat-long indices.
    Octahedral16,
}

/// How each payload section is compressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Compression {
    None,
    /// One zstd frame per section at level [`ZSTD_LEVEL`], each compressed single-threaded (so
    /// deterministic; the frames are compressed side by side).
    Zstd,
}

/// What the table can answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Contents {
    /// k and exit directions: every mode can use it.
    Full,
    /// One bit per sample, k ≠ 1: where self-reflection can happen. Only `hybrid` can use it;
    /// in memory the flagged samples read as [`super::FLAGGED`] with no exit.
    FlagOnly,
}

/// The zstd level of compressed tables. Fixed: the same table gives the same bytes.
pub const ZSTD_LEVEL: i32 = 9;

/// The table file encoding (format v2's encoding word).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Encoding {
    pub storage: Storage,
    pub exits: ExitEncoding,
    pub compression: Compression,
    pub contents: Contents,
}

impl Encoding {
    /// Dense, lat-long16, uncompressed, full: the paper's layout (also what v1 files hold). Bits 0.
    pub const DENSE: Encoding = Encoding { storage: Storage::Dense, exits: ExitEncoding::LatLong16, compression: Compression::None, contents: Contents::Full };
    /// The compact default, chosen from the measurements in `docs/table-format.md`: sparse,
    /// lat-long16 (no loss against the paper's table), zstd.
    pub const COMPACT: Encoding = Encoding { storage: Storage::Sparse, exits: ExitEncoding::LatLong16, compression: Compression::Zstd, contents: Contents::Full };
    /// The flag-only table for `hybrid`: the bit mask, zstd.
    pub const FLAGS: Encoding = Encoding { storage: Storage::Dense, exits: ExitEncoding::LatLong16, compression: Compression::Zstd, contents: Contents::FlagOnly };

    /// The encoding of a `mirrorbake bake --preset` (`docs/table-format.md`, "Presets"):
    /// `paper` ([`Encoding::DENSE`]), `compact` ([`Encoding::COMPACT`]) or `flags`
    /// ([`Encoding::FLAGS`]).
    ///
    /// # Errors
    /// A message naming the unknown preset.
    pub fn preset(name: &str) -> Result<Encoding, String> {
        match name {
            "paper" => Ok(Encoding::DENSE),
            "compact" => Ok(Encoding::COMPACT),
            "flags" => Ok(Encoding::FLAGS),
            other => Err(format!("preset '{other}': expected paper, compact or flags")),
        }
    }

    /// The header word. Bits 0–1 storage, 2–3 exits, 4–5 compression, 6–7 contents; the rest 0.
    pub fn to_bits(self) -> u32 {
        let storage = match self.storage {
            Storage::Dense => 0,
            Storage::Sparse => 1,
        };
        let exits = match self.exits {
            ExitEncoding::LatLong16 => 0,
            ExitEncoding::Octahedral16 => 1,
        };
        let compression = match self.compression {
            Compression::None => 0,
            Compression::Zstd => 1,
        };
        let contents = match self.contents {
            Contents::Full => 0,
            Contents::FlagOnly => 1,
        };
        storage | exits << 2 | compression << 4 | contents << 6
    }

    /// Parses the header word.
    ///
    /// # Errors
    /// A message naming the unknown part or the combination that is not allowed.
    pub fn from_bits(bits: u32) -> Result<Encoding, String> {
        let storage = match bits & 3 {
            0 => Storage::Dense,
            1 => Storage::Sparse,
            x => return Err(format!("{bits:#x}: storage {x} is unknown (0 = dense, 1 = sparse)")),
        };
        let exits = match bits >> 2 & 3 {
            0 => ExitEncoding::LatLong16,
            1 => ExitEncoding::Octahedral16,
            x => return Err(format!("{bits:#x}: exit encoding {x} is unknown (0 = latlong16, 1 = oct16)")),
        };
        let compression = match bits >> 4 & 3 {
            0 => Compression::None,
            1 => Compression::Zstd,
            x => return Err(format!("{bits:#x}: compression {x} is unknown (0 = none, 1 = zstd)")),
        };
        let contents = match bits >> 6 & 3 {
            0 => Contents::Full,
            1 => Contents::FlagOnly,
            x => return Err(format!("{bits:#x}: contents {x} is unknown (0 = full, 1 = flag-only)")),
        };
        if bits >> 8 != 0 {
            return Err(format!("{bits:#x}: bits 8–31 are reserved and must be 0"));
        }
        let e = Encoding { storage, exits, compression, contents };
        e.validate()?;
        Ok(e)
    }

    /// # Errors
    /// A flag-only table is a dense bit mask with no exits: it must say dense and latlong16.
    pub fn validate(&self) -> Result<(), String> {
        if self.contents == Contents::FlagOnly && (self.storage != Storage::Dense || self.exits != ExitEncoding::LatLong16) {
            return Err(format!("{self}: a flag-only table is a dense bit mask with no exits (use dense+latlong16)"));
        }
        Ok(())
    }

    /// Parses a preset (`paper`/`dense`, `compact`, `flags`) or `+`-separated parts, each
    /// overriding [`Encoding::DENSE`]: `dense|sparse`, `latlong16|oct16`, `raw|zstd`,
    /// `full|flag-only`. E.g. `sparse+oct16+zstd`.
    ///
    /// # Errors
    /// A message naming the unknown part.
    pub fn parse(s: &str) -> Result<Encoding, String> {
        match s {
            "paper" | "dense" => return Ok(Encoding::DENSE),
            "compact" => return Ok(Encoding::COMPACT),
            "flags" => return Ok(Encoding::FLAGS),
            _ => {}
        }
        let mut e = Encoding::DENSE;
        for part in s.split('+') {
            match part.trim() {
                "dense" => e.storage = Storage::Dense,
                "sparse" => e.storage = Storage::Sparse,
                "latlong16" => e.exits = ExitEncoding::LatLong16,
                "oct16" => e.exits = ExitEncoding::Octahedral16,
                "raw" | "none" => e.compression = Compression::None,
                "zstd" => e.compression = Compression::Zstd,
                "full" => e.contents = Contents::Full,
                "flag-only" | "flags" => e.contents = Contents::FlagOnly,
                other => {
                    return Err(format!(
                        "unknown encoding part '{other}' in '{s}': expected a preset (paper, compact, flags) or parts joined by '+' from dense|sparse, latlong16|oct16, raw|zstd, full|flag-only"
                    ))
                }
            }
        }
        e.validate()?;
        Ok(e)
    }
}

impl fmt::Display for Encoding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let storage = match self.storage {
            Storage::Dense => "dense",
            Storage::Sparse => "sparse",
        };
        let exits = match self.exits {
            ExitEncoding::LatLong16 => "latlong16",
            ExitEncoding::Octahedral16 => "oct16",
        };
        let compression = match self.compression {
            Compression::None => "raw",
            Compression::Zstd => "zstd",
        };
        let contents = match self.contents {
            Contents::Full => "full",
            Contents::FlagOnly => "flag-only",
        };
        write!(f, "{storage}+{exits}+{compression}+{contents}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_and_names_round_trip() {
        for storage in [Storage::Dense, Storage::Sparse] {
            for exits in [ExitEncoding::LatLong16, ExitEncoding::Octahedral16] {
                for compression in [Compression::None, Compression::Zstd] {
                    for contents in [Contents::Full, Contents::FlagOnly] {
                        let e = Encoding { storage, exits, compression, contents };
                        if e.validate().is_err() {
                            assert!(Encoding::from_bits(e.to_bits()).is_err());
                            continue;
                        }
                        assert_eq!(Encoding::from_bits(e.to_bits()).unwrap(), e);
                        assert_eq!(Encoding::parse(&e.to_string()).unwrap(), e);
                    }
                }
            }
        }
        assert_eq!(Encoding::DENSE.to_bits(), 0);
        assert!(Encoding::from_bits(1 << 9).unwrap_err().contains("reserved"));
        assert!(Encoding::from_bits(3).unwrap_err().contains("storage"));
        assert!(Encoding::parse("sparse+lz4").unwrap_err().contains("lz4"));
    }
}
