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
    /// Bake throughput (rays/s): the first rays alone (the rays Embree is given) and whole bakes;
    /// and `mirrorbake bake teapot`'s wall time, process start to table written.
    Bake {
        /// Meshes to bake. Default: ../shared/assets/mesh/{teapot,bunny}.obj when present (the
        /// meshes `embree_rays.py` defaults to), else the built-in teapot.
        #[arg(long)]
        mesh: Vec<String>,
        /// Repetitions; the median is reported.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Worker thread counts to measure, e.g. 1,2. Default: 1 and all cores.
        #[arg(long, value_delimiter = ',')]
        threads: Vec<usize>,
        /// Also run ../shared/bench/embree_rays.py with this Python (one with `embreex` and
        /// numpy) on the same meshes and thread counts, and print our rate over Embree's. A mesh
        /// that is no OBJ file (`teapot:56`, PLY, …) is written to a temporary OBJ for it (the script holds
        /// every ray in memory: about 80 bytes per ray at its peak, 2.2 GB at 100 k vertices, 20 GB at 1 M).
        #[arg(long, value_name = "PYTHON")]
        embree: Option<PathBuf>,
        /// One JSON object per line instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Bake time, table bytes and peak memory against mesh size: `mirrorbake bake teapot:S` for
    /// each S, each in a process of its own, as a table and a log-log plot.
    Scale {
        /// Segments per patch edge of `teapot:S` (64 S² − 8 S triangles, ~32 S² vertices).
        #[arg(long, value_delimiter = ',', default_value = "6,10,20,32,56,100,177")]
        segments: Vec<u32>,
        /// Worker threads of each bake. Default: all cores.
        #[arg(long)]
        threads: Option<usize>,
        /// Also bake each on the GPU (`bake --gpu`), after the CPU.
        #[arg(long)]
        gpu: bool,
        /// Write the plot (PNG) here.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// One JSON object per line instead of a table.
        #[arg(long)]
        json: bool,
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
        What::Bake { mesh, repeat, threads, embree, json } => bench_bake(mesh, repeat.max(1), threads, embree, json),
        What::Scale { segments, threads, gpu, plot, json } => bench_scale(&segments, threads, gpu, plot.as_deref(), json),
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

/// Where `../shared` is for a build of this checkout.
fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

fn bench_bake(meshes: Vec<String>, repeat: usize, threads: Vec<usize>, embree: Option<PathBuf>, json: bool) -> Result<()> {
    let meshes = if meshes.is_empty() {
        let files: Vec<String> = ["teapot.obj", "bunny.obj"].iter().map(|f| shared_dir().join("assets/mesh").join(f)).filter(|p| p.exists()).map(|p| p.display().to_string()).collect();
        if files.is_empty() {
            eprintln!("note: ../shared/assets/mesh not found; benchmarking the built-in teapot only");
            vec!["teapot".to_string()]
        } else {
            files
        }
    } else {
        meshes
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = if threads.is_empty() { if cores > 1 { vec![1, cores] } else { vec![1] } } else { threads };
    anyhow::ensure!(threads.iter().all(|&t| t > 0), "--threads: every count must be at least 1");
    let script = shared_dir().join("bench/embree_rays.py");
    if embree.is_some() {
        anyhow::ensure!(script.exists(), "--embree: {} not found", script.display());
    }
    let params = BakeParams::paper();
    let scratch = scratch_dir("mirrorbake-bench-")?;
    let dir = scratch.path();
    if !json {
        println!("Rays/s, median of {repeat}. First rays: each vertex's 257 reflected sample rays, closest hit only (the rays embree_rays.py traces, each walked; ours, as the bake's, prove most of those that leave at once without a walk: the escape cut); bake: whole paths, K = 8.\n");
        println!("| mesh | vertices | threads | first rays/s | bake rays/s | bake (s) | Embree rays/s | first rays × Embree |\n|---|---|---|---|---|---|---|---|");
    }
    for spec in &meshes {
        let mesh = inputs::load_mesh(spec)?;
        let bvh = mirrorbake_bake::Bvh::build(&mesh);
        let tracer = mirrorbake_bake::Tracer::with_offset_scale(&mesh, &bvh, params.offset_scale);
        let first_rays = (mesh.vertex_count() * params.layout.count()) as f64;
        // Written once per mesh, for every thread count
        let obj = match &embree {
            Some(_) => Some(embree_obj(spec, &mesh, dir)?),
            None => None,
        };
        for &t in &threads {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
            let (mut first, mut baked, mut bake_secs) = (vec![], vec![], vec![]);
            for _ in 0..repeat {
                let start = Instant::now();
                std::hint::black_box(pool.install(|| mirrorbake_bake::first_hit::first_hits(&tracer, &params)));
                first.push(first_rays / start.elapsed().as_secs_f64());
                let out = bake(&mesh, &params, &BakeOptions { threads: Some(t), ..Default::default() })?;
                baked.push(out.report.rays_per_sec);
                bake_secs.push(out.report.bake_secs);
            }
            let embree_rate = match (&embree, &obj) {
                (Some(python), Some(obj)) => Some(embree_rays(python, &script, obj, t, repeat)?),
                _ => None,
            };
            // Embree's script reports its best run: ours over it is best over best
            let best = first.iter().copied().fold(0.0, f64::max);
            let vs_embree = embree_rate.map(|e| best / e);
            let (first, baked, bake_secs) = (median(first), median(baked), median(bake_secs));
            let name = std::path::Path::new(spec).file_name().map_or(spec.clone(), |f| f.to_string_lossy().into_owned());
            if json {
                println!("{}", serde_json::json!({
                    "mesh": name, "vertices": mesh.vertex_count(), "threads": t, "repeat": repeat, "first_rays": first_rays,
                    "first_rays_per_s": first, "first_rays_per_s_best": best, "bake_rays_per_s": baked, "bake_secs": bake_secs,
                    "embree_rays_per_s": embree_rate, "first_rays_over_embree": vs_embree,
                }));
            } else {
                let m = |r: f64| format!("{:.2} M", r / 1e6);
                println!("| {name} | {} | {t} | {} | {} | {bake_secs:.3} | {} | {} |", mesh.vertex_count(), m(first), m(baked), embree_rate.map_or("–".into(), m), vs_embree.map_or("–".into(), |r| format!("{r:.2}")));
            }
        }
    }
    // The whole command, as a user runs it, in the default preset and the paper's
    let exe = std::env::current_exe().context("locating the mirrorbake binary")?;
    for preset in ["compact", "paper"] {
        let mut walls = vec![];
        for _ in 0..repeat {
            let start = Instant::now();
            let status = std::process::Command::new(&exe)
                .args(["bake", "teapot", "--preset", preset, "-o"])
                .arg(dir.join("teapot.mbt"))
                .stdout(std::process::Stdio::null())
                .status()?;
            anyhow::ensure!(status.success(), "mirrorbake bake teapot failed");
            walls.push(start.elapsed().as_secs_f64());
        }
        if json {
            println!("{}", serde_json::json!({"command": format!("mirrorbake bake teapot --preset {preset}"), "threads": cores, "median_secs": median(walls)}));
        } else {
            println!("\n`mirrorbake bake teapot --preset {preset}` ({cores} threads), process start to table written: median {:.3} s over {repeat} runs", median(walls));
        }
    }
    Ok(())
}

/// A fresh folder under the system's temporary folder (`$TMPDIR`) for a bench's files, removed
/// when it is dropped: when the bench ends, with an error too.
fn scratch_dir(prefix: &str) -> Result<tempfile::TempDir> {
    tempfile::Builder::new().prefix(prefix).tempdir().with_context(|| format!("creating a folder in {}", std::env::temp_dir().display()))
}

/// The OBJ file `embree_rays.py` (which reads OBJ only) is given for `spec`: an OBJ file itself;
/// any other mesh (a built-in such as `teapot:56`, PLY, STL, glTF) as loaded, written into `dir`
/// with its normals, every coordinate in Rust's shortest round-trip form, so that the script's
/// f32 positions and its rays are the bake's.
fn embree_obj(spec: &str, mesh: &mirrorbake_core::mesh::Mesh, dir: &std::path::Path) -> Result<PathBuf> {
    let path = std::path::Path::new(spec);
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")) {
        return Ok(path.to_path_buf());
    }
    use std::io::Write;
    let stem = path.file_stem().map_or(spec.to_string(), |f| f.to_string_lossy().into_owned());
    let out = dir.join(format!("{}.obj", stem.replace(':', "-")));
    let mut w = std::io::BufWriter::new(std::fs::File::create(&out).with_context(|| format!("writing {}", out.display()))?);
    for p in mesh.positions() {
        writeln!(w, "v {:?} {:?} {:?}", p.x, p.y, p.z)?;
    }
    for n in mesh.normals() {
        writeln!(w, "vn {:?} {:?} {:?}", n.x, n.y, n.z)?;
    }
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| i + 1);
        writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
    }
    w.flush().with_context(|| format!("writing {}", out.display()))?;
    Ok(out)
}

