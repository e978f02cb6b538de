//! `mirrorbake study`: every number of the accuracy study, re-runnable. For each study scene it
//! renders `raytrace` as the truth and every other mode with every table variant (sample layout ×
//! file encoding), all with the same pixel samples, and writes a markdown and JSON table, plots
//! (error vs table bytes, error vs render time) and FLIP heatmaps to `out/study/`.

use super::inputs;
use crate::progress;
use anyhow::{Context, Result};
use mirrorbake_core::camera::Camera;
use mirrorbake_core::dirs::SampleLayout;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::material::Material;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::encoding::Encoding;
use mirrorbake_core::table::{BakeParams, Table};
use mirrorbake_core::view::View;
use mirrorbake_render::compare::{compare, flip_heatmap};
use mirrorbake_render::modes::hybrid::HybridFlag;
use mirrorbake_render::plot::{plot, PlotOptions, Series};
use mirrorbake_render::Scene;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Output folder.
    #[arg(short, long, default_value = "out/study")]
    pub out: PathBuf,
    /// Samples per pixel for every render (the figures use 256).
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// Image size WxH.
    #[arg(long, default_value = "512x512", value_parser = super::render::parse_size)]
    pub size: (u32, u32),
    /// Sample layouts to bake (comma-separated presets or latlong:AxR).
    #[arg(long, default_value = "coarse,paper,fine", value_delimiter = ',')]
    pub layouts: Vec<String>,
    /// File encodings to measure (comma-separated; see `mirrorbake bake --help`).
    #[arg(
        long,
        default_value = "paper,compact,sparse+oct16+zstd,flags",
        value_delimiter = ','
    )]
    pub encodings: Vec<String>,
    /// Also measure the chained-table experiment (table-pixel re-deriving the first reflections).
    #[arg(long)]
    pub chain: bool,
    /// Also render hybrid (table flag) on the GPU with every table, against the same CPU truth.
    #[arg(long)]
    pub gpu: bool,
    /// Re-draw study.md and the plots from a previous run's study.json (into --out) instead of
    /// rendering.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Only these scenes (teapot_studio, teapot_spout_city, bunny_city). Default: all.
    #[arg(long, value_delimiter = ',')]
    pub scenes: Vec<String>,
    /// Also run every scene with this metal (a preset of `render --metal`, docs/metals.md), each
    /// mode against `raytrace` with the same metal: its rows and plots are the scene's name with
    /// `_METAL`.
    #[arg(long)]
    pub metal: Option<String>,
}

/// One study scene: the shared reference scenes' cameras (`../shared/reference/scenes.json`).
#[derive(Clone)]
struct StudyScene {
    name: &'static str,
    mesh: &'static str,
    env: &'static str,
    camera: Camera,
}

fn study_scenes() -> Vec<StudyScene> {
    let shared =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/mesh/bunny.obj");
    let cam = |o: [f32; 3], t: [f32; 3], fov: f32| Camera {
        origin: Vec3::from(o),
        target: Vec3::from(t),
        up: Vec3::Y,
        fov_y_deg: fov,
    };
    let mut s = vec![
        StudyScene {
            name: "teapot_studio",
            mesh: "teapot",
            env: "studio",
            camera: cam([2.6, 1.6, 4.2], [0.0, 0.0, 0.0], 35.0),
        },
        StudyScene {
            name: "teapot_spout_city",
            mesh: "teapot",
            env: "city",
            camera: cam([2.2, 0.5, 1.2], [0.9, 0.1, 0.0], 30.0),
        },
    ];
    if shared.exists() {
        let path: &'static str = Box::leak(shared.display().to_string().into_boxed_str());
        s.push(StudyScene {
            name: "bunny_city",
            mesh: path,
            env: "city",
            camera: cam([0.0, 0.6, 4.5], [0.0, 0.0, 0.0], 35.0),
        });
    } else {
        eprintln!(
            "note: {} not found; the bunny scene is skipped",
            shared.display()
        );
    }
    s
}

/// One measured render of a table variant.
#[derive(Clone, Copy)]
enum Run {
    /// `table-vertex` or `table-pixel` as shipped.
    Table(Mode),
    /// `table-pixel` with chained tables (the item-3 experiment).
    Chained,
    /// `hybrid` with round one's table flag (the conservative flag runs once per scene).
    TableFlag,
}

/// study.json: the settings and one row per render.
#[derive(Serialize, Deserialize)]
struct StudyFile {
    width: u32,
    height: u32,
    spp: u32,
    rows: Vec<Row>,
}

