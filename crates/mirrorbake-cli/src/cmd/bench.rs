//! `mirrorbake bench`: medians over repeated runs, and ratios measured in the same run (these
//! machines are shared and noisy; a single timing means little).
//!
//! - `bench bake`: rays per second of the teapot and bunny bakes, and the whole `mirrorbake bake
//!   teapot` process (start to table written) as a subprocess.
//! - `bench render`: milliseconds per frame of every CPU mode at 1 spp, with ratios to `envmap`.

use super::inputs;
use anyhow::{Context, Result};
use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::material::Material;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::{BakeParams, Table};
use mirrorbake_render::modes::hybrid::HybridFlag;
use mirrorbake_render::Scene;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

#[derive(clap::Subcommand)]
pub enum What {
    /// Bake throughput (rays/s) and the teapot bake's wall time, process start to table written.
    Bake {
        /// Meshes to bake. Default: the built-in teapot and ../shared/assets/mesh/bunny.obj when present.
        #[arg(long)]
        mesh: Vec<String>,
        /// Repetitions; the median is reported.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Worker threads. Default: all cores.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Milliseconds per frame of every CPU mode at 1 spp.
    Render {
        /// Mesh file or built-in name.
        #[arg(long, default_value = "teapot")]
        mesh: String,
        /// Environment map. Default: city.
        #[arg(long)]
        env: Option<String>,
        /// Image size WxH.
        #[arg(long, default_value = "512x512", value_parser = super::render::parse_size)]
        size: (u32, u32),
        /// Repetitions; the median is reported.
        #[arg(long, default_value_t = 7)]
        repeat: usize,
        /// A view file (as for `render --scene`); its mesh, env and camera replace the defaults.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Also time every mode with this metal (a preset of `render --metal`), interleaved with the mirror's.
        #[arg(long)]
        metal: Option<String>,
    },
    /// Milliseconds per GPU frame of every GPU mode at 512×512 and 1920×1080, with ratios to envmap.
    Gpu {
        /// Mesh file or built-in name.
        #[arg(long, default_value = "teapot")]
        mesh: String,
        /// Environment map. Default: city.
        #[arg(long)]
        env: Option<String>,
        /// Frames per mode and size; the median is reported.
        #[arg(long, default_value_t = 60)]
        frames: usize,
        /// Also time every mode with this metal (a preset of `render --metal`).
        #[arg(long)]
        metal: Option<String>,
    },
}

pub fn run(a: Args) -> Result<()> {
    match a.what {
        What::Bake { mesh, repeat, threads } => bench_bake(mesh, repeat.max(1), threads),
        What::Render { mesh, env, size, repeat, scene, metal } => bench_render(&mesh, env.as_deref(), size, repeat.max(1), scene, metal_of(metal.as_deref())?),
        What::Gpu { mesh, env, frames, metal } => bench_gpu(&mesh, env.as_deref(), frames.max(3), metal_of(metal.as_deref())?),
    }
}

/// `--metal`: the materials to time, the mirror first.
fn metal_of(name: Option<&str>) -> Result<Vec<Material>> {
    let mut out = vec![Material::Mirror];
    if let Some(n) = name {
        let m = Material::preset(n).map_err(|e| anyhow::anyhow!("--metal: {e}"))?;
        if !m.is_mirror() {
            out.push(m);
        }
    }
    Ok(out)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn bench_bake(meshes: Vec<String>, repeat: usize, threads: Option<usize>) -> Result<()> {
    let meshes = if meshes.is_empty() {
        let mut m = vec!["teapot".to_string()];
        let bunny = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/mesh/bunny.obj");
        if bunny.exists() {
            m.push(bunny.display().to_string());
        } else {
            eprintln!("note: {} not found; benchmarking the teapot only", bunny.display());
        }
        m
    } else {
        meshes
    };
    println!("| mesh | vertices | rays | median bake (s) | median rays/s | threads |\n|---|---|---|---|---|---|");
    for spec in &meshes {
        let mesh = inputs::load_mesh(spec)?;
        let mut secs = vec![];
        let mut rate = vec![];
        let mut rays = 0;
        let mut used_threads = 0;
        for _ in 0..repeat {
            let out = bake(&mesh, &BakeParams::paper(), &BakeOptions { threads, ..Default::default() })?;
            secs.push(out.report.bake_secs);
            rate.push(out.report.rays_per_sec);
            rays = out.report.rays_traced;
            used_threads = out.report.threads;
        }
        println!("| {} | {} | {} | {:.3} | {:.2} M | {} |", spec, mesh.vertex_count(), rays, median(secs), median(rate) / 1e6, used_threads);
    }
    // The whole command, as a user runs it
    let exe = std::env::current_exe().context("locating the mirrorbake binary")?;
    let dir = std::env::temp_dir().join(format!("mirrorbake-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut walls = vec![];
    for _ in 0..repeat {
        let start = Instant::now();
        let mut cmd = std::process::Command::new(&exe);
        cmd.args(["bake", "teapot", "--preset", "paper", "-o"]).arg(dir.join("teapot.mbt"));
        if let Some(t) = threads {
            cmd.args(["--threads", &t.to_string()]);
        }
        let status = cmd.stdout(std::process::Stdio::null()).status()?;
        anyhow::ensure!(status.success(), "mirrorbake bake teapot failed");
        walls.push(start.elapsed().as_secs_f64());
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("\n`mirrorbake bake teapot` (paper preset), process start to table written: median {:.3} s over {repeat} runs", median(walls));
    Ok(())
}

fn bench_render(mesh: &str, env: Option<&str>, size: (u32, u32), repeat: usize, scene_file: Option<PathBuf>, materials: Vec<Material>) -> Result<()> {
    let view_args = super::render::ViewArgs { scene: scene_file, size: Some(size), spp: Some(1), ..Default::default() };
    let file = view_args.scene_file()?;
    let mesh = inputs::load_mesh(file.mesh.as_deref().unwrap_or(mesh))?;
    let env = inputs::load_env(file.env.as_deref().or(env))?;
    let mut view = view_args.resolve(&file, &mesh)?;
    if view_args.scene.is_none() && mesh.source() == "teapot" {
        view.camera = super::demo::demo_camera();
    }
    let table = bake(&mesh, &BakeParams { max_bounces: view.max_bounces, ..BakeParams::paper() }, &BakeOptions { direction_masks: true, ..Default::default() })?.table;
    let mut scene = Scene::new(mesh, Some(table), env)?;
    // Hybrid with each flag (docs/hybrid.md): the conservative masks (the default) and the table's
    let modes = [
        ("envmap", Mode::Envmap, HybridFlag::Conservative),
        ("table-vertex", Mode::TableVertex, HybridFlag::Conservative),
        ("table-pixel", Mode::TablePixel, HybridFlag::Conservative),
        ("hybrid", Mode::Hybrid, HybridFlag::Conservative),
        ("hybrid (table flag)", Mode::Hybrid, HybridFlag::TableSamples),
        ("raytrace", Mode::Raytrace, HybridFlag::Conservative),
    ];
    // Every mode with every material; raytrace last of each material's rows
    let rows: Vec<(String, Mode, HybridFlag, Material)> = materials
        .iter()
        .flat_map(|&mat| modes.iter().map(move |&(name, m, f)| (if mat.is_mirror() { name.to_string() } else { format!("{name}, {mat}") }, m, f, mat)))
        .collect();
    // Interleave modes within each repetition so load changes hit all of them alike
    let mut times: Vec<Vec<f64>> = vec![vec![]; rows.len()];
    let mut traced = vec![0.0; rows.len()];
    for _ in 0..repeat {
        for (i, (_, m, flag, mat)) in rows.iter().enumerate() {
            scene.hybrid_flag = *flag;
            scene.material = *mat;
            let out = scene.render(*m, &view)?;
            times[i].push(out.stats.render_ms);
            traced[i] = out.stats.traced_share();
        }
    }
    let medians: Vec<f64> = times.into_iter().map(median).collect();
    println!("{} {}×{} at 1 spp, median of {repeat}:\n", scene.mesh().source(), size.0, size.1);
    println!("| mode | ms | × envmap | × raytrace | × the mirror's | traced share |\n|---|---|---|---|---|---|");
    for (i, (name, ..)) in rows.iter().enumerate() {
        // Ratios within the row's material (its own envmap and raytrace), and to the mirror's same mode
        let first = i - i % modes.len();
        let (envmap, raytrace, mirror) = (medians[first], medians[first + modes.len() - 1], medians[i % modes.len()]);
        println!("| {name} | {:.1} | {:.2} | {:.2} | {:.2} | {:.1} % |", medians[i], medians[i] / envmap, medians[i] / raytrace, medians[i] / mirror, 100.0 * traced[i]);
    }
    Ok(())
}

fn bench_gpu(mesh: &str, env: Option<&str>, frames: usize, materials: Vec<Material>) -> Result<()> {
    let mesh = inputs::load_mesh(mesh)?;
    let env = inputs::load_env(env)?;
    let table = bake(&mesh, &BakeParams::paper(), &BakeOptions { direction_masks: true, ..Default::default() })?.table;
    println!("adapter: {}", mirrorbake_gpu::adapter_info()?);
    let sizes = [(512, 512), (1920, 1080)];
    let mut rows = mirrorbake_gpu::bench(&mesh, Some(&table), &env, &sizes, frames)?;
    // Hybrid with round one's table flag: the same table without its masks
    let table_masks = table.masks.clone();
    let table_flag = Table { masks: None, ..table };
    let again = mirrorbake_gpu::bench(&mesh, Some(&table_flag), &env, &sizes, frames)?;
    let mut named: Vec<(String, mirrorbake_gpu::BenchRow)> = rows.drain(..).map(|r| (r.mode.name().to_string(), r)).collect();
    for r in again.into_iter().filter(|r| r.mode == Mode::Hybrid) {
        let at = named.iter().position(|(_, q)| q.mode == Mode::Hybrid && (q.width, q.height) == (r.width, r.height)).map_or(named.len(), |i| i + 1);
        named.insert(at, ("hybrid (table flag)".into(), r));
    }
    // Every mode again with each metal
    for &mat in &materials[1..] {
        let mut renderer = mirrorbake_gpu::GpuRenderer::new(&mesh, Some(&table_flag), &env)?;
        renderer.set_direction_masks(table_masks.as_ref().expect("baked with masks"))?;
        renderer.material = mat;
        let metal_rows = mirrorbake_gpu::bench_with(&renderer, &mirrorbake_gpu::framing_camera(&mesh), &sizes, frames)?;
        named.extend(metal_rows.into_iter().map(|r| (format!("{}, {mat}", r.mode.name()), r)));
    }
    println!("{} on the GPU, median of {frames} frames:\n", mesh.source());
    println!("| mode | size | ms per frame | × envmap | × raytrace | traced share |\n|---|---|---|---|---|---|");
    for (name, r) in &named {
        // raytrace of the same material and size
        let suffix = |n: &str| n.split_once(", ").map(|(_, m)| m.to_string());
        let raytrace = named.iter().find(|(n, q)| q.mode == Mode::Raytrace && (q.width, q.height) == (r.width, r.height) && suffix(n) == suffix(name)).map_or(f64::NAN, |(_, q)| q.median_ms);
        let traced = r.traced_share.map_or(String::new(), |s| format!("{:.1} %", 100.0 * s));
        println!("| {name} | {}×{} | {:.3} | {:.2} | {:.2} | {traced} |", r.width, r.height, r.median_ms, r.ratio_to_envmap, r.median_ms / raytrace);
    }
    Ok(())
}
