//! `mirrorbake info TABLE`: header, encoding, a per-part size breakdown and statistics; for a
//! GLB from `mirrorbake export`, its table's views and the rest of the file.

use anyhow::{Context, Result};
use mirrorbake_core::table::shard::is_shard_file;
use mirrorbake_core::table::{BakedMesh, Contents, Part, Shard, Table};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// A table (or shard) written by `mirrorbake bake`, or a GLB written by `mirrorbake export`.
    pub table: PathBuf,
    /// Also check that the table belongs to this mesh (file or built-in name).
    #[arg(long)]
    pub mesh: Option<String>,
}

pub fn run(a: Args) -> Result<()> {
    let name = a.table.display().to_string();
    let bytes = std::fs::read(&a.table).with_context(|| format!("{name}: cannot read"))?;
    let (table, parts, shard) = if bytes.starts_with(b"glTF") {
        // The table in the GLB's texture layout (docs/gltf-extension.md), its views uncompressed
        let (_, table) = mirrorbake_assets::baked_glb::read_baked_glb(&name, &bytes)?;
        let parts = glb_parts(&table, bytes.len() as u64);
        (table, parts, None)
    } else if is_shard_file(&bytes) {
        let (shard, parts) = Shard::from_bytes_with_parts(&name, &bytes)?;
        let range = shard.vertices();
        (shard.table, parts, Some((range, shard.mesh_vertex_count)))
    } else {
        let (table, parts) = Table::from_bytes_with_parts(&name, &bytes)?;
        (table, parts, None)
    };
    let h = &table.header;
    let enc = h.encoding();
    let total: u64 = parts.iter().map(|p| p.stored_bytes).sum();
    println!("table          {}", a.table.display());
    if bytes.starts_with(b"glTF") {
        use mirrorbake_assets::baked_glb::{EXTENSION, EXTENSION_VERSION};
        println!("format         GLB, glTF extension {EXTENSION} version {EXTENSION_VERSION} (the texture layout); as a table file: version {}, encoding {enc}", h.version);
    } else {
        println!("format         version {}, encoding {} (word {:#x})", h.version, enc, h.encoding);
    }
    println!(
        "contents       {}",
        match enc.contents {
            Contents::Full => "full: k and exit directions (every mode)",
            Contents::FlagOnly => "flag-only: 1 bit per sample, k ≠ 1 (hybrid only)",
        }
    );
    match (&table.masks, &shard) {
        (Some(m), _) => println!("hybrid masks   {} distinct of {} triangle sides, {} bytes (docs/hybrid.md)", m.entries(), 2 * m.triangle_count(), m.bytes()),
        (None, None) => println!("hybrid masks   none: `render --mode hybrid` computes them when it starts (bake --masks stores them)"),
        (None, Some(_)) => {}
    }
    match &shard {
        Some((range, mesh_vertices)) => {
            println!("shard          vertices {}..{} of {mesh_vertices} (join the shards with `mirrorbake merge`)", range.start, range.end);
            println!("mesh           fingerprint {:016x}, {mesh_vertices} vertices, {} triangles", h.mesh_fingerprint, h.triangle_count);
        }
        None => println!("mesh           fingerprint {:016x}, {} vertices, {} triangles", h.mesh_fingerprint, h.vertex_count, h.triangle_count),
    }
    println!("samples        {} ({} per vertex)", h.params.layout, h.params.layout.count());
    println!("max bounces    K = {}", h.params.max_bounces);
    println!("exit grid      {} × {} + 2 = {} directions (max error {:.2}°)", h.params.quantizer.azimuths, h.params.quantizer.rings, h.params.quantizer.count(), h.params.quantizer.max_error_rad().to_degrees());
    println!("offset scale   {:e} × bounding-box diagonal", h.params.offset_scale);
    println!("rays traced    {}", h.rays_traced);
    println!("bytes          {total} ({:.3} MB)", total as f64 / 1e6);
    for p in &parts {
        if p.raw_bytes == p.stored_bytes {
            println!("  {:<12} {:>10}", p.name, p.stored_bytes);
        } else {
            println!("  {:<12} {:>10}  (raw {}, {:.1} %)", p.name, p.stored_bytes, p.raw_bytes, 100.0 * p.stored_bytes as f64 / p.raw_bytes.max(1) as f64);
        }
    }
    let samples = table.k.len().max(1) as f64;
    if table.is_flag_only() {
        let flagged = table.k.iter().filter(|&&k| k != 1).count();
        println!("k ≠ 1          {flagged:>10}  {:6.2} %", 100.0 * flagged as f64 / samples);
    } else {
        let hist = table.k_histogram();
        for (k, &count) in hist.iter().enumerate().skip(1) {
            println!("k = {k:<3}        {count:>10}  {:6.2} %", 100.0 * count as f64 / samples);
        }
        println!("trapped        {:>10}  {:6.2} %", hist[0], 100.0 * hist[0] as f64 / samples);
    }
    if let Some(spec) = a.mesh {
        let mesh = mirrorbake_assets::load_mesh(&spec)?;
        match &shard {
            Some((_, mesh_vertices)) => {
                if h.mesh_fingerprint != mesh.fingerprint() || *mesh_vertices as usize != mesh.vertex_count() {
                    anyhow::bail!("shard {name} was baked from another mesh (fingerprint {:016x}, {mesh_vertices} vertices) than {spec} (fingerprint {:016x}, {} vertices)", h.mesh_fingerprint, mesh.fingerprint(), mesh.vertex_count());
                }
            }
            None => {
                BakedMesh::new(mesh, table, &name)?;
            }
        }
        println!("mesh check     {spec}: matches");
    }
    Ok(())
}

/// The parts of a GLB written by `export`: the extension's buffer views (stored as they are
/// used, so raw and stored alike) and everything else (mesh, JSON, container) as `mesh+json`.
fn glb_parts(table: &Table, file_bytes: u64) -> Vec<Part> {
    let layout = mirrorbake_assets::baked_glb::TextureLayout::of(table);
    let word_bytes = |n: usize| 4 * n as u64;
    let mut views = vec![("mask", word_bytes(layout.mask.len()))];
    if !table.is_flag_only() {
        views.push(("wordOffsets", word_bytes(layout.word_offsets.len())));
        views.push(("entries", word_bytes(layout.entries.len())));
    }
    if let Some(m) = &table.masks {
        views.push(("masks_index", word_bytes(m.index.len())));
        views.push(("masks_words", word_bytes(m.words.len())));
    }
    let table_bytes: u64 = views.iter().map(|v| v.1).sum();
    views.push(("mesh+json", file_bytes.saturating_sub(table_bytes)));
    views.into_iter().map(|(name, bytes)| Part { name, raw_bytes: bytes, stored_bytes: bytes }).collect()
}
