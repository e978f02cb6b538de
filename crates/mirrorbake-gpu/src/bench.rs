//! The GPU frame-time benchmark: per image size and mode, N frames after a warm-up, each frame
//! encoded, submitted and waited for (so one frame never overlaps the next), timed on the wall
//! clock; the median is robust to the odd slow frame. Ratios are to `envmap` at the same size.

use crate::error::GpuError;
use crate::headless::{create_targets, OFFSCREEN_FORMAT};
use crate::renderer::{DrawTarget, GpuRenderer, GPU_MODES};
use crate::uniforms::OutputEncoding;
use glam::Vec3;
use mirrorbake_core::{camera::Camera, env::EnvMap, mesh::Mesh, mode::Mode, table::Table, view::View};
use std::time::Instant;

/// Frames rendered and discarded before timing (pipeline compilation, caches).
pub const WARM_UP_FRAMES: usize = 3;

/// One benchmark result.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchRow {
    pub mode: Mode,
    pub width: u32,
    pub height: u32,
    /// Median wall-clock milliseconds from encoding a frame to the queue going idle.
    pub median_ms: f64,
    /// `median_ms` / envmap's `median_ms` at the same size.
    pub ratio_to_envmap: f64,
    pub frames: usize,
    /// `hybrid` and `raytrace`: the share of the object's pixels traced (the same every frame).
    pub traced_share: Option<f64>,
}

/// A camera framing `mesh` from the front-right, slightly above (the teapot's usual view).
pub fn framing_camera(mesh: &Mesh) -> Camera {
    let (lo, hi) = mesh.bounds();
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let fov_y_deg: f32 = 40.0;
    let dist = radius / (fov_y_deg.to_radians() * 0.5).sin() * 1.05;
    let dir = Vec3::new(0.5, 0.35, 1.0).normalize();
    Camera { origin: centre + dir * dist, target: centre, up: Vec3::Y, fov_y_deg }
}

/// Times every GPU mode (table modes only with a table) at every size, `frames` frames each.
///
/// # Errors
/// No adapter, the scene does not fit the device, or a frame failed.
pub fn bench(mesh: &Mesh, table: Option<&Table>, env: &EnvMap, sizes: &[(u32, u32)], frames: usize) -> Result<Vec<BenchRow>, GpuError> {
    let renderer = GpuRenderer::new(mesh, table, env)?;
    bench_with(&renderer, &framing_camera(mesh), sizes, frames)
}

/// As [`bench`] on an existing renderer and camera.
///
/// # Errors
/// As [`bench`].
pub fn bench_with(renderer: &GpuRenderer, camera: &Camera, sizes: &[(u32, u32)], frames: usize) -> Result<Vec<BenchRow>, GpuError> {
    let frames = frames.max(1);
    let ctx = renderer.context();
    let mut rows = Vec::new();
    for &(width, height) in sizes {
        renderer.check_size(width, height)?;
        let (color, depth) = create_targets(&ctx.device, width, height, OFFSCREEN_FORMAT);
        let color_view = color.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());
        let target = DrawTarget { color: &color_view, depth: &depth_view, format: OFFSCREEN_FORMAT, width, height };
        let view = View { camera: *camera, width, height, spp: 1, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 };
        renderer.write_frame(&view, width, height, (0.5, 0.5), OutputEncoding::LINEAR)?;
        let mut size_rows: Vec<BenchRow> = Vec::new();
        for mode in GPU_MODES.into_iter().filter(|m| !m.needs_table() || renderer.has_table()) {
            let mut times = Vec::with_capacity(frames);
            for i in 0..WARM_UP_FRAMES + frames {
                let start = Instant::now();
                let mut encoder = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("bench") });
                renderer.draw(&mut encoder, &target, mode, None, true)?;
                ctx.queue.submit([encoder.finish()]);
                ctx.wait_idle()?;
                if i >= WARM_UP_FRAMES {
                    times.push(start.elapsed().as_secs_f64() * 1e3);
                }
            }
            times.sort_by(f64::total_cmp);
            let median_ms = if times.len() % 2 == 1 { times[times.len() / 2] } else { 0.5 * (times[times.len() / 2 - 1] + times[times.len() / 2]) };
            let traced_share = if crate::hybrid::traces(mode) { Some(renderer.last_trace_counts()?.traced_share()) } else { None };
            size_rows.push(BenchRow { mode, width, height, median_ms, ratio_to_envmap: 1.0, frames, traced_share });
        }
        let base = size_rows.iter().find(|r| r.mode == Mode::Envmap).map(|r| r.median_ms).unwrap_or(f64::NAN);
        for r in &mut size_rows {
            r.ratio_to_envmap = r.median_ms / base;
        }
        rows.extend(size_rows);
    }
    Ok(rows)
}
