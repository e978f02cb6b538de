//! `mirrorbake bake MESH -o TABLE`: the paper's precomputation, with a report.

use super::inputs;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh file (OBJ, PLY, STL, glTF/GLB) or built-in name (teapot, sphere, mirrors, corner).
    pub mesh: String,
    /// Output table. Default: the mesh's name with extension .mbt in the current folder.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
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
}

pub fn run(a: Args) -> Result<()> {
    let mesh = inputs::load_mesh(&a.mesh)?;
    let params = inputs::bake_params(&a.samples, a.max_bounces)?;
    let output = a.output.unwrap_or_else(|| {
        let stem = std::path::Path::new(&a.mesh).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "table".into());
        PathBuf::from(format!("{stem}.mbt"))
    });
    let out = inputs::bake_with_progress(&mesh, &params, a.threads)?;
    out.table.write(&output).with_context(|| format!("writing {}", output.display()))?;
    if a.json {
        println!("{}", serde_json::to_string(&out.report)?);
    } else {
        println!("{}", out.report);
        println!("wrote          {}", output.display());
    }
    Ok(())
}
