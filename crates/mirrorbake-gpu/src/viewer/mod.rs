//! The interactive viewer (feature `viewer`): a winit 0.30 window (`ApplicationHandler`) drawn by
//! the same [`GpuRenderer::draw`] as headless renders, with an egui panel.
//!
//! Controls: left drag orbits, the wheel zooms, right or middle drag pans; `1`–`3` pick envmap,
//! table-vertex, table-pixel and `M` cycles them; `E` cycles environments; `R` / `Shift+R` rotate
//! the environment by ±15°; `S` toggles a split with envmap on the left half; `Tab` hides the
//! panel; `Esc` closes. A mesh file dropped on the window is baked there on the GPU, with
//! progress on the panel, and then shown ([`ViewerOptions::load_mesh`], `drop_bake.rs`). With [`ViewerOptions::screenshot`] it renders N frames, writes the last
//! one as a PNG (temporary file, then rename) and exits.

mod drop_bake;
mod orbit;

pub use drop_bake::{Baked, DropBake, MeshLoader};
pub use orbit::Orbit;

use crate::context::{create_instance, select_adapter, GpuContext};
use crate::error::GpuError;
use crate::renderer::{DrawTarget, GpuRenderer, GPU_MODES};
use crate::uniforms::OutputEncoding;
use mirrorbake_core::{env::EnvMap, mesh::Mesh, mode::Mode, table::Table, view::View};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

/// Degrees per `R` press.
pub const ENV_ROTATE_STEP_DEG: f32 = 15.0;

/// How often the panel refreshes hybrid's traced share, in frames.
const TRACE_COUNTS_EVERY: u32 = 30;

/// How the viewer starts.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// Camera, window size, exposure and environment rotation; `None` frames the mesh in a
    /// 1280 × 800 window.
    pub view: Option<View>,
    /// The first mode shown. Default `table-pixel` when there is a table, else `envmap`.
    pub mode: Option<Mode>,
    /// Show the egui panel. Default true.
    pub show_panel: bool,
    /// Start split (envmap left, the mode right). Default false.
    pub split: bool,
    /// Render this many frames, write the last to this PNG and exit. Default none.
    pub screenshot: Option<(PathBuf, u32)>,
    /// Window title. Default "mirrorbake".
    pub title: String,
    /// The object's material at start (the panel's picker changes it live). Default the mirror.
    pub material: mirrorbake_core::material::Material,
    /// Reads a mesh file dropped on the window, which the viewer then bakes on the GPU and
    /// shows. Default none: drops are refused with a message.
    pub load_mesh: Option<MeshLoader>,
}

impl Default for ViewerOptions {
    fn default() -> ViewerOptions {
        ViewerOptions { view: None, mode: None, show_panel: true, split: false, screenshot: None, title: "mirrorbake".into(), material: Default::default(), load_mesh: None }
    }
}