#[derive(Serialize, Deserialize, Clone)]
struct Row {
    scene: String,
    mode: String,
    layout: String,
    encoding: String,
    table_bytes: u64,
    bake_secs: f64,
    render_ms: f64,
    psnr_masked_db: f64,
    flip_masked: f64,
    traced_share: f64,
    /// Hybrid: the share of object samples left untraced whose traced path reflects on the
    /// object again (k ≥ 2 or trapped), found by tracing every sample.
    #[serde(default)]
    missed_share: Option<f64>,
    secondary_rays: u64,
}

pub fn run(a: Args) -> Result<()> {
    std::fs::create_dir_all(a.out.join("heatmaps"))
        .with_context(|| format!("{}: cannot create the output folder", a.out.display()))?;
    if let Some(path) = &a.from {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let file: StudyFile = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a study.json of this version", path.display()))?;
        return write_outputs(&a.out, &file);
    }
    let encodings: Vec<(String, Encoding)> = a
        .encodings
        .iter()
        .map(|e| {
            Encoding::parse(e)
                .map(|enc| (e.clone(), enc))
                .map_err(anyhow::Error::msg)
        })
        .collect::<Result<_>>()?;
    let layouts: Vec<SampleLayout> = a
        .layouts
        .iter()
        .map(|l| SampleLayout::parse(l).map_err(anyhow::Error::msg))
        .collect::<Result<_>>()?;
    let mut materials = vec![Material::Mirror];
    if let Some(m) = &a.metal {
        materials.push(Material::preset(m).map_err(|e| anyhow::anyhow!("--metal: {e}"))?);
    }
    let mut rows: Vec<Row> = vec![];
    for (sc, material) in study_scenes()
        .into_iter()
        .filter(|s| a.scenes.is_empty() || a.scenes.iter().any(|n| n == s.name))
        .flat_map(|s| materials.iter().map(move |&m| (s.clone(), m)))
    {
        // Rows, plots and heatmaps of a metal go under the scene's name with its own
        let name = if material.is_mirror() { sc.name.to_string() } else { format!("{}_{material}", sc.name) };
        let mesh = inputs::load_mesh(sc.mesh)?;
        let env = inputs::load_env(Some(sc.env))?;
        let view = View {
            camera: sc.camera,
            width: a.size.0,
            height: a.size.1,
            spp: a.spp,
            max_bounces: 8,
            exposure: 0.0,
            env_rotate_deg: 0.0,
        };
        let mut scene = Scene::new(mesh.clone(), None, env.clone())?;
        scene.material = material;
        let pb = progress::bar(view.height as u64, "raytrace");
        let pb2 = pb.clone();
        scene.progress = Some(std::sync::Arc::new(move |d, _| pb2.set_position(d as u64)));
        let truth = scene.render(Mode::Raytrace, &view)?;
        pb.finish_and_clear();
        let envmap = scene.render(Mode::Envmap, &view)?;
        let m = compare(&envmap.image, &truth.image, Some(&truth.mask), 0.0)?;
        eprintln!(
            "{}: raytrace {:.0} ms, envmap {:.2} dB",
            name.as_str(),
            truth.stats.render_ms,
            m.psnr_masked_db.unwrap_or(f64::NAN)
        );
        let base = |mode: &str, layout: &str, encoding: &str| Row {
            scene: name.clone(),
            mode: mode.into(),
            layout: layout.into(),
            encoding: encoding.into(),
            table_bytes: 0,
            bake_secs: 0.0,
            render_ms: 0.0,
            psnr_masked_db: f64::NAN,
            flip_masked: f64::NAN,
            traced_share: 0.0,
            missed_share: None,
            secondary_rays: 0,
        };
        rows.push(Row {
            render_ms: truth.stats.render_ms,
            psnr_masked_db: 100.0,
            flip_masked: 0.0,
            traced_share: 1.0,
            secondary_rays: truth.stats.secondary_rays,
            ..base("raytrace", "-", "-")
        });
        rows.push(Row {
            render_ms: envmap.stats.render_ms,
            psnr_masked_db: m.psnr_masked_db.unwrap_or(f64::NAN),
            flip_masked: m.flip_masked.unwrap_or(f64::NAN),
            ..base("envmap", "-", "-")
        });
        heatmap(&a.out, name.as_str(), "envmap", &envmap.image, &truth.image)?;
        // hybrid with the conservative flag: no table; its bytes are the direction masks'
        scene.audit_misses = true;
        scene.hybrid_flag = HybridFlag::Conservative;
        let start = std::time::Instant::now();
        let mask_bytes = scene.direction_masks().bytes() as u64;
        let mask_secs = start.elapsed().as_secs_f64();
        let hybrid = scene.render(Mode::Hybrid, &view)?;
        let m = compare(&hybrid.image, &truth.image, Some(&truth.mask), 0.0)?;
        let missed = hybrid.stats.missed_samples.unwrap_or(0) as f64
            / hybrid.stats.object_samples.max(1) as f64;
        eprintln!(
            "  hybrid: masks {mask_bytes} B in {:.2} s, {:.2} dB, traced {:.1} %, missed {:.4} %",
            mask_secs,
            m.psnr_masked_db.unwrap_or(f64::NAN),
            100.0 * hybrid.stats.traced_share(),
            100.0 * missed
        );
        heatmap(&a.out, name.as_str(), "hybrid", &hybrid.image, &truth.image)?;
        rows.push(Row {
            table_bytes: mask_bytes,
            bake_secs: mask_secs,
            render_ms: hybrid.stats.render_ms,
            psnr_masked_db: m.psnr_masked_db.unwrap_or(f64::NAN),
            flip_masked: m.flip_masked.unwrap_or(f64::NAN),
            traced_share: hybrid.stats.traced_share(),
            missed_share: Some(missed),
            secondary_rays: hybrid.stats.secondary_rays,
            ..base("hybrid conservative", "-", "masks")
        });
        for layout in &layouts {
            let baked = inputs::bake_with_progress(
                &mesh,
                &BakeParams {
                    layout: *layout,
                    ..BakeParams::paper()
                },
                None,
                false,
            )?;
            for (enc_name, enc) in &encodings {
                let bytes = baked.table.encode(*enc);
                let table = Table::from_bytes(enc_name, &bytes)?;
                let mut scene = Scene::new(mesh.clone(), Some(table.clone()), env.clone())?;
                scene.material = material;
                // One row of this table: compared with the truth, printed as it comes
                let measured = |label: &str,
                                image: &mirrorbake_core::image::RgbImage,
                                render_ms: f64,
                                traced_share: f64,
                                missed_share: Option<f64>,
                                secondary_rays: u64|
                 -> Result<Row> {
                    let m = compare(image, &truth.image, Some(&truth.mask), 0.0)?;
                    let (psnr_masked_db, flip_masked) = (
                        m.psnr_masked_db.unwrap_or(f64::NAN),
                        m.flip_masked.unwrap_or(f64::NAN),
                    );
                    let missed = missed_share
                        .map(|m| format!("  missed {:.3} %", 100.0 * m))
                        .unwrap_or_default();
                    eprintln!("  {label:<12} {:<14} {enc_name:<20} {:>9} B  {psnr_masked_db:6.2} dB  FLIP {flip_masked:.4}  {render_ms:7.0} ms  traced {:4.1} %{missed}", layout.to_string(), bytes.len(), 100.0 * traced_share);
                    Ok(Row {
                        table_bytes: bytes.len() as u64,
                        bake_secs: baked.report.bake_secs,
                        render_ms,
                        psnr_masked_db,
                        flip_masked,
                        traced_share,
                        missed_share,
                        secondary_rays,
                        ..base(label, &layout.to_string(), enc_name)
                    })
                };
                let mut runs: Vec<Run> = vec![];
                if !table.is_flag_only() {
                    runs.extend([Run::Table(Mode::TableVertex), Run::Table(Mode::TablePixel)]);
                    // The chained-table experiment renders the mirror only
                    if a.chain && material.is_mirror() {
                        runs.push(Run::Chained);
                    }
                }
                runs.push(Run::TableFlag);
                for run in runs {
                    scene.first_hits = None;
                    scene.hybrid_flag = HybridFlag::default();
                    let (mode, label) = match run {
                        Run::Table(mode) => (mode, mode.name().to_string()),
                        Run::Chained => {
                            scene.enable_chained_tables();
                            (Mode::TablePixel, "table-chain".to_string())
                        }
                        Run::TableFlag => {
                            scene.hybrid_flag = HybridFlag::TableSamples;
                            scene.audit_misses = true;
                            (Mode::Hybrid, "hybrid table".to_string())
                        }
                    };
                    let out = scene.render(mode, &view)?;
                    if *layout == SampleLayout::PAPER && enc_name == "paper" {
                        heatmap(
                            &a.out,
                            name.as_str(),
                            &label.replace([' ', '='], ""),
                            &out.image,
                            &truth.image,
                        )?;
                    }
                    let missed = out
                        .stats
                        .missed_samples
                        .map(|m| m as f64 / out.stats.object_samples.max(1) as f64);
                    rows.push(measured(
                        &label,
                        &out.image,
                        out.stats.render_ms,
                        out.stats.traced_share(),
                        missed,
                        out.stats.secondary_rays,
                    )?);
                }
                if a.gpu {
                    let mut gpu = mirrorbake_gpu::GpuRenderer::new(&mesh, Some(&table), &env)?;
                    gpu.material = material;
                    // Warm-up (pipeline compilation), then the timed render
                    gpu.render(Mode::Hybrid, &View { spp: 1, ..view })?;
                    let start = std::time::Instant::now();
                    let (image, counts) = gpu.render_counted(Mode::Hybrid, &view)?;
                    let render_ms = start.elapsed().as_secs_f64() * 1e3;
                    rows.push(measured(
                        "hybrid gpu",
                        &image,
                        render_ms,
                        counts.traced_share(),
                        None,
                        counts.secondary_rays,
                    )?);
                }
            }
        }
    }
    write_outputs(
        &a.out,
        &StudyFile {
            width: a.size.0,
            height: a.size.1,
            spp: a.spp,
            rows,
        },
    )
}

