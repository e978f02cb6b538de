//! `mirrorbake info TABLE`: header and statistics.

use anyhow::Result;
use mirrorbake_core::table::{BakedMesh, Table};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// A table written by `mirrorbake bake`.
    pub table: PathBuf,
    /// Also check that the table belongs to this mesh (file or built-in name).
    #[arg(long)]
    pub mesh: Option<String>,
}

pub fn run(a: Args) -> Result<()> {
    let table = Table::read(&a.table)?;
    let h = &table.header;
    println!("table          {}", a.table.display());
    println!("format         version {}, encoding {} (dense: k as u8, exit as u16)", h.version, h.encoding);
    println!("mesh           fingerprint {:016x}, {} vertices, {} triangles", h.mesh_fingerprint, h.vertex_count, h.triangle_count);
    println!("samples        {} ({} per vertex)", h.params.layout, h.params.layout.count());
    println!("max bounces    K = {}", h.params.max_bounces);
    println!("exit grid      {} × {} + 2 = {} directions (max error {:.2}°)", h.params.quantizer.azimuths, h.params.quantizer.rings, h.params.quantizer.count(), h.params.quantizer.max_error_rad().to_degrees());
    println!("offset scale   {:e} × bounding-box diagonal", h.params.offset_scale);
    println!("rays traced    {}", h.rays_traced);
    println!("bytes          {} ({:.2} MB)", table.encoded_len(), table.encoded_len() as f64 / 1e6);
    let hist = table.k_histogram();
    let total = table.k.len().max(1) as f64;
    for (k, &count) in hist.iter().enumerate().skip(1) {
        println!("k = {k:<3}        {count:>10}  {:6.2} %", 100.0 * count as f64 / total);
    }
    println!("trapped        {:>10}  {:6.2} %", hist[0], 100.0 * hist[0] as f64 / total);
    if let Some(spec) = a.mesh {
        let mesh = mirrorbake_assets::load_mesh(&spec)?;
        BakedMesh::new(mesh, table, &a.table.display().to_string())?;
        println!("mesh check     {spec}: matches");
    }
    Ok(())
}
