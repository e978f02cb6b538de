//! `mirrorbake`: bake self-reflection tables for mirror-like meshes and render with them.
//! Each subcommand lives in `cmd/`; this file only parses and dispatches.

mod cmd;
mod interrupt;
mod progress;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "mirrorbake", version, about = "Real-time mirror objects with their self-reflections: bake per-vertex tables, render, compare with ray tracing", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    limits: LimitArgs,
}

/// The largest inputs accepted (`docs/hostile-input.md`): a file past them is refused before
/// it is decoded. Global: they go before or after the subcommand.
#[derive(clap::Args)]
struct LimitArgs {
    /// Largest image (environment map, mask, compared image) in pixels, width × height. Default: 134217728 (16384 × 8192).
    #[arg(long, global = true, value_name = "N")]
    max_image_pixels: Option<u64>,
    /// Largest mesh in vertices. Default: 33554432 (2^25).
    #[arg(long, global = true, value_name = "N")]
    max_mesh_vertices: Option<u64>,
    /// Largest mesh in triangles. Default: 67108864 (2^26).
    #[arg(long, global = true, value_name = "N")]
    max_mesh_triangles: Option<u64>,
    /// Largest table read in samples, vertices × samples per vertex (3 bytes each in memory). Default: 536870912 (2^29: 2 M vertices at 257 samples).
    #[arg(long, global = true, value_name = "N")]
    max_table_samples: Option<u64>,
}

impl LimitArgs {
    fn apply(&self) {
        let d = mirrorbake_core::limits::Limits::DEFAULT;
        mirrorbake_core::limits::set(mirrorbake_core::limits::Limits {
            max_image_pixels: self.max_image_pixels.unwrap_or(d.max_image_pixels),
            max_mesh_vertices: self.max_mesh_vertices.unwrap_or(d.max_mesh_vertices),
            max_mesh_triangles: self.max_mesh_triangles.unwrap_or(d.max_mesh_triangles),
            max_table_samples: self.max_table_samples.unwrap_or(d.max_table_samples),
        });
    }
}

#[derive(Subcommand)]
enum Command {
    /// Bake the self-reflection table of a mesh (the paper's precomputation).
    Bake(cmd::bake::Args),
    /// Join the shards of `bake --vertices A..B` into the whole table (the same bytes as one bake).
    Merge(cmd::merge::Args),
    /// Print a table's header and statistics.
    Info(cmd::info::Args),
    /// Render a mesh in one mode to PNG (tone-mapped) or EXR (linear).
    Render(cmd::render::Args),
    /// Compare two images: PSNR, SSIM, FLIP and relative error, as one JSON line.
    Compare(cmd::compare::Args),
    /// Bake the built-in teapot, render every mode, compare with ray tracing, write out/demo/.
    Demo(cmd::demo::Args),
    /// Benchmarks: bake throughput, render time per mode.
    Bench(cmd::bench::Args),
    /// The accuracy study: every mode and table variant against ray tracing, with plots.
    Study(cmd::study::Args),
    /// Write a mesh and its table as one GLB for the web (three.js addon in web/; any viewer shows a plain mirror).
    Export(cmd::export::Args),
    /// Open the interactive GPU viewer (orbit, zoom, modes, environments, split view).
    View(cmd::view::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    interrupt::install();
    cli.limits.apply();
    let result = match cli.command {
        Command::Bake(a) => cmd::bake::run(a),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Info(a) => cmd::info::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Study(a) => cmd::study::run(a),
        Command::View(a) => cmd::view::run(a),
        Command::Export(a) => cmd::export::run(a),
    };
    if interrupt::requested() {
        // Ctrl-C: the bake stopped and no write went through (src/interrupt.rs).
        eprintln!("mirrorbake: interrupted");
        return std::process::ExitCode::from(interrupt::EXIT_INTERRUPTED);
    }
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}
