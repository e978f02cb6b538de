//! `mirrorbake merge SHARD... -o TABLE`: join the shards of `mirrorbake bake --vertices A..B`
//! into the whole table, the same bytes as one bake of every vertex. Shards may come in any
//! order; overlapping or missing ranges, and shards of different meshes or bakes, are refused.

use anyhow::{Context, Result};
use mirrorbake_core::table::{merge, Encoding, Shard};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Shard files written by `mirrorbake bake --vertices A..B`, in any order.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Output table.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Store the merged table with this encoding (a preset name or parts joined by '+', as `bake --encoding`). Default: the shards' own.
    #[arg(long)]
    pub encoding: Option<String>,
}

pub fn run(a: Args) -> Result<()> {
    let encoding = a.encoding.as_deref().map(Encoding::parse).transpose().map_err(anyhow::Error::msg).context("--encoding")?;
    let names: Vec<String> = a.shards.iter().map(|p| p.display().to_string()).collect();
    let shards = a.shards.iter().map(|p| Shard::read(p)).collect::<Result<Vec<_>, _>>()?;
    let named: Vec<(&str, &Shard)> = names.iter().map(String::as_str).zip(&shards).collect();
    let mut table = merge(&named)?;
    if let Some(enc) = encoding {
        table = table.with_encoding(enc);
    }
    let bytes = table.to_bytes();
    mirrorbake_core::table::format::write_atomic(&a.output, &bytes).with_context(|| format!("writing {}", a.output.display()))?;
    println!("merged         {} shards, {} vertices, {} rays traced", shards.len(), table.vertex_count(), table.header.rays_traced);
    println!("wrote          {} ({} bytes)", a.output.display(), bytes.len());
    Ok(())
}
