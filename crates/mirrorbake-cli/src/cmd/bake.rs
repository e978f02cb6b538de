//! `mirrorbake bake MESH -o TABLE`: the paper's precomputation, with a report.
//!
//! Presets (`--preset`; `docs/table-format.md` has the measurements behind them). All three
//! bake the paper's parameters (257 lat-long samples, K = 8, 32,514 exit directions) unless
//! `--samples` / `-K` say otherwise; they differ only in how the table is stored:
//!
//! | preset | encoding | what it is |
//! | --- | --- | --- |
//! | `paper` | `dense+latlong16+raw+full` | the paper's table exactly: every sample's k and 16-bit exit index |
//! | `compact` (default) | `sparse+latlong16+zstd+full` | the same table, lossless: only k ≠ 1 samples, zstd |
//! | `flags` | `dense+latlong16+zstd+flag-only` | 1 bit per sample (k ≠ 1), zstd, and the direction masks: for `hybrid` only |
//!
//! `--masks` stores the hybrid's direction masks (docs/hybrid.md) in any preset's table; `flags`
//! always has them (they are what `hybrid` reads first). Without them `hybrid` computes them
//! when it starts.
//!
//! `--gpu` bakes in compute passes on the GPU (`mirrorbake_gpu::bake`): the same table but for
//! f32 round-off in the shader (≥ 99.9 % of samples identical; docs/figures.md).
//!
//! `--vertices A..B` bakes only those vertices: a shard, which `mirrorbake merge` joins with the
//! other shards into the same bytes as one bake (`docs/table-format.md`, "Shards").

use super::inputs;
use anyhow::{Context, Result};
use mirrorbake_core::table::Encoding;
use std::ops::Range;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh file (OBJ, PLY, STL, glTF/GLB) or built-in name (teapot, sphere, mirrors, corner).
    pub mesh: String,
    /// Output table. Default: the mesh's name with extension .mbt in the current folder.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// What to bake and how to store it: paper (dense, 9.9 MB for the teapot), compact (sparse + zstd, the same table losslessly) or flags (1 bit per sample, hybrid only). All use the paper's sample layout. Default: compact.
    #[arg(long, default_value = "compact")]
    pub preset: String,
    /// Storage, overriding the preset's: a preset name or parts joined by '+' from dense|sparse, latlong16|oct16, raw|zstd, full|flag-only (e.g. sparse+oct16+zstd). Default: the preset's.
    #[arg(long)]
    pub encoding: Option<String>,
    /// Sample rays per vertex: a preset (paper = 16×16+1 = 257, coarse = 65, fine = 1025) or latlong:AZIMUTHSxRINGS.
    #[arg(long, default_value = "paper")]
    pub samples: String,
    /// K: reflections counted on the object; paths still on it after K are black.
    #[arg(short = 'K', long, default_value_t = 8)]
    pub max_bounces: u32,
    /// Worker threads. Default: all cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also compute the hybrid's direction masks and store them in the table (always on with --preset flags), so `render --mode hybrid` need not compute them when it starts. They take about three times the trace (about 2 s for the teapot on 2 cores).
    #[arg(long)]
    pub masks: bool,
    /// Bake on the GPU (compute passes with the WGSL mirror paths of `render --gpu --mode hybrid`; WGPU_ADAPTER_NAME picks the adapter). The table equals the CPU's for all but f32 round-off (≥ 99.9 % of samples the same).
    #[arg(long)]
    pub gpu: bool,
    /// Bake only vertices A..B (A included, B not): a shard for `mirrorbake merge`. Default: every vertex.
    #[arg(long, value_parser = parse_range)]
    pub vertices: Option<Range<usize>>,
}

/// The encoding of a `--preset` name.
pub fn preset_encoding(preset: &str) -> Result<Encoding> {
    Encoding::preset(preset).map_err(anyhow::Error::msg).context("--preset")
}

/// `A..B` → A..B.
pub fn parse_range(s: &str) -> Result<Range<usize>, String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("'{s}': expected FIRST..END, e.g. 0..6400"))?;
    let a: usize = a.trim().parse().map_err(|_| format!("'{s}': '{a}' is not a vertex index"))?;
    let b: usize = b.trim().parse().map_err(|_| format!("'{s}': '{b}' is not a vertex index"))?;
    if a >= b {
        return Err(format!("'{s}': the range is empty (END must be greater than FIRST)"));
    }
    Ok(a..b)
}

pub fn run(a: Args) -> Result<()> {
    let mut encoding = preset_encoding(&a.preset)?;
    if let Some(spec) = &a.encoding {
        encoding = Encoding::parse(spec).map_err(anyhow::Error::msg).context("--encoding")?;
    }
    // A shard of a flags table has none: `merge` gives a table without, which `hybrid` computes
    let masks = a.masks || (encoding.contents == mirrorbake_core::table::Contents::FlagOnly && a.vertices.is_none());
    if a.masks && a.vertices.is_some() {
        anyhow::bail!("--vertices: a shard cannot carry direction masks (they are per triangle, the shard per vertex); bake the shards without --masks (render computes them when hybrid starts)");
    }
    let mesh = inputs::load_mesh(&a.mesh)?;
    let params = inputs::bake_params(&a.samples, a.max_bounces)?;
    let output = a.output.unwrap_or_else(|| {
        let stem = std::path::Path::new(&a.mesh).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "table".into());
        PathBuf::from(format!("{stem}.mbt"))
    });
    // Refuse an output we cannot write before the bake, not after it
    mirrorbake_core::output::preflight(&output).with_context(|| format!("writing {}", output.display()))?;
    let baker = if a.gpu { inputs::Baker::Gpu } else { inputs::Baker::Cpu };
    // The encoding makes and compresses its sections side by side: on --threads threads too
    // (a pool made after the bake, which has checked --threads)
    let encoder = || rayon::ThreadPoolBuilder::new().num_threads(a.threads.unwrap_or(0)).build().context("a thread pool for the encoding");
    // Bake (all vertices, or a shard), and store with the chosen encoding
    let (bytes, mut report, encode_secs) = match a.vertices {
        None => {
            let out = inputs::bake_on(baker, &mesh, &params, a.threads, masks)?;
            let encode_start = std::time::Instant::now();
            let bytes = encoder()?.install(|| out.table.with_encoding(encoding).to_bytes());
            (bytes, out.report, encode_start.elapsed().as_secs_f64())
        }
        Some(range) => {
            let out = inputs::bake_shard_on(baker, &mesh, &params, range, a.threads)?;
            let encode_start = std::time::Instant::now();
            let mut shard = out.shard;
            let bytes = encoder()?.install(|| {
                shard.table = shard.table.with_encoding(encoding);
                shard.to_bytes()
            });
            (bytes, out.report, encode_start.elapsed().as_secs_f64())
        }
    };
    mirrorbake_core::table::format::write_atomic(&output, &bytes).with_context(|| format!("writing {}", output.display()))?;
    report.table_bytes = bytes.len() as u64;
    let text = if a.json {
        let mut v = serde_json::to_value(&report)?;
        v["encoding"] = serde_json::Value::String(encoding.to_string());
        v["encode_secs"] = serde_json::json!(encode_secs);
        v.to_string()
    } else {
        format!("{report}\nencoding       {encoding} ({:.3} s to encode)\nwrote          {}", encode_secs, output.display())
    };
    super::report(&output, &text);
    Ok(())
}