/// Opens the viewer and runs until the window closes (or the screenshot is written).
///
/// # Errors
/// No environment given, no window or surface (no display), no adapter able to present, or a
/// GPU failure while running.
pub fn run_viewer(mesh: Mesh, table: Option<Table>, envs: Vec<(String, EnvMap)>, options: ViewerOptions) -> Result<(), GpuError> {
    if envs.is_empty() {
        return Err(GpuError::BadOption("the viewer needs at least one environment map".into()));
    }
    if let Some(m) = options.mode {
        if !GPU_MODES.contains(&m) {
            return Err(GpuError::UnsupportedMode(m));
        }
        if m.needs_table() && table.is_none() {
            return Err(GpuError::NoTable(m));
        }
        if m.needs_table() && m != Mode::Hybrid && table.as_ref().is_some_and(|t| t.is_flag_only()) {
            return Err(GpuError::FlagOnly(m));
        }
    }
    let view = options.view.unwrap_or_else(|| View {
        camera: crate::bench::framing_camera(&mesh),
        width: 1280,
        height: 800,
        spp: 1,
        max_bounces: 8,
        exposure: 0.0,
        env_rotate_deg: 0.0,
    });
    view.camera.try_build(view.width, view.height)?;
    let mut builder = EventLoop::builder();
    // Tests run the viewer off the main thread
    #[cfg(any(target_os = "linux", target_os = "freebsd", target_os = "openbsd", target_os = "netbsd", target_os = "dragonfly"))]
    winit::platform::x11::EventLoopBuilderExtX11::with_any_thread(&mut builder, true);
    let event_loop = builder.build().map_err(|e| GpuError::Window(format!("no event loop (is there a display? DISPLAY / WAYLAND_DISPLAY): {e}")))?;
    let mode = options.mode.unwrap_or(match &table {
        Some(t) if t.is_flag_only() => Mode::Hybrid,
        Some(_) => Mode::TablePixel,
        None => Mode::Envmap,
    });
    let mut app = App { mesh, table, envs, options, view, mode, running: None, error: None };
    event_loop.run_app(&mut app).map_err(|e| GpuError::Window(e.to_string()))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct App {
    mesh: Mesh,
    table: Option<Table>,
    envs: Vec<(String, EnvMap)>,
    options: ViewerOptions,
    view: View,
    mode: Mode,
    running: Option<Running>,
    error: Option<GpuError>,
}

/// Everything that exists while the window does.
struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: GpuRenderer,
    depth_view: wgpu::TextureView,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    orbit: Orbit,
    env_index: usize,
    env_rotate_deg: f32,
    split: bool,
    show_panel: bool,
    frames: u32,
    last_frame: Option<Instant>,
    frame_ms: f64,
    /// hybrid: the share of the object's pixels traced, read back every
    /// [`TRACE_COUNTS_EVERY`] frames (a readback waits for the GPU).
    traced_share: Option<f64>,
    cursor: Option<(f64, f64)>,
    dragging: Option<MouseButton>,
    shift: bool,
    message: String,
    /// A dropped mesh being baked.
    drop_bake: Option<DropBake>,
}

