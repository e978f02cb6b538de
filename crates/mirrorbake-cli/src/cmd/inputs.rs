//! Inputs shared by subcommands: meshes, environments, tables (loaded or baked on the fly).

use crate::progress;
use anyhow::{Context, Result};
use mirrorbake_bake::{bake, bake_shard, BakeOptions, BakeOutput, ShardOutput};
use mirrorbake_core::dirs::SampleLayout;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Table};
use std::path::Path;
use std::sync::Arc;

pub fn load_mesh(spec: &str) -> Result<Mesh> {
    Ok(mirrorbake_assets::load_mesh(spec)?)
}

pub fn load_env(spec: Option<&str>) -> Result<mirrorbake_core::env::EnvMap> {
    Ok(mirrorbake_assets::load_env(spec.unwrap_or(mirrorbake_assets::DEFAULT_ENV))?)
}

pub fn bake_params(samples: &str, max_bounces: u32) -> Result<BakeParams> {
    let layout = SampleLayout::parse(samples).map_err(anyhow::Error::msg).context("--samples")?;
    if max_bounces == 0 || max_bounces > 255 {
        anyhow::bail!("--max-bounces {max_bounces}: K must lie in 1..=255");
    }
    Ok(BakeParams { layout, max_bounces: max_bounces as u8, ..BakeParams::paper() })
}

/// Where a bake runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Baker {
    /// The CPU, on `--threads` threads.
    #[default]
    Cpu,
    /// The GPU's compute passes (`bake --gpu`, mirrorbake_gpu::bake).
    Gpu,
}

/// A progress bar on a terminal, the bake options that drive it (Ctrl-C cancels the bake
/// within one tile of at most 16 vertices on the CPU, one batch on the GPU), for `total` vertices.
fn progress_options(total: u64, threads: Option<usize>, masks: bool) -> (indicatif::ProgressBar, BakeOptions) {
    let pb = progress::bar(total, "baking");
    let pb2 = pb.clone();
    let progress: mirrorbake_bake::ProgressFn = Arc::new(move |done, _| {
        pb2.set_position(done);
        if masks && done == total {
            pb2.set_message("masks");
        }
    });
    (pb, BakeOptions { threads, progress: Some(progress), cancel: Some(crate::interrupt::flag()), direction_masks: masks })
}

/// The headless GPU a `--gpu` bake runs on.
fn bake_device() -> Result<mirrorbake_gpu::GpuContext> {
    mirrorbake_gpu::GpuContext::new_headless().context("bake --gpu: opening the GPU")
}

/// Bakes with a progress bar on a terminal; Ctrl-C cancels it. `masks`: also compute the
/// hybrid's direction masks into the table.
pub fn bake_with_progress(mesh: &Mesh, params: &BakeParams, threads: Option<usize>, masks: bool) -> Result<BakeOutput> {
    bake_on(Baker::Cpu, mesh, params, threads, masks)
}

/// As [`bake_with_progress`], on the CPU or the GPU.
pub fn bake_on(baker: Baker, mesh: &Mesh, params: &BakeParams, threads: Option<usize>, masks: bool) -> Result<BakeOutput> {
    let (pb, options) = progress_options(mesh.vertex_count() as u64, threads, masks);
    let out = match baker {
        Baker::Cpu => bake(mesh, params, &options).map_err(anyhow::Error::from),
        Baker::Gpu => bake_device().and_then(|ctx| Ok(mirrorbake_gpu::bake::bake(&ctx, mesh, params, &options)?)),
    };
    pb.finish_and_clear();
    out.with_context(|| format!("baking {}", mesh.source()))
}

/// Bakes the vertices `range` only (a shard), on the CPU or the GPU, with a progress bar on a
/// terminal.
pub fn bake_shard_on(baker: Baker, mesh: &Mesh, params: &BakeParams, range: std::ops::Range<usize>, threads: Option<usize>) -> Result<ShardOutput> {
    let (pb, options) = progress_options(range.len() as u64, threads, false);
    let out = match baker {
        Baker::Cpu => bake_shard(mesh, params, range.clone(), &options).map_err(anyhow::Error::from),
        Baker::Gpu => bake_device().and_then(|ctx| Ok(mirrorbake_gpu::bake::bake_shard(&ctx, mesh, params, range.clone(), &options)?)),
    };
    pb.finish_and_clear();
    out.with_context(|| format!("baking vertices {range:?} of {}", mesh.source()))
}

/// The table at `path`: a table file, or the one a GLB from `mirrorbake export` carries.
pub fn read_table(path: &Path) -> Result<Table> {
    let is_glb = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if is_glb {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).with_context(|| format!("{name}: cannot read"))?;
        return Ok(mirrorbake_assets::baked_glb::read_baked_glb(&name, &bytes)?.1);
    }
    Ok(Table::read(path)?)
}

/// `mesh_spec` itself when it is a GLB from `mirrorbake export`, which carries its table: a
/// render of it needs no `--table`.
pub fn embedded_table(mesh_spec: &str) -> Option<std::path::PathBuf> {
    let path = Path::new(mesh_spec);
    let is_glb = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if !is_glb {
        return None;
    }
    // The extension's name in the JSON chunk (whose length is the u32 at byte 12) marks it
    let bytes = std::fs::read(path).ok()?;
    let json_len = u32::from_le_bytes(bytes.get(12..16)?.try_into().ok()?) as usize;
    let json = bytes.get(20..20usize.checked_add(json_len)?)?;
    let name = mirrorbake_assets::baked_glb::EXTENSION.as_bytes();
    json.windows(name.len()).any(|w| w == name).then(|| path.to_path_buf())
}

/// The table at `path`, or one baked now with the bake's defaults when `path` is `None`.
/// Hybrid's direction masks for a table that lacks them (or for no table), with a line on
/// stderr saying what they cost and where they go: `stored` (e.g. "into the GLB"), or "" for
/// masks used once and how to store them.
pub fn compute_direction_masks(mesh: &Mesh, table: Option<&Table>, stored: &str) -> mirrorbake_core::visibility::DirectionMasks {
    let start = std::time::Instant::now();
    let bvh = mirrorbake_bake::bvh::Bvh::build(mesh);
    let offset_scale = table.map_or(mirrorbake_core::table::DEFAULT_OFFSET_SCALE, |t| t.header.params.offset_scale);
    let masks = mirrorbake_bake::visibility::direction_masks(mesh, &bvh, offset_scale);
    let secs = start.elapsed().as_secs_f64();
    if stored.is_empty() {
        eprintln!("computed hybrid's direction masks in {secs:.2} s (bake with --masks to store them in the table)");
    } else {
        eprintln!("computed hybrid's direction masks in {secs:.2} s, {stored}");
    }
    masks
}

pub fn table_for(mesh: &Mesh, path: Option<&Path>, max_bounces: u8, threads: Option<usize>) -> Result<(Table, String)> {
    match path {
        Some(p) => Ok((read_table(p)?, p.display().to_string())),
        None => {
            let params = BakeParams { max_bounces, ..BakeParams::paper() };
            let out = bake_with_progress(mesh, &params, threads, false)?;
            eprintln!("baked {} in {:.2} s ({} samples per vertex, K = {max_bounces})", mesh.source(), out.report.bake_secs, params.layout.count());
            Ok((out.table, format!("table baked for {}", mesh.source())))
        }
    }
}
