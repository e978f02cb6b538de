//! `mirrorbake demo`: the method in one command. Bakes the built-in teapot, renders every mode
//! from a view where the spout and lid reflect the body, compares each with `raytrace`, and
//! writes images, error heatmaps, a Figure-3-style comparison and a report to `out/demo/`.

use super::inputs;
use anyhow::{Context, Result};
use mirrorbake_core::camera::Camera;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::BakeParams;
use mirrorbake_core::view::View;
use mirrorbake_render::compare::{compare, flip_heatmap, Metrics};
use mirrorbake_render::figure::{side_by_side, to_base64_png, FigureStyle, RgbImage8};
use mirrorbake_render::{RenderOutput, Scene};
use std::fmt::Write as _;
use super::write_text;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Output folder.
    #[arg(short, long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Mesh file or built-in name.
    #[arg(long, default_value = "teapot")]
    pub mesh: String,
    /// Environment map or built-in name. Default: city.
    #[arg(long)]
    pub env: Option<String>,
    /// Image size WxH.
    #[arg(long, default_value = "512x512", value_parser = super::render::parse_size)]
    pub size: (u32, u32),
    /// Samples per pixel for every mode (the same pixel samples for all, so errors compare modes, not noise).
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Worker threads. Default: all cores.
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub material: super::render::MaterialArgs,
}

/// The demo view: the teapot from the front-right, the spout and the lid knob reflected in the body.
pub fn demo_camera() -> Camera {
    Camera { origin: Vec3::new(1.6, 1.5, 3.3), target: Vec3::new(0.15, 0.1, 0.0), up: Vec3::Y, fov_y_deg: 35.0 }
}

struct ModeResult {
    mode: Mode,
    out: RenderOutput,
    metrics: Metrics,
}