/// Embree's rays/s on `mesh`'s first rays at `threads` threads, from `embree_rays.py` (an OBJ
/// file; it builds the same rays from the file's normals).
fn embree_rays(python: &std::path::Path, script: &std::path::Path, mesh: &std::path::Path, threads: usize, repeat: usize) -> Result<f64> {
    let out = std::process::Command::new(python)
        .arg(script)
        .arg(mesh)
        .args(["--threads", &threads.to_string(), "--repeat", &repeat.to_string()])
        .output()
        .with_context(|| format!("--embree: running {}", python.display()))?;
    anyhow::ensure!(out.status.success(), "--embree: {} failed: {}", script.display(), String::from_utf8_lossy(&out.stderr).trim());
    let line = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(line.trim()).with_context(|| format!("--embree: reading {}'s output {line:?}", script.display()))?;
    let rate = v[format!("mrays_per_s_{threads}t")].as_f64().with_context(|| format!("--embree: no mrays_per_s_{threads}t in {line:?}"))?;
    Ok(rate * 1e6)
}

/// One `mirrorbake bake` child: its report (JSON) and its peak resident memory.
struct ChildBake {
    report: serde_json::Value,
    peak_rss_bytes: u64,
    wall_secs: f64,
}

/// Runs `mirrorbake bake ARGS --json` as a child and reads its peak RSS from `wait4`'s rusage
/// (the child's own, unlike getrusage(RUSAGE_CHILDREN), which is the largest of all children).
fn child_bake(args: &[String]) -> Result<ChildBake> {
    let exe = std::env::current_exe().context("locating the mirrorbake binary")?;
    let start = Instant::now();
    let mut child = std::process::Command::new(&exe).arg("bake").args(args).arg("--json").stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn()?;
    // Drain both pipes before waiting (stderr on a thread of its own), so neither can fill up
    // and block the child
    use std::io::Read;
    let mut err_pipe = child.stderr.take().context("child stderr")?;
    let stderr_reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = err_pipe.read_to_string(&mut text);
        text
    });
    let mut stdout = String::new();
    child.stdout.take().context("child stdout")?.read_to_string(&mut stdout)?;
    let stderr = stderr_reader.join().unwrap_or_default();
    let mut status = 0;
    // SAFETY: rusage is plain data that wait4 fills; the pid is our child's, not yet reaped
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    anyhow::ensure!(pid > 0, "waiting for `mirrorbake bake {}`: {}", args.join(" "), std::io::Error::last_os_error());
    let wall_secs = start.elapsed().as_secs_f64();
    anyhow::ensure!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "`mirrorbake bake {}` failed: {}", args.join(" "), stderr.trim());
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).with_context(|| format!("reading the report of `mirrorbake bake {}`", args.join(" ")))?;
    // ru_maxrss is in KiB on Linux
    Ok(ChildBake { report, peak_rss_bytes: usage.ru_maxrss as u64 * 1024, wall_secs })
}

