//! `mirrorbake render MESH --mode MODE -o OUT`: one image in one mode.
//!
//! A view comes from, in increasing priority: automatic framing, a `--scene` file (JSON or
//! TOML, the same fields as the flags; read and resolved by `mirrorbake_assets::scene_file`),
//! the flags.

use super::inputs;
use crate::progress;
use anyhow::{Context, Result};
use mirrorbake_assets::scene_file::{SceneFile, ViewOverrides};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::view::View;
use mirrorbake_render::modes::hybrid::HybridFlag;
use mirrorbake_render::{Scene, VertexInterp};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh file or built-in name. Default: the scene file's mesh, else the built-in teapot.
    pub mesh: Option<String>,
    /// Environment map (EXR, HDR, PNG, JPEG; equirectangular 2:1) or built-in name (city, studio). Default: city.
    #[arg(long)]
    pub env: Option<String>,
    /// envmap, table-vertex, table-pixel, raytrace or hybrid. Default: table-pixel.
    #[arg(long)]
    pub mode: Option<String>,
    /// Output image: .png (tone-mapped sRGB) or .exr (linear); `-` writes PNG to standard output.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Baked table (.mbt, or a GLB from `mirrorbake export`). Default: the one in MESH when it is such a GLB, else bake one now with the bake's defaults (table modes only).
    #[arg(long)]
    pub table: Option<PathBuf>,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub material: MaterialArgs,
    /// Also write the coverage mask (1 where a camera ray hits the object) as PNG.
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// Worker threads. Default: all cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print render statistics as JSON.
    #[arg(long)]
    pub json: bool,
    /// table-vertex: interpolate the per-vertex exit direction where the corners agree on one bounce count (direction), or the per-vertex radiance (radiance).
    #[arg(long, default_value = "direction", value_parser = ["direction", "radiance"])]
    pub vertex_interp: String,
    /// Render on the GPU (wgpu) instead of the CPU, every mode; falls back to the CPU, saying so, when there is no adapter and for --audit-misses.
    #[arg(long)]
    pub gpu: bool,
    /// hybrid: what decides which samples are traced. `conservative`: per-triangle direction masks (never misses; needs no table; read from a table baked with --masks or --preset flags, else computed when the render starts, seconds on a 25 k-triangle mesh). `table`: round one's flag, the table's k ≠ 1 samples around the view direction (can miss self-reflections between samples and vertices; kept for comparison).
    #[arg(long, default_value = "conservative", value_parser = ["conservative", "table"])]
    pub hybrid_flag: String,
    /// hybrid (CPU): also trace the samples the flag leaves untraced and report how many would have reflected on the object ("missed"). The image is unchanged.
    #[arg(long)]
    pub audit_misses: bool,
}

/// The object's material (docs/metals.md), shared by the commands that render.
#[derive(clap::Args, Clone, Default)]
pub struct MaterialArgs {
    /// The object's material: mirror (the default: reflectance 1), gold, copper, silver, aluminium or chrome (a conductor's Fresnel term at every reflection on the object). Overrides the scene file's "metal".
    #[arg(long, conflicts_with_all = ["eta", "k"])]
    pub metal: Option<String>,
    /// Any conductor instead of a preset: the real part n of its complex index of refraction, R,G,B (with --k).
    #[arg(long, value_parser = parse_vec3, requires = "k")]
    pub eta: Option<Vec3>,
    /// Any conductor: the imaginary part k (extinction) of its index of refraction, R,G,B (with --eta).
    #[arg(long, value_parser = parse_vec3, requires = "eta")]
    pub k: Option<Vec3>,
}

impl MaterialArgs {
    /// Flags over the scene file's `metal` over the mirror.
    pub fn resolve(&self, file: &SceneFile) -> Result<mirrorbake_core::material::Material> {
        use mirrorbake_core::material::Material;
        let m = match (&self.metal, self.eta, self.k, &file.metal) {
            (Some(name), ..) => Material::preset(name).map_err(|e| anyhow::anyhow!("--metal: {e}"))?,
            (None, Some(eta), Some(k), _) => Material::conductor(eta, k).map_err(|e| anyhow::anyhow!("--eta/--k: {e}"))?,
            (None, _, _, Some(m)) => m.material().map_err(|e| anyhow::anyhow!("the scene file's metal: {e}"))?,
            _ => Material::Mirror,
        };
        Ok(m)
    }
}

