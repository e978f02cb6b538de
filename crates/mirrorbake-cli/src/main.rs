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
}

#[derive(Subcommand)]
enum Command {
    /// Bake the self-reflection table of a mesh (the paper's precomputation).
    Bake(cmd::bake::Args),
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
    let result = match cli.command {
        Command::Bake(a) => cmd::bake::run(a),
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