fn depth_view(device: &wgpu::Device, width: u32, height: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("viewer depth"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: crate::renderer::DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

impl App {
    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<Running, GpuError> {
        // Window and surface
        let attrs = Window::default_attributes()
            .with_title(self.options.title.clone())
            .with_inner_size(winit::dpi::PhysicalSize::new(self.view.width, self.view.height));
        let window = Arc::new(event_loop.create_window(attrs).map_err(|e| GpuError::Window(e.to_string()))?);
        let instance = create_instance(Some(Box::new(event_loop.owned_display_handle())));
        let surface = instance.create_surface(window.clone()).map_err(|e| GpuError::Surface(e.to_string()))?;
        let adapter = pollster::block_on(select_adapter(&instance, Some(&surface)))?;
        let ctx = pollster::block_on(GpuContext::open(instance, adapter))?;
        let caps = surface.get_capabilities(&ctx.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| GpuError::Surface(format!("adapter '{}' cannot present to this window", ctx.adapter.get_info().name)))?;
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoNoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&ctx.device, &config);

        // Renderer and egui
        let (_, env) = &self.envs[0];
        let mut renderer = GpuRenderer::with_context(ctx, &self.mesh, self.table.as_ref(), env)?;
        renderer.material = self.options.material;
        let device = &renderer.context().device;
        let depth_view = depth_view(device, config.width, config.height);
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(panel_fonts());
        let egui_state = egui_winit::State::new(egui_ctx, egui::ViewportId::ROOT, &window, Some(window.scale_factor() as f32), None, None);
        let egui_renderer = egui_wgpu::Renderer::new(device, format, egui_wgpu::RendererOptions::default());
        renderer.context().check()?;
        Ok(Running {
            window,
            surface,
            config,
            renderer,
            depth_view,
            egui_state,
            egui_renderer,
            orbit: Orbit::new(self.view.camera),
            env_index: 0,
            env_rotate_deg: self.view.env_rotate_deg,
            split: self.options.split,
            show_panel: self.options.show_panel,
            frames: 0,
            last_frame: None,
            frame_ms: 0.0,
            traced_share: None,
            cursor: None,
            dragging: None,
            shift: false,
            message: String::new(),
            drop_bake: None,
        })
    }

    /// Swaps in a dropped mesh and its table: a new renderer on the same device, the camera
    /// framing the mesh, `table-pixel`.
    fn show_baked(&mut self, baked: Baked) -> Result<(), String> {
        let run = self.running.as_mut().ok_or("no window")?;
        let (_, env) = &self.envs[run.env_index];
        let mut renderer = GpuRenderer::with_context(run.renderer.context().clone(), &baked.mesh, Some(&baked.table), env).map_err(|e| e.to_string())?;
        renderer.material = run.renderer.material;
        run.renderer = renderer;
        self.view.camera = crate::bench::framing_camera(&baked.mesh);
        run.orbit = Orbit::new(self.view.camera);
        self.mode = Mode::TablePixel;
        run.message = format!("baked {}: {} vertices in {:.2} s ({:.2} M rays/s)", baked.mesh.source(), baked.report.vertices, baked.report.bake_secs, baked.report.rays_per_sec / 1e6);
        run.window.set_title(&format!("{} — {}", self.options.title, baked.mesh.source()));
        self.mesh = baked.mesh;
        self.table = Some(baked.table);
        Ok(())
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: GpuError) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match self.start(event_loop) {
            Ok(r) => {
                r.window.request_redraw();
                self.running = Some(r);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(run) = self.running.as_mut() else {
            return;
        };
        let consumed = run.egui_state.on_window_event(&run.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                run.config.width = size.width.max(1);
                run.config.height = size.height.max(1);
                let device = &run.renderer.context().device;
                run.surface.configure(device, &run.config);
                run.depth_view = depth_view(device, run.config.width, run.config.height);
                run.window.request_redraw();
            }
            WindowEvent::ModifiersChanged(m) => run.shift = m.state().shift_key(),
            WindowEvent::KeyboardInput { event, .. } if !consumed && event.state == ElementState::Pressed => {
                let result = handle_key(run, &mut self.mode, &self.envs, &event.logical_key);
                match result {
                    Ok(true) => event_loop.exit(),
                    Ok(false) => run.window.request_redraw(),
                    Err(e) => run.message = e.to_string(),
                }
            }
            WindowEvent::MouseInput { state, button, .. } if !consumed || state == ElementState::Released => {
                run.dragging = (state == ElementState::Pressed).then_some(button);
            }
            WindowEvent::CursorMoved { position, .. } => {
                if let (Some(button), Some((x0, y0))) = (run.dragging, run.cursor) {
                    let (dx, dy) = ((position.x - x0) as f32, (position.y - y0) as f32);
                    match button {
                        MouseButton::Left => run.orbit.rotate(dx, dy),
                        MouseButton::Right | MouseButton::Middle => run.orbit.pan(dx, dy, run.config.height as f32),
                        _ => {}
                    }
                    run.window.request_redraw();
                }
                run.cursor = Some((position.x, position.y));
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                run.orbit.zoom(lines);
                run.window.request_redraw();
            }
            WindowEvent::DroppedFile(path) => {
                run.message = match &self.options.load_mesh {
                    None => "dropped files are not read here (start the viewer with `mirrorbake view`)".into(),
                    Some(load) => {
                        let params = mirrorbake_core::table::BakeParams { max_bounces: self.view.max_bounces, ..mirrorbake_core::table::BakeParams::paper() };
                        match DropBake::start(run.renderer.context(), &path, load, params) {
                            Ok(b) => {
                                // A new drop replaces (and so cancels) a bake still running
                                run.drop_bake = Some(b);
                                String::new()
                            }
                            Err(e) => e,
                        }
                    }
                };
            }
            WindowEvent::RedrawRequested => {
                if let Some(done) = run.drop_bake.as_ref().and_then(DropBake::poll) {
                    run.drop_bake = None;
                    if let Err(e) = done.and_then(|b| self.show_baked(b)) {
                        if let Some(r) = self.running.as_mut() {
                            r.message = e;
                        }
                    }
                }
                let Some(run) = self.running.as_mut() else {
                    return;
                };
                let view = self.view;
                match redraw(run, self.mode, &view, &self.envs, self.options.screenshot.as_ref()) {
                    Ok(done) if done => event_loop.exit(),
                    Ok(_) => {}
                    Err(e) => self.fail(event_loop, e),
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        // Redraw continuously: the panel's frame time is live, screenshots count frames
        event_loop.set_control_flow(ControlFlow::Poll);
        if let Some(run) = &self.running {
            run.window.request_redraw();
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        // Drop the surface before the window it draws to
        self.running = None;
    }
}

/// Applies a key press; `Ok(true)` asks to close.
fn handle_key(run: &mut Running, mode: &mut Mode, envs: &[(String, EnvMap)], key: &Key) -> Result<bool, GpuError> {
    let pick = |m: Mode, run: &Running| -> Result<Mode, GpuError> {
        run.renderer.check_mode(m)?;
        Ok(m)
    };
    match key {
        Key::Named(NamedKey::Escape) => return Ok(true),
        Key::Named(NamedKey::Tab) => run.show_panel = !run.show_panel,
        Key::Character(c) => match c.to_lowercase().as_str() {
            "1" => *mode = pick(Mode::Envmap, run)?,
            "2" => *mode = pick(Mode::TableVertex, run)?,
            "3" => *mode = pick(Mode::TablePixel, run)?,
            "4" => *mode = pick(Mode::Hybrid, run)?,
            "m" => {
                let available: Vec<Mode> = GPU_MODES.into_iter().filter(|m| run.renderer.check_mode(*m).is_ok()).collect();
                let i = available.iter().position(|m| m == mode).map_or(0, |i| (i + 1) % available.len());
                *mode = available[i];
            }
            "e" => {
                run.env_index = (run.env_index + 1) % envs.len();
                run.renderer.set_env(&envs[run.env_index].1)?;
            }
            "r" => run.env_rotate_deg += if run.shift { -ENV_ROTATE_STEP_DEG } else { ENV_ROTATE_STEP_DEG },
            "s" => run.split = !run.split,
            _ => {}
        },
        _ => {}
    }
    run.message.clear();
    Ok(false)
}

/// Draws one frame; `Ok(true)` when the screenshot has been written and the viewer should close.
fn redraw(run: &mut Running, mode: Mode, view: &View, envs: &[(String, EnvMap)], screenshot: Option<&(PathBuf, u32)>) -> Result<bool, GpuError> {
    let now = Instant::now();
    if let Some(last) = run.last_frame {
        let ms = now.duration_since(last).as_secs_f64() * 1e3;
        run.frame_ms = if run.frame_ms == 0.0 { ms } else { 0.9 * run.frame_ms + 0.1 * ms };
    }
    run.last_frame = Some(now);

    let frame = match run.surface.get_current_texture() {
        wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
        wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => return Ok(false),
        wgpu::CurrentSurfaceTexture::Outdated => {
            run.surface.configure(&run.renderer.context().device, &run.config);
            return Ok(false);
        }
        wgpu::CurrentSurfaceTexture::Lost => return Err(GpuError::Surface("the surface was lost".into())),
        wgpu::CurrentSurfaceTexture::Validation => {
            run.renderer.context().check()?;
            return Err(GpuError::Surface("acquiring the next frame failed validation".into()));
        }
    };
    let (width, height) = (run.config.width, run.config.height);
    let format = run.config.format;
    let mut frame_view = *view;
    frame_view.camera = run.orbit.camera();
    frame_view.env_rotate_deg = run.env_rotate_deg;
    let output = OutputEncoding { scale: view.exposure.exp2(), encode_srgb: !format.is_srgb() };
    run.renderer.write_frame(&frame_view, width, height, (0.5, 0.5), output)?;

    // The panel
    let stats = run.renderer.stats();
    let raw_input = run.egui_state.take_egui_input(&run.window);
    let show_panel = run.show_panel;
    let (env_name, frame_ms, split, message, traced_share) = (&envs[run.env_index].0, run.frame_ms, run.split, &run.message, run.traced_share);
    let adapter = run.renderer.context().adapter.get_info().name;
    let bake_status = run.drop_bake.as_ref().map(DropBake::status);
    let bake_share = run.drop_bake.as_ref().map_or(0.0, |b| b.done() as f32 / b.vertices.max(1) as f32);
    let mut material = run.renderer.material;
    let full = run.egui_state.egui_ctx().run_pass(raw_input, |ctx| {
        if !show_panel {
            return;
        }
        egui::Window::new("mirrorbake").default_pos([12.0, 12.0]).resizable(false).show(ctx, |ui| {
            ui.label(format!("mode: {}{}", mode.name(), if split { " (left: envmap)" } else { "" }));
            ui.label(format!("frame time: {frame_ms:.2} ms"));
            if let (Mode::Hybrid, Some(share)) = (mode, traced_share) {
                ui.label(format!("traced: {:.1} % of the object's pixels", 100.0 * share));
            }
            ui.label(format!("vertices: {}  triangles: {}", stats.vertex_count, stats.triangle_count));
            match stats.samples_per_vertex {
                Some(s) => ui.label(format!("table: {:.2} MB on the GPU (S = {s})", stats.table_bytes as f64 / 1e6)),
                None => ui.label("table: none"),
            };
            ui.label(format!("environment: {env_name} ({:+.0}°)", frame_view.env_rotate_deg));
            ui.label(format!("adapter: {adapter}"));
            ui.separator();
            material_picker(ui, &mut material);
            ui.separator();
            ui.small("drag: orbit · wheel: zoom · right drag: pan");
            ui.small("1-4 / M: mode · E: env · R / Shift+R: rotate · S: split · Tab: panel · Esc: quit");
            if let Some(status) = &bake_status {
                ui.label(status.as_str());
                ui.add(egui::ProgressBar::new(bake_share));
            } else {
                ui.small("drop a mesh file (OBJ, PLY, STL, glTF) here to bake it on the GPU");
            }
            if !message.is_empty() {
                ui.colored_label(egui::Color32::LIGHT_RED, message.as_str());
            }
        });
    });
    // The next frame renders the picked material (docs/metals.md)
    run.renderer.material = material;
    let mut full = full;
    run.egui_state.handle_platform_output(&run.window, std::mem::take(&mut full.platform_output));
    // Drain the texture changes now (egui asserts that none is dropped unapplied)
    let texture_sets: Vec<_> = full.textures_delta.set.drain().collect();
    let texture_frees: Vec<_> = full.textures_delta.free.drain().collect();
    let ppp = full.pixels_per_point;
    let paint_jobs = run.egui_state.egui_ctx().tessellate(full.shapes, ppp);
    let screen = egui_wgpu::ScreenDescriptor { size_in_pixels: [width, height], pixels_per_point: ppp };
    let ctx = run.renderer.context();
    for (id, deltas) in &texture_sets {
        for delta in deltas {
            run.egui_renderer.update_texture(&ctx.device, &ctx.queue, *id, delta);
        }
    }

    // Scene, then panel; into the surface, and on the screenshot frame also into a copyable texture
    let take_shot = screenshot.filter(|(_, n)| run.frames + 1 >= (*n).max(1));
    let capture = take_shot.map(|_| {
        ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("screenshot"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    });
    let surface_view = frame.texture.create_view(&Default::default());
    let capture_view = capture.as_ref().map(|t| t.create_view(&Default::default()));
    let mut encoder = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("viewer frame") });
    let egui_cmds = run.egui_renderer.update_buffers(&ctx.device, &ctx.queue, &mut encoder, &paint_jobs, &screen);
    for color in std::iter::once(&surface_view).chain(capture_view.as_ref()) {
        let target = DrawTarget { color, depth: &run.depth_view, format, width, height };
        if split {
            let half = width / 2;
            run.renderer.draw(&mut encoder, &target, Mode::Envmap, Some((0, 0, half, height)), true)?;
            run.renderer.draw(&mut encoder, &target, mode, Some((half, 0, width - half, height)), false)?;
        } else {
            run.renderer.draw(&mut encoder, &target, mode, None, true)?;
        }
        let pass = crate::renderer::begin_overlay_pass(&mut encoder, "egui", color);
        run.egui_renderer.render(&mut pass.forget_lifetime(), &paint_jobs, &screen);
    }
    let readback = capture.as_ref().map(|tex| {
        let bytes_per_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("screenshot readback"),
            size: bytes_per_row as u64 * height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            tex.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(bytes_per_row), rows_per_image: Some(height) },
            },
            wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        );
        (buffer, bytes_per_row)
    });
    ctx.queue.submit(egui_cmds.into_iter().chain(std::iter::once(encoder.finish())));
    run.window.pre_present_notify();
    ctx.queue.present(frame);
    for id in &texture_frees {
        run.egui_renderer.free_texture(id);
    }
    ctx.check()?;
    run.frames += 1;
    if mode == Mode::Hybrid && run.frames % TRACE_COUNTS_EVERY == 1 {
        run.traced_share = Some(run.renderer.last_trace_counts()?.traced_share());
    }

    // Screenshot: 8-bit sRGB as the surface holds it, to RGB PNG
    if let (Some((path, _)), Some((buffer, bytes_per_row))) = (take_shot, readback) {
        let bytes = crate::headless::read_mapped(ctx, &buffer)?;
        let bgra = matches!(format, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb);
        if !bgra && !matches!(format, wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Rgba8UnormSrgb) {
            return Err(GpuError::Surface(format!("screenshots need an 8-bit RGBA/BGRA surface, this one is {format:?}")));
        }
        let mut rgb = Vec::with_capacity((width * height * 3) as usize);
        for y in 0..height as usize {
            let row = &bytes[y * bytes_per_row as usize..][..width as usize * 4];
            for px in row.chunks_exact(4) {
                if bgra {
                    rgb.extend_from_slice(&[px[2], px[1], px[0]]);
                } else {
                    rgb.extend_from_slice(&px[..3]);
                }
            }
        }
        write_png_atomic(path, &rgb, width, height)?;
        return Ok(true);
    }
    Ok(false)
}

/// Writes an RGB8 PNG to a temporary file beside `path`, then renames it over `path`.
///
/// # Errors
/// [`GpuError::Io`] naming the path.
pub fn write_png_atomic(path: &Path, rgb: &[u8], width: u32, height: u32) -> Result<(), GpuError> {
    let io = |reason: String| GpuError::Io { path: path.display().to_string(), reason };
    let file_name = path.file_name().ok_or_else(|| io("not a file path".into()))?;
    let tmp = path.with_file_name(format!(".{}.tmp{}", file_name.to_string_lossy(), std::process::id()));
    image::save_buffer_with_format(&tmp, rgb, width, height, image::ColorType::Rgb8, image::ImageFormat::Png).map_err(|e| io(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e.to_string())
    })
}

