//! Self-reflection tables (paper 2.1.3): for each vertex and each of its S sample rays, the
//! reflection count k and, for k ≥ 2, the quantized exit direction. The file format is in
//! [`format`](mod@format) and documented field by field in `docs/table-format.md`; [`lookup`] is the
//! render-time evaluation (paper 2.2) and [`k1`] `table-pixel`'s shortcuts past it; [`encoding`] and [`octahedral`] are the version-2 storage choices.

pub mod encoding;
pub mod format;
pub mod k1;
pub mod lookup;
pub mod octahedral;
pub mod shard;

pub use encoding::{Compression, Contents, Encoding, ExitEncoding, Storage};
pub use format::{checksum, reseal, Part, TableError, TableHeader, ENCODING_DENSE, FORMAT_VERSION, FORMAT_VERSION_V1, MAGIC, SHARD_FLAG, MASKS_FLAG};
pub use lookup::{BakedMesh, Group, Lookup};
pub use shard::{merge, MergeError, Shard};

use crate::dirs::{ExitQuantizer, SampleLayout};

/// Uniform numbers in [0, 1) from a xorshift generator seeded with `state` (the lookup tests').
#[cfg(test)]
pub(crate) fn uniform(mut state: u64) -> impl FnMut() -> f32 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Marks a sample whose path was still on the object after K reflections: it contributes black.
pub const TRAPPED: u8 = 0;

/// What a flag-only table ([`Table::is_flag_only`]) holds for a sample with k ≠ 1: it knows
/// self-reflection happens there, not how. The trapped value, so a renderer that ignored
/// [`Table::is_flag_only`] would show black there rather than a wrong direction.
pub const FLAGGED: u8 = TRAPPED;

/// What a bake was run with; stored in the table header.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeParams {
    pub layout: SampleLayout,
    /// K: reflections counted on the object, 1..=255.
    pub max_bounces: u8,
    pub quantizer: ExitQuantizer,
    /// Secondary-ray origin offset as a fraction of the mesh's bounding-box diagonal.
    pub offset_scale: f32,
}

impl BakeParams {
    /// The paper's parameters: 257 lat-long samples, K = 8, 32,514 exit directions.
    pub fn paper() -> BakeParams {
        BakeParams { layout: SampleLayout::PAPER, max_bounces: 8, quantizer: ExitQuantizer::PAPER, offset_scale: DEFAULT_OFFSET_SCALE }
    }

    /// The paper's parameters with a sample layout by name ([`SampleLayout::parse`]: `paper`,
    /// `coarse`, `fine` or `latlong:AxR`) and K.
    ///
    /// # Errors
    /// A message for an unknown layout or K outside 1..=255.
    pub fn try_new(samples: &str, max_bounces: u32) -> Result<BakeParams, String> {
        let layout = SampleLayout::parse(samples)?;
        if max_bounces == 0 || max_bounces > 255 {
            return Err(format!("max bounces {max_bounces}: K must lie in 1..=255"));
        }
        Ok(BakeParams { layout, max_bounces: max_bounces as u8, ..BakeParams::paper() })
    }
}

/// Default secondary-ray offset: 1e-4 of the bounding-box diagonal (about 3.5e-4 on the teapot,
/// whose triangles are ~2e-2 across): far above f32 round-off at that scale, far below any
/// feature the mirror paths resolve.
pub const DEFAULT_OFFSET_SCALE: f32 = 1e-4;

/// A baked table in memory: per vertex, S reflection counts and S exit indices.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub header: TableHeader,
    /// `k[v * S + s]`: 1..=K, or [`TRAPPED`].
    pub k: Vec<u8>,
    /// `exit[v * S + s]`: the quantized exit direction for k ≥ 2; 0 otherwise (unused).
    pub exit: Vec<u16>,
    /// The hybrid's direction masks, when the bake computed them (`bake --masks`, the `flags`
    /// preset): per triangle, so a shard never has them and `merge` gives a table without.
    pub masks: Option<crate::visibility::DirectionMasks>,
}

impl Table {
    pub fn sample_count(&self) -> usize {
        self.header.params.layout.count()
    }
    pub fn vertex_count(&self) -> usize {
        self.header.vertex_count as usize
    }

    /// Reflection counts of vertex `v`'s samples.
    #[inline]
    pub fn k_of(&self, v: usize) -> &[u8] {
        let s = self.sample_count();
        &self.k[v * s..(v + 1) * s]
    }

    /// Whether any of vertex `v`'s samples has k ≠ 1 (self-reflects, is trapped, or is flagged):
    /// a vertex without one has the exact reflection as its whole lookup.
    #[inline]
    pub fn may_self_reflect(&self, v: usize) -> bool {
        self.k_of(v).iter().any(|&k| k != 1)
    }

    /// Exit indices of vertex `v`'s samples.
    #[inline]
    pub fn exit_of(&self, v: usize) -> &[u16] {
        let s = self.sample_count();
        &self.exit[v * s..(v + 1) * s]
    }

    /// Histogram of k: entry 0 counts trapped samples, entry k the samples with k reflections.
    pub fn k_histogram(&self) -> Vec<u64> {
        let mut h = vec![0u64; self.header.params.max_bounces as usize + 1];
        for &k in &self.k {
            let last = h.len() - 1;
            h[(k as usize).min(last)] += 1;
        }
        h
    }

    /// Share of samples with k ≥ 2 or trapped (those a table must store).
    pub fn self_reflecting_share(&self) -> f64 {
        let n = self.k.iter().filter(|&&k| k != 1).count();
        n as f64 / self.k.len().max(1) as f64
    }
}