/// Camera and image flags, shared by the commands that render.
#[derive(clap::Args, Clone, Default)]
pub struct ViewArgs {
    /// A view file (JSON or TOML) with any of: mesh, env, table, mode, origin, target, up, fov, width, height, spp, max_bounces, exposure, env_rotate (or a scenes.json-style "camera" object).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Camera position X,Y,Z. Default: framed automatically.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub origin: Option<Vec3>,
    /// Point looked at X,Y,Z. Default: the bounding box centre.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub target: Option<Vec3>,
    /// Up vector X,Y,Z. Default: 0,1,0.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<Vec3>,
    /// Vertical field of view, degrees. Default: 35.
    #[arg(long)]
    pub fov: Option<f32>,
    /// Image size WxH. Default: 512x512.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Samples per pixel, stratified, box filter. Default: 1.
    #[arg(long)]
    pub spp: Option<u32>,
    /// K: reflections counted on the object. Default: 8.
    #[arg(short = 'K', long)]
    pub max_bounces: Option<u32>,
    /// Exposure in stops for 8-bit output. Default: 0.
    #[arg(long, allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// Rotate the environment about +Y, degrees. Default: 0.
    #[arg(long, allow_hyphen_values = true)]
    pub env_rotate: Option<f32>,
}

pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("'{s}': expected X,Y,Z"));
    }
    let mut v = [0.0f32; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p.trim().parse().map_err(|_| format!("'{s}': '{p}' is not a number"))?;
        if !v[i].is_finite() {
            return Err(format!("'{s}': '{p}' is not finite"));
        }
    }
    Ok(Vec3::from(v))
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}': expected WIDTHxHEIGHT, e.g. 512x512"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{s}': width '{w}' is not a whole number"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{s}': height '{h}' is not a whole number"))?;
    if w == 0 || h == 0 {
        return Err(format!("'{s}': the image must be at least 1x1"));
    }
    if w > 16384 || h > 16384 {
        return Err(format!("'{s}': at most 16384 pixels a side"));
    }
    Ok((w, h))
}

impl ViewArgs {
    pub fn scene_file(&self) -> Result<SceneFile> {
        match &self.scene {
            Some(p) => Ok(SceneFile::read(p)?),
            None => Ok(SceneFile::default()),
        }
    }

    /// The view: flags over the scene file over automatic framing of `mesh`
    /// (`mirrorbake_assets::scene_file`, which checks it).
    pub fn resolve(&self, file: &SceneFile, mesh: &mirrorbake_core::mesh::Mesh) -> Result<View> {
        Ok(file.view(&self.overrides(), |fov| mirrorbake_render::auto_camera(mesh, fov))?)
    }

    /// The flags that win over the scene file.
    pub fn overrides(&self) -> ViewOverrides {
        ViewOverrides {
            origin: self.origin,
            target: self.target,
            up: self.up,
            fov: self.fov,
            size: self.size,
            spp: self.spp,
            max_bounces: self.max_bounces,
            exposure: self.exposure,
            env_rotate: self.env_rotate,
        }
    }
}