fn bench_scale(segments: &[u32], threads: Option<usize>, gpu: bool, plot_path: Option<&std::path::Path>, json: bool) -> Result<()> {
    use mirrorbake_render::plot::{plot, PlotOptions, Series};
    let scratch = scratch_dir("mirrorbake-scale-")?;
    let dir = scratch.path();
    let bakers: &[(&str, bool)] = if gpu { &[("cpu", false), ("gpu", true)] } else { &[("cpu", false)] };
    if !json {
        println!("`mirrorbake bake teapot:S` (compact preset), each in its own process:\n");
        println!("| baker | S | vertices | rays | bake (s) | rays/s | table bytes | bytes/vertex | peak RSS | process (s) |\n|---|---|---|---|---|---|---|---|---|---|");
    }
    // (vertices, bake s, table MB, peak RSS MB) per baker
    let mut rows: Vec<Vec<(f64, f64, f64, f64)>> = vec![vec![]; bakers.len()];
    for &seg in segments {
        for (b, &(name, on_gpu)) in bakers.iter().enumerate() {
            let out = dir.join(format!("teapot-{seg}.mbt"));
            let mut args = vec![format!("teapot:{seg}"), "-o".into(), out.display().to_string()];
            if let Some(t) = threads {
                args.extend(["--threads".into(), t.to_string()]);
            }
            if on_gpu {
                args.push("--gpu".into());
            }
            let c = child_bake(&args)?;
            let r = &c.report;
            let num = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
            let (vertices, secs, bytes) = (num("vertices"), num("bake_secs"), num("table_bytes"));
            rows[b].push((vertices, secs, bytes / 1e6, c.peak_rss_bytes as f64 / 1e6));
            if json {
                println!("{}", serde_json::json!({"baker": name, "segments": seg, "vertices": vertices, "rays": num("rays_traced"), "bake_secs": secs, "rays_per_sec": num("rays_per_sec"), "table_bytes": bytes, "peak_rss_bytes": c.peak_rss_bytes, "process_secs": c.wall_secs}));
            } else {
                println!("| {name} | {seg} | {vertices} | {} | {secs:.2} | {:.2} M | {bytes} | {:.1} | {:.0} MB | {:.2} |", num("rays_traced"), num("rays_per_sec") / 1e6, bytes / vertices, c.peak_rss_bytes as f64 / 1e6, c.wall_secs);
            }
            let _ = std::fs::remove_file(&out);
        }
    }
    drop(scratch);
    if let Some(path) = plot_path {
        let opts = PlotOptions { log_x: true, log_y: true, lines: true, ..Default::default() };
        let series = |f: &dyn Fn(&(f64, f64, f64, f64)) -> f64, what: &str| -> Vec<Series> {
            rows.iter().zip(bakers).map(|(r, (name, _))| Series { label: format!("{what} ({name})"), points: r.iter().map(|p| (p.0, f(p))).collect() }).collect()
        };
        let time = plot("bake time against vertices (teapot:S)", "vertices", "bake time (s)", &series(&|p| p.1, "bake"), &opts);
        let mut sizes = series(&|p| p.2, "table MB");
        sizes.extend(series(&|p| p.3, "peak RSS MB"));
        let bytes = plot("table bytes and peak memory against vertices", "vertices", "MB", &sizes, &opts);
        // The two plots one above the other
        let mut data = time.data.clone();
        data.extend_from_slice(&bytes.data);
        mirrorbake_assets::write_png_rgb8(path, time.width, time.height + bytes.height, &data)?;
        eprintln!("wrote {}", path.display());
    }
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