pub fn run(a: Args) -> Result<()> {
    let start = Instant::now();
    std::fs::create_dir_all(a.out.join("heatmaps")).with_context(|| format!("{}: cannot create the output folder", a.out.display()))?;
    let mesh = inputs::load_mesh(&a.mesh)?;
    let env_name = a.env.clone().unwrap_or_else(|| mirrorbake_assets::DEFAULT_ENV.to_string());
    let env = inputs::load_env(Some(&env_name))?;

    // Bake the paper's table
    let params = BakeParams::paper();
    let baked = inputs::bake_with_progress(&mesh, &params, a.threads, false)?;
    eprintln!("baked {} vertices × {} samples in {:.2} s", mesh.vertex_count(), params.layout.count(), baked.report.bake_secs);
    let table_path = a.out.join("teapot.mbt");
    baked.table.write(&table_path)?;
    let report = baked.report;

    // Render every mode with the same pixel samples
    let mut scene = Scene::new(mesh, Some(baked.table), env)?;
    scene.threads = a.threads;
    scene.material = a.material.resolve(&Default::default())?;
    if !scene.material.is_mirror() {
        eprintln!("material     {}", scene.material);
    }
    let view = View { camera: demo_camera(), width: a.size.0, height: a.size.1, spp: a.spp, max_bounces: params.max_bounces, exposure: 0.0, env_rotate_deg: 0.0 };
    let truth = scene.render(Mode::Raytrace, &view)?;
    eprintln!("raytrace     {:8.1} ms", truth.stats.render_ms);
    let mut results = vec![];
    for mode in [Mode::Envmap, Mode::TableVertex, Mode::TablePixel, Mode::Hybrid] {
        let out = scene.render(mode, &view)?;
        let metrics = compare(&out.image, &truth.image, Some(&truth.mask), view.exposure)?;
        eprintln!("{:<12} {:8.1} ms  masked PSNR {:6.2} dB  FLIP {:.4}", mode.name(), out.stats.render_ms, metrics.psnr_masked_db.unwrap_or(f64::NAN), metrics.flip_masked.unwrap_or(f64::NAN));
        results.push(ModeResult { mode, out, metrics });
    }
    let truth_metrics = compare(&truth.image, &truth.image, Some(&truth.mask), 0.0)?;
    results.push(ModeResult { mode: Mode::Raytrace, out: truth, metrics: truth_metrics });

    // Images, heatmaps, the figure
    let truth = &results.last().unwrap().out;
    for r in &results {
        mirrorbake_assets::write_image(&a.out.join(format!("{}.png", r.mode.name())), &r.out.image, view.exposure)?;
        mirrorbake_assets::write_image(&a.out.join(format!("{}.exr", r.mode.name())), &r.out.image, 0.0)?;
        if r.mode != Mode::Raytrace {
            let map = flip_heatmap(&r.out.image, &truth.image, view.exposure)?;
            mirrorbake_assets::write_png_rgb8(&a.out.join(format!("heatmaps/{}_flip.png", r.mode.name())), map.width, map.height, &map.data)?;
        }
    }
    mirrorbake_assets::write_mask_png(&a.out.join("mask.png"), view.width, view.height, &truth.mask)?;
    let pic = |m: Mode| RgbImage8::from_linear(&results.iter().find(|r| r.mode == m).unwrap().out.image, view.exposure);
    let (env_pic, vertex_pic, pixel_pic, rt_pic) = (pic(Mode::Envmap), pic(Mode::TableVertex), pic(Mode::TablePixel), pic(Mode::Raytrace));
    let figure = side_by_side(
        &[("environment mapping", &env_pic), ("paper: per vertex", &vertex_pic), ("ours: per pixel", &pixel_pic), ("ray tracing", &rt_pic)],
        &FigureStyle::default(),
    );
    mirrorbake_assets::write_png_rgb8(&a.out.join("figure3.png"), figure.width, figure.height, &figure.data)?;
    let heat = |m: Mode| flip_heatmap(&results.iter().find(|r| r.mode == m).unwrap().out.image, &truth.image, view.exposure);
    let (h_env, h_vertex, h_pixel, h_hybrid) = (heat(Mode::Envmap)?, heat(Mode::TableVertex)?, heat(Mode::TablePixel)?, heat(Mode::Hybrid)?);
    let heat_figure = side_by_side(
        &[("FLIP: envmap", &h_env), ("FLIP: per vertex", &h_vertex), ("FLIP: per pixel", &h_pixel), ("FLIP: hybrid", &h_hybrid)],
        &FigureStyle::default(),
    );
    mirrorbake_assets::write_png_rgb8(&a.out.join("heatmaps.png"), heat_figure.width, heat_figure.height, &heat_figure.data)?;

    // Report
    let total_secs = start.elapsed().as_secs_f64();
    let md = report_markdown(&report, &results, &view, &env_name, total_secs);
    write_text(&a.out.join("report.md"), &md)?;
    write_text(&a.out.join("report.html"), &report_html(&md, &figure, &heat_figure))?;
    let json = serde_json::json!({
        "bake": report,
        "view": view,
        "modes": results.iter().map(|r| serde_json::json!({"mode": r.mode.name(), "stats": r.out.stats, "metrics": r.metrics})).collect::<Vec<_>>(),
        "total_secs": total_secs,
    });
    write_text(&a.out.join("metrics.json"), &serde_json::to_string_pretty(&json)?)?;
    println!("{}", md);
    eprintln!("wrote {} in {:.1} s", a.out.display(), total_secs);
    Ok(())
}


