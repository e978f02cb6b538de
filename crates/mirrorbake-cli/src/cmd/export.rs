//! `mirrorbake export MESH [--table T] -o OUT.glb`: the mesh and its table as one self-contained
//! GLB for the web (the `MIRRORBAKE_self_reflection` glTF extension, `docs/gltf-extension.md`).
//! Bakes first when no table is given. Any glTF viewer shows the file as a plain mirror; the
//! three.js addon in `web/` renders its self-reflections. `--masks` (and `--preset flags`)
//! carries hybrid's direction masks too, so that the web's hybrid is exact.

use super::{bake::preset_encoding, inputs};
use anyhow::{Context, Result};
use mirrorbake_core::table::Contents;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh file (OBJ, PLY, STL, glTF/GLB) or built-in name (teapot, sphere, mirrors, corner).
    pub mesh: String,
    /// A table baked from this mesh (.mbt, or a GLB written by this command). Default: bake now.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Output GLB; `-` for standard output. Default: the mesh's name with extension .glb in the current folder.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// What to carry: compact (every sample's k and exit: all modes) or flags (1 bit per sample: envmap and hybrid only). Default: compact, or the table's own contents with --table.
    #[arg(long)]
    pub preset: Option<String>,
    /// Sample rays per vertex when baking (see `bake --help`).
    #[arg(long, default_value = "paper")]
    pub samples: String,
    /// K when baking: reflections counted on the object.
    #[arg(short = 'K', long, default_value_t = 8)]
    pub max_bounces: u32,
    /// Worker threads for the bake. Default: all cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Carry the hybrid's direction masks (docs/hybrid.md), with which the web's `hybrid` never misses a self-reflection: the table's own, else computed now (4–6 s for the teapot on 2 cores). Always on with --preset flags; a --table that has masks carries them anyway.
    #[arg(long)]
    pub masks: bool,
}

pub fn run(a: Args) -> Result<()> {
    let contents = match a.preset.as_deref() {
        None => None,
        Some("paper") => anyhow::bail!("--preset paper: a GLB always carries the table in its texture layout; use compact (all modes) or flags (hybrid only)"),
        Some(p) => Some(preset_encoding(p)?.contents),
    };
    let mesh = inputs::load_mesh(&a.mesh)?;
    let stem = std::path::Path::new(&a.mesh).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "mesh".into());
    let output = a.output.clone().unwrap_or_else(|| PathBuf::from(format!("{stem}.glb")));
    // Refuse an output we cannot write before the bake, not after it
    let is_glb = output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() == Some("glb");
    let target = mirrorbake_core::output::preflight(&output).with_context(|| format!("{}: cannot write", output.display()))?;
    if !is_glb && !target.is_stream() {
        anyhow::bail!("{}: the output must be a .glb file (or a stream: - for standard output, a device, a FIFO)", output.display());
    }
    // As `bake`: the flags preset is for hybrid, and hybrid is exact with the masks
    let masks = a.masks || contents == Some(Contents::FlagOnly);
    let mut table = match &a.table {
        Some(path) => inputs::read_table(path)?,
        None => inputs::bake_with_progress(&mesh, &inputs::bake_params(&a.samples, a.max_bounces)?, a.threads, masks)?.table,
    };
    if contents == Some(Contents::FlagOnly) && !table.is_flag_only() {
        table = table.to_flag_only();
    } else if contents == Some(Contents::Full) && table.is_flag_only() {
        anyhow::bail!("--preset compact: {} is a flag-only table, which has no exit directions; bake with --preset compact", a.table.as_ref().map(|p| p.display().to_string()).unwrap_or_default());
    }
    let table_name = a.table.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "the table".into());
    if masks && table.masks.is_none() {
        // Seconds to minutes of work: only for a table that is this mesh's
        if table.header.mesh_fingerprint != mesh.fingerprint() {
            anyhow::bail!("{table_name} was baked from another mesh (fingerprint {:016x}) than {} ({:016x})", table.header.mesh_fingerprint, mesh.source(), mesh.fingerprint());
        }
        table.masks = Some(inputs::compute_direction_masks(&mesh, Some(&table), "into the GLB"));
    }
    let bytes = mirrorbake_assets::baked_glb::write_baked_glb(&mesh, &table, &stem).map_err(anyhow::Error::msg).with_context(|| format!("exporting {} with {table_name}", mesh.source()))?;
    mirrorbake_core::table::format::write_atomic(&output, &bytes).with_context(|| format!("{}: cannot write", output.display()))?;
    let layout = mirrorbake_assets::baked_glb::TextureLayout::of(&table);
    let mask_bytes = table.masks.as_ref().map_or(0, |m| m.bytes());
    let table_bytes = 4 * (layout.mask.len() + if table.is_flag_only() { 0 } else { layout.word_offsets.len() + layout.entries.len() }) + mask_bytes;
    let report = format!(
        "mesh           {} ({} vertices, {} triangles)\ntable          {}{} ({} samples per vertex, K = {})\nbytes          {} in all: table {}, mesh and JSON {}\nwrote          {}",
        mesh.source(),
        mesh.vertex_count(),
        mesh.triangle_count(),
        if table.is_flag_only() { "flags" } else { "compact" },
        if table.masks.is_some() { format!(" with hybrid's direction masks of {mask_bytes} bytes") } else { String::new() },
        table.sample_count(),
        table.header.params.max_bounces,
        bytes.len(),
        table_bytes,
        bytes.len() - table_bytes,
        output.display()
    );
    super::report(&output, &report);
    Ok(())
}
