//! `mirrorbake view [MESH]`: the interactive GPU viewer. Left drag orbits, the wheel zooms,
//! right or middle drag pans; 1–3 (or M) switch modes, E cycles environments, R / Shift+R rotate
//! the environment, S toggles a split with `envmap`, Esc closes.

use super::inputs;
use anyhow::Result;
use mirrorbake_core::mode::Mode;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh file or built-in name.
    #[arg(default_value = "teapot")]
    pub mesh: String,
    /// Environment maps to cycle through with E (files or built-in names). Default: city and studio.
    #[arg(long)]
    pub env: Vec<String>,
    /// Baked table (.mbt, or a GLB from `mirrorbake export`). Default: the one in MESH when it is such a GLB, else bake one now.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// The first mode shown (envmap, table-vertex, table-pixel). Default: table-pixel.
    #[arg(long)]
    pub mode: Option<String>,
    /// Start in the split view (envmap left, the mode right).
    #[arg(long)]
    pub split: bool,
    #[command(flatten)]
    pub material: super::render::MaterialArgs,
    /// Render this many frames, write the last to PNG, and exit (for tests and figures).
    #[arg(long, value_names = ["PNG", "FRAMES"], num_args = 2)]
    pub screenshot: Option<Vec<String>>,
}

pub fn run(a: Args) -> Result<()> {
    let mesh = inputs::load_mesh(&a.mesh)?;
    let names = if a.env.is_empty() { mirrorbake_assets::BUILTIN_ENVS.iter().map(|s| s.to_string()).collect() } else { a.env.clone() };
    let envs = names.iter().map(|n| Ok((n.clone(), inputs::load_env(Some(n))?))).collect::<Result<Vec<_>>>()?;
    let table_path = a.table.clone().or_else(|| inputs::embedded_table(&a.mesh));
    let (mut table, _) = inputs::table_for(&mesh, table_path.as_deref(), 8, None)?;
    // Hybrid's conservative flag (docs/hybrid.md): the table's masks, else computed now
    if table.masks.is_none() {
        table.masks = Some(inputs::compute_direction_masks(&mesh, Some(&table), ""));
    }
    let mode = a.mode.as_deref().map(str::parse::<Mode>).transpose().map_err(anyhow::Error::msg)?;
    let screenshot = match a.screenshot {
        Some(v) => Some((PathBuf::from(&v[0]), v[1].parse::<u32>().map_err(|_| anyhow::anyhow!("--screenshot: '{}' is not a frame count", v[1]))?)),
        None => None,
    };
    let material = a.material.resolve(&Default::default())?;
    // A mesh file dropped on the window is read as `MESH` arguments are, then baked on the GPU
    let load_mesh = Some(mirrorbake_gpu::viewer::MeshLoader(std::sync::Arc::new(|p: &std::path::Path| mirrorbake_assets::load_mesh(&p.to_string_lossy()).map_err(|e| e.to_string()))));
    let options = mirrorbake_gpu::ViewerOptions { mode, split: a.split, screenshot, material, load_mesh, ..Default::default() };
    mirrorbake_gpu::run_viewer(mesh, Some(table), envs, options)?;
    Ok(())
}