fn report_markdown(report: &mirrorbake_bake::BakeReport, results: &[ModeResult], view: &View, env: &str, total_secs: f64) -> String {
    let mut s = String::new();
    let envmap_ms = results.iter().find(|r| r.mode == Mode::Envmap).map(|r| r.out.stats.render_ms).unwrap_or(f64::NAN);
    let _ = writeln!(s, "# mirrorbake demo\n");
    let _ = writeln!(s, "Utah teapot ({} vertices) under `{env}`, {}×{} at {} spp, K = {}. Every mode uses the same pixel samples; errors are against `raytrace`, inside the object's mask.\n", report.vertices, view.width, view.height, view.spp, view.max_bounces);
    let _ = writeln!(s, "![environment mapping | paper: per vertex | ours: per pixel | ray tracing](figure3.png)\n");
    let _ = writeln!(s, "## Bake\n");
    let _ = writeln!(s, "| samples per vertex | rays traced | bake | rays/s | table |\n|---|---|---|---|---|");
    let _ = writeln!(s, "| {} | {} | {:.2} s | {:.2} M | {:.2} MB |\n", report.samples_per_vertex, report.rays_traced, report.bake_secs, report.rays_per_sec / 1e6, report.table_bytes as f64 / 1e6);
    let _ = writeln!(s, "Share of samples that reflect on the teapot again (k ≥ 2 or trapped): {:.1} %.\n", 100.0 * report.self_reflecting_share);
    let _ = writeln!(s, "## Modes\n");
    let _ = writeln!(s, "| mode | render | × envmap | masked PSNR | FLIP (mask) | SSIM | mean rel. error | traced share |\n|---|---|---|---|---|---|---|---|");
    for r in results {
        let m = &r.metrics;
        let psnr = if r.mode == Mode::Raytrace { "reference".to_string() } else { format!("{:.2} dB", m.psnr_masked_db.unwrap_or(f64::NAN)) };
        let _ = writeln!(
            s,
            "| {} | {:.1} ms | {:.2} | {} | {:.4} | {:.4} | {:.4} | {:.1} % |",
            r.mode.name(),
            r.out.stats.render_ms,
            r.out.stats.render_ms / envmap_ms,
            psnr,
            m.flip_masked.unwrap_or(f64::NAN),
            m.ssim,
            m.mean_rel_error_masked.unwrap_or(f64::NAN),
            100.0 * r.out.stats.traced_share()
        );
    }
    let _ = writeln!(s, "\nError maps (FLIP against `raytrace`, magma: black = no visible difference):\n\n![heatmaps](heatmaps.png)\n");
    let _ = writeln!(s, "Total time, bake to report: {total_secs:.1} s. Re-run with `cargo run --release -- demo`.");
    s
}

/// A self-contained HTML page: the markdown as preformatted text around the embedded figures.
fn report_html(md: &str, figure: &RgbImage8, heat: &RgbImage8) -> String {
    let mut body = String::new();
    let mut in_table = false;
    for line in md.lines() {
        if line.starts_with("|---") {
            continue;
        }
        if let Some(cells) = line.strip_prefix('|') {
            if !in_table {
                body.push_str("<table>\n");
                in_table = true;
            }
            let row: Vec<String> = cells.trim_end_matches('|').split('|').map(|c| format!("<td>{}</td>", html_escape(c.trim()))).collect();
            body.push_str(&format!("<tr>{}</tr>\n", row.join("")));
            continue;
        }
        if in_table {
            body.push_str("</table>\n");
            in_table = false;
        }
        if let Some(h) = line.strip_prefix("## ") {
            body.push_str(&format!("<h2>{}</h2>\n", html_escape(h)));
        } else if let Some(h) = line.strip_prefix("# ") {
            body.push_str(&format!("<h1>{}</h1>\n", html_escape(h)));
        } else if line.starts_with("![environment") {
            body.push_str(&format!("<img alt=\"figure\" src=\"data:image/png;base64,{}\">\n", to_base64_png(figure)));
        } else if line.starts_with("![heatmaps") {
            body.push_str(&format!("<img alt=\"heatmaps\" src=\"data:image/png;base64,{}\">\n", to_base64_png(heat)));
        } else if !line.trim().is_empty() {
            body.push_str(&format!("<p>{}</p>\n", html_escape(line)));
        }
    }
    if in_table {
        body.push_str("</table>\n");
    }
    format!(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>mirrorbake demo</title><style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;background:#111;color:#eee}}table{{border-collapse:collapse}}td{{border:1px solid #555;padding:4px 8px}}img{{max-width:100%}}</style></head><body>\n{body}</body></html>\n"
    )
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