pub fn run(a: Args) -> Result<()> {
    let file = a.view.scene_file()?;
    let mode: Mode = a.mode.as_deref().or(file.mode.as_deref()).unwrap_or("table-pixel").parse().map_err(anyhow::Error::msg)?;
    // Fail before the work on an output we cannot write (a folder, an unknown extension)
    mirrorbake_assets::image_io::output_image_format(&a.output)?;
    for path in std::iter::once(&a.output).chain(a.mask.as_ref()) {
        mirrorbake_core::output::preflight(path).with_context(|| format!("{}: cannot write", path.display()))?;
    }
    let to_stdout = mirrorbake_core::output::is_stdout(&a.output);
    let mesh_spec = a.mesh.as_deref().or(file.mesh.as_deref()).unwrap_or("teapot");
    let mesh = inputs::load_mesh(mesh_spec)?;
    let env = inputs::load_env(a.env.as_deref().or(file.env.as_deref()))?;
    let view = a.view.resolve(&file, &mesh)?;
    let material = a.material.resolve(&file)?;
    let table_path = a.table.clone().or(file.table.clone()).or_else(|| inputs::embedded_table(mesh_spec));
    let conservative = mode == Mode::Hybrid && a.hybrid_flag == "conservative";
    // The conservative hybrid needs no table, but reads its masks from one when it is given
    let table = if mode.needs_table() && !conservative {
        Some(inputs::table_for(&mesh, table_path.as_deref(), view.max_bounces, a.threads)?)
    } else if conservative {
        table_path.as_deref().map(|p| inputs::read_table(p).map(|t| (t, p.display().to_string()))).transpose()?
    } else {
        None
    };
    let (table, table_name) = match table {
        Some((mut t, n)) => {
            if mode == Mode::Hybrid && !conservative {
                t.masks = None;
            }
            (Some(t), n)
        }
        None => (None, String::new()),
    };
    if a.gpu && mode == Mode::Hybrid && a.audit_misses {
        eprintln!("note: --audit-misses runs on the CPU only; rendering on the CPU instead");
    } else if a.gpu {
        match render_gpu(&mesh, table.as_ref(), &env, mode, &view, conservative, material) {
            Ok((image, counts)) => {
                mirrorbake_assets::write_image(&a.output, &image, view.exposure)?;
                if let Some(mask) = &a.mask {
                    // Coverage comes from the CPU's primary visibility, the same camera rays.
                    let scene = Scene::new(mesh, None, env)?;
                    let out = scene.render(Mode::Envmap, &View { spp: view.spp, ..view })?;
                    mirrorbake_assets::write_mask_png(mask, view.width, view.height, &out.mask)?;
                }
                if mirrorbake_gpu::hybrid::traces(mode) {
                    eprintln!(
                        "{mode} {}x{} at {} spp on the GPU: traced {:.1} % of the object's samples ({} secondary rays) -> {}",
                        view.width,
                        view.height,
                        view.spp,
                        100.0 * counts.traced_share(),
                        counts.secondary_rays,
                        a.output.display()
                    );
                } else {
                    eprintln!("{mode} {}x{} at {} spp on the GPU -> {}", view.width, view.height, view.spp, a.output.display());
                }
                return Ok(());
            }
            Err(e) => eprintln!("note: GPU render unavailable ({e}); rendering on the CPU instead"),
        }
    }
    let mut scene = Scene::with_table_name(mesh, table, env, &table_name)?;
    scene.threads = a.threads;
    scene.vertex_interp = if a.vertex_interp == "radiance" { VertexInterp::Radiance } else { VertexInterp::Direction };
    scene.audit_misses = a.audit_misses && mode == Mode::Hybrid;
    scene.hybrid_flag = if conservative { HybridFlag::Conservative } else { HybridFlag::TableSamples };
    scene.material = material;
    if conservative && !scene.has_direction_masks() {
        let start = std::time::Instant::now();
        scene.direction_masks();
        eprintln!("computed hybrid's direction masks in {:.2} s (bake with --masks to store them in the table)", start.elapsed().as_secs_f64());
    }
    let pb = progress::bar(view.height as u64, mode.name());
    let pb2 = pb.clone();
    scene.progress = Some(Arc::new(move |done, _| pb2.set_position(done as u64)));
    let out = scene.render(mode, &view)?;
    pb.finish_and_clear();
    mirrorbake_assets::write_image(&a.output, &out.image, view.exposure)?;
    if let Some(mask) = &a.mask {
        mirrorbake_assets::write_mask_png(mask, view.width, view.height, &out.mask)?;
    }
    if a.json {
        // Standard output carries the image with `-o -`: the statistics go to standard error then.
        let line = serde_json::to_string(&out.stats)?;
        if to_stdout {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    } else {
        let traced = match (mode, out.stats.missed_samples) {
            (Mode::Hybrid, Some(missed)) => format!(", traced {:.1} % of the object's samples, missed {missed}", 100.0 * out.stats.traced_share()),
            (Mode::Hybrid, None) => format!(", traced {:.1} % of the object's samples", 100.0 * out.stats.traced_share()),
            _ => String::new(),
        };
        eprintln!("{} {}x{} at {} spp in {:.1} ms{traced} -> {}", mode, view.width, view.height, view.spp, out.stats.render_ms, a.output.display());
    }
    Ok(())
}

/// One frame on the GPU; an error means "use the CPU" (no adapter, mode without a GPU path).
fn render_gpu(
    mesh: &mirrorbake_core::mesh::Mesh,
    table: Option<&mirrorbake_core::table::Table>,
    env: &mirrorbake_core::env::EnvMap,
    mode: Mode,
    view: &View,
    conservative: bool,
    material: mirrorbake_core::material::Material,
) -> Result<(mirrorbake_core::image::RgbImage, mirrorbake_gpu::TraceCounts), mirrorbake_gpu::GpuError> {
    let mut renderer = mirrorbake_gpu::GpuRenderer::new(mesh, table, env)?;
    renderer.material = material;
    if conservative && !renderer.has_direction_masks() {
        renderer.set_direction_masks(&super::inputs::compute_direction_masks(mesh, table, ""))?;
    }
    renderer.render_counted(mode, view)
}