/// The panel's fonts: egui 0.38 embeds none (see Cargo.toml), so Ubuntu-Light for text and Hack
/// for monospace come from epaint_default_fonts 0.37.
fn panel_fonts() -> egui::FontDefinitions {
    use std::sync::Arc;
    let mut fonts = egui::FontDefinitions::empty();
    fonts.font_data.insert("ubuntu-light".into(), Arc::new(egui::FontData::from_static(epaint_default_fonts::UBUNTU_LIGHT)));
    fonts.font_data.insert("hack".into(), Arc::new(egui::FontData::from_static(epaint_default_fonts::HACK_REGULAR)));
    fonts.families.insert(egui::FontFamily::Proportional, vec!["ubuntu-light".into(), "hack".into()]);
    fonts.families.insert(egui::FontFamily::Monospace, vec!["hack".into(), "ubuntu-light".into()]);
    fonts
}

/// The panel's material picker: a preset, then η and k per channel as sliders (any conductor).
fn material_picker(ui: &mut egui::Ui, material: &mut mirrorbake_core::material::Material) {
    use mirrorbake_core::material::{Material, PRESETS};
    let name = material.to_string();
    let shown = if PRESETS.iter().any(|p| p.name == name) { name } else { "custom".to_string() };
    egui::ComboBox::from_label("material").selected_text(shown.as_str()).show_ui(ui, |ui| {
        for p in PRESETS {
            if ui.selectable_label(shown == p.name, p.name).clicked() {
                *material = Material::preset(p.name).unwrap_or_default();
            }
        }
    });
    if let Material::Conductor { eta, k } = material {
        for (c, channel) in ["R", "G", "B"].iter().enumerate() {
            ui.add(egui::Slider::new(&mut eta[c], 0.0..=4.0).text(format!("η {channel}")));
        }
        for (c, channel) in ["R", "G", "B"].iter().enumerate() {
            ui.add(egui::Slider::new(&mut k[c], 0.0..=8.0).text(format!("k {channel}")));
        }
        // η = k = 0 is no conductor (Material::conductor refuses it): keep a channel just above
        for c in 0..3 {
            if eta[c] == 0.0 && k[c] == 0.0 {
                eta[c] = 1e-3;
            }
        }
    }
}