fn heatmap(
    out: &std::path::Path,
    scene: &str,
    mode: &str,
    image: &mirrorbake_core::image::RgbImage,
    truth: &mirrorbake_core::image::RgbImage,
) -> Result<()> {
    let map = flip_heatmap(image, truth, 0.0)?;
    mirrorbake_assets::write_png_rgb8(
        &out.join(format!("heatmaps/{scene}_{mode}.png")),
        map.width,
        map.height,
        &map.data,
    )?;
    Ok(())
}

/// PSNR drawn at most this high: exact renders (100 dB) sit at the top, apart from near-exact ones.
const PLOT_CAP_DB: f64 = 80.0;

fn write_outputs(out: &std::path::Path, file: &StudyFile) -> Result<()> {
    let rows = &file.rows;
    let mut md = String::new();
    let _ = writeln!(md, "# mirrorbake study\n\n{}×{}, {} spp for every mode (the same pixel samples), K = 8; errors against `raytrace` inside the object's mask. Re-run: `mirrorbake study --spp {}`.\n", file.width, file.height, file.spp, file.spp);
    let _ = writeln!(md, "| scene | mode | layout | encoding | table bytes | bake s | render ms | masked PSNR dB | FLIP | traced | missed |\n|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.2} | {:.0} | {:.2} | {:.4} | {:.1} % | {} |",
            r.scene,
            r.mode,
            r.layout,
            r.encoding,
            r.table_bytes,
            r.bake_secs,
            r.render_ms,
            r.psnr_masked_db,
            r.flip_masked,
            100.0 * r.traced_share,
            r.missed_share
                .map(|m| format!("{:.3} %", 100.0 * m))
                .unwrap_or_else(|| "-".into())
        );
    }
    super::write_text(&out.join("study.md"), &md)?;
    super::write_text(
        &out.join("study.json"),
        &serde_json::to_string_pretty(file)?,
    )?;
    // Plots, one pair per scene: a series per mode. Render times are the CPU's (the GPU rows ran
    // on whatever adapter the study found, lavapipe here, so they stay out of the time plot).
    let scenes: std::collections::BTreeSet<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
    let opts = PlotOptions {
        width: 900,
        height: 560,
        log_x: true,
        ..PlotOptions::default()
    };
    for scene in scenes {
        let of_scene: Vec<&Row> = rows.iter().filter(|r| r.scene == scene).collect();
        let mut modes: Vec<&str> = vec![];
        for r in &of_scene {
            if !modes.contains(&r.mode.as_str()) {
                modes.push(&r.mode);
            }
        }
        let series = |x: &dyn Fn(&Row) -> f64, keep: &dyn Fn(&Row) -> bool| -> Vec<Series> {
            modes
                .iter()
                .map(|&m| Series {
                    label: m.to_string(),
                    points: of_scene
                        .iter()
                        .filter(|r| r.mode == m && keep(r))
                        .map(|r| (x(r), r.psnr_masked_db.min(PLOT_CAP_DB)))
                        .collect(),
                })
                .filter(|s| !s.points.is_empty())
                .collect()
        };
        let y_label = "masked PSNR (dB)";
        let p = plot(
            &format!("{scene}: error vs table size (exact at {PLOT_CAP_DB})"),
            "table bytes",
            y_label,
            &series(&|r| r.table_bytes as f64, &|r| r.table_bytes > 0),
            &opts,
        );
        mirrorbake_assets::write_png_rgb8(
            &out.join(format!("psnr_vs_bytes_{scene}.png")),
            p.width,
            p.height,
            &p.data,
        )?;
        let p = plot(
            &format!("{scene}: error vs CPU render time (exact at {PLOT_CAP_DB})"),
            "render ms",
            y_label,
            &series(&|r| r.render_ms, &|r| !r.mode.ends_with("gpu")),
            &opts,
        );
        mirrorbake_assets::write_png_rgb8(
            &out.join(format!("psnr_vs_time_{scene}.png")),
            p.width,
            p.height,
            &p.data,
        )?;
    }
    println!("{md}");
    eprintln!("wrote {}", out.display());
    Ok(())
}
