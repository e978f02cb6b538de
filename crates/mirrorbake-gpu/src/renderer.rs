//! The GPU renderer: the mesh (de-indexed) in a vertex buffer, the table in storage buffers, the
//! environment as a mip-mapped texture, and one pipeline per mode. Like wgpu's examples it draws
//! into any `&TextureView` ([`GpuRenderer::draw`]), so the headless path (`headless.rs`) and the
//! viewer share every pass.
//!
//! Passes of one frame: (`table-vertex` only) a compute pass evaluating the lookup once per
//! vertex; then one render pass drawing the environment along the camera rays as background and
//! the mesh over it with depth testing; (`hybrid` and `raytrace`) compute passes tracing the
//! flagged pixels through a BVH (`bvh.rs`, group 3) and a composite pass (`hybrid.rs`).

use crate::context::GpuContext;
use crate::error::GpuError;
use crate::hybrid::{HybridPasses, HybridTargets, VISIBILITY_FORMAT};
use crate::shaders;
use crate::uniforms::{depth_range, FrameUniforms, MeshVertex, OutputEncoding, VertexInterp};
use glam::Vec3;
use mirrorbake_core::{
    dirs::SampleLayout,
    env::EnvMap,
    mesh::Mesh,
    mode::Mode,
    table::Table,
    view::View,
};
use std::sync::{Arc, Mutex, OnceLock};
use wgpu::util::DeviceExt;

/// The depth buffer format of every pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The modes this crate runs on the GPU.
pub const GPU_MODES: [Mode; 5] = [Mode::Envmap, Mode::TableVertex, Mode::TablePixel, Mode::Hybrid, Mode::Raytrace];

/// Where [`GpuRenderer::draw`] draws: a colour view of `format` and a depth view
/// ([`DEPTH_FORMAT`]), both `width` × `height`.
pub struct DrawTarget<'a> {
    pub color: &'a wgpu::TextureView,
    pub depth: &'a wgpu::TextureView,
    pub format: wgpu::TextureFormat,
    pub width: u32,
    pub height: u32,
}

/// A scissor rectangle in pixels: x, y, width, height.
pub type Scissor = (u32, u32, u32, u32);

/// The render pipelines for one colour format.
struct ModePipelines {
    format: wgpu::TextureFormat,
    background: wgpu::RenderPipeline,
    envmap: wgpu::RenderPipeline,
    table_vertex: wgpu::RenderPipeline,
    table_pixel: wgpu::RenderPipeline,
    /// `hybrid`'s raster pass draws a second target (the visibility), so it has its own
    /// background, and a composite after the trace.
    hybrid_background: wgpu::RenderPipeline,
    hybrid: wgpu::RenderPipeline,
    /// `raytrace`: hybrid's passes with every fragment flagged.
    raytrace: wgpu::RenderPipeline,
    hybrid_composite: wgpu::RenderPipeline,
}

/// Bind group layouts, shared by all pipelines.
struct Layouts {
    frame: wgpu::BindGroupLayout,
    table: wgpu::BindGroupLayout,
    radiance_read: wgpu::BindGroupLayout,
    radiance_write: wgpu::BindGroupLayout,
    probe: wgpu::BindGroupLayout,
    bvh: wgpu::BindGroupLayout,
    hybrid_composite: wgpu::BindGroupLayout,
}

/// Sizes the viewer's panel and the bench report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneStats {
    pub vertex_count: usize,
    pub triangle_count: usize,
    /// Bytes of the table on the GPU (packed samples + decoded exit directions), 0 without one.
    pub table_bytes: u64,
    /// S, when a table is loaded.
    pub samples_per_vertex: Option<usize>,
}

/// Renders a mesh, its optional table and an environment map on the GPU.
pub struct GpuRenderer {
    pub(crate) ctx: GpuContext,
    layouts: Layouts,
    uniforms: wgpu::Buffer,
    env_texture: wgpu::Texture,
    env_sampler: wgpu::Sampler,
    frame_bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    vertex_draw_count: u32,
    table_bind_group: wgpu::BindGroup,
    radiance_read_bind_group: wgpu::BindGroup,
    radiance_write_bind_group: wgpu::BindGroup,
    /// The BVH of `hybrid` and `raytrace` (group 3), their compute passes (built on first use)
    /// and per-size targets.
    bvh_bind_group: wgpu::BindGroup,
    hybrid_passes: OnceLock<HybridPasses>,
    pub(crate) hybrid_targets: Mutex<Option<HybridTargets>>,
    /// The mesh triangle of each leaf-order BVH triangle (for the trace probe's answers).
    bvh_leaf_triangles: Vec<u32>,
    table_buffers: TableBuffers,
    has_masks: bool,
    mask_bytes: u64,
    /// The secondary-ray origin offset, world units: the table's offset_scale (the default
    /// without one) × the bounding-box diagonal, as the CPU's `Tracer`.
    trace_offset: f32,
    vertex_radiance_pipeline: wgpu::ComputePipeline,
    pipelines: Mutex<Vec<Arc<ModePipelines>>>,
    /// x: S, y: azimuths, z: rings, w: vertex count.
    table_params: [u32; 4],
    has_table: bool,
    /// The table knows only where samples self-reflect (`Table::is_flag_only`): hybrid only.
    flag_only: bool,
    /// K of the table (0 without one).
    table_max_bounces: u8,
    bounds_centre: Vec3,
    bounds_radius: f32,
    stats: SceneStats,
    /// How `table-vertex` interpolates (default as the CPU renderer's).
    pub vertex_interp: VertexInterp,
    /// The object's material (docs/metals.md): the mirror by default; set it any time, the next
    /// frame uses it (the viewer's material picker).
    pub material: mirrorbake_core::material::Material,
    pub(crate) headless: Mutex<Option<crate::headless::Offscreen>>,
}

impl GpuRenderer {
    /// Opens the default device ([`crate::context`] says how it is chosen) and uploads the scene.
    ///
    /// # Errors
    /// No adapter; a table that belongs to another mesh or exceeds the device's storage limits;
    /// an environment map larger than the device's textures.
    pub fn new(mesh: &Mesh, table: Option<&Table>, env: &EnvMap) -> Result<GpuRenderer, GpuError> {
        let ctx = GpuContext::new_headless()?;
        GpuRenderer::with_context(ctx, mesh, table, env)
    }

    /// As [`GpuRenderer::new`] on a device the caller opened (the viewer opens one that can
    /// present to its window).
    ///
    /// # Errors
    /// As [`GpuRenderer::new`], less the adapter.
    pub fn with_context(ctx: GpuContext, mesh: &Mesh, table: Option<&Table>, env: &EnvMap) -> Result<GpuRenderer, GpuError> {
        let device = &ctx.device;
        let limits = device.limits();

        // Check the table against the mesh and the device
        let table_params = match table {
            Some(t) => check_table(mesh, t, &limits, &ctx.adapter.get_info().name)?,
            None => [1, 3, 1, mesh.vertex_count() as u32],
        };

        // Layouts
        let layouts = Layouts::new(device);

        // Frame uniforms and environment
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: std::mem::size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let env_texture = upload_env(&ctx, env)?;
        let env_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("env sampler"),
            // u wraps (the seam at −Z), v clamps (the poles): SPEC "Environment map"
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        let frame_bind_group = frame_bind_group(device, &layouts.frame, &uniforms, &env_texture, &env_sampler);

        // hybrid and raytrace: the BVH over the mesh, traversed in trace.wgsl
        let bvh = crate::bvh::GpuBvh::build(mesh);
        let mut leaf_of = vec![0u32; mesh.triangle_count()];
        for (leaf, &t) in bvh.leaf_triangles.iter().enumerate() {
            if let Some(slot) = leaf_of.get_mut(t as usize) {
                *slot = leaf as u32;
            }
        }

        // Geometry: three unique vertices per triangle carrying the triangle's vertex ids and
        // its BVH leaf slot
        let (positions, normals) = (mesh.positions(), mesh.normals());
        let de_indexed: Vec<MeshVertex> = mesh
            .triangles()
            .iter()
            .zip(&leaf_of)
            .flat_map(|(&ids, &leaf)| ids.map(|i| MeshVertex { position: positions[i as usize].to_array(), normal: normals[i as usize].to_array(), ids, leaf }))
            .collect();
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh vertices (de-indexed)"),
            contents: bytemuck::cast_slice(&de_indexed),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let vertex_draw_count = de_indexed.len() as u32;
        let vec4s = |v: &[Vec3]| v.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect::<Vec<[f32; 4]>>();
        let storage = |label: &str, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: bytes, usage: wgpu::BufferUsages::STORAGE })
        };
        // w: whether the vertex's table can self-reflect at all (see table_lookup.wgsl)
        let mut normals4 = vec4s(normals);
        if let Some(t) = table {
            for (v, n) in normals4.iter_mut().enumerate() {
                n[3] = t.may_self_reflect(v) as u32 as f32;
            }
        }
        let normals_buf = storage("vertex normals", bytemuck::cast_slice(&normals4));
        let positions_buf = storage("vertex positions", bytemuck::cast_slice(&vec4s(positions)));

        // Table: k << 16 | exit per sample then the all-k = 1 cell bits and texel bits, and the exit grid decoded once (all 2^16 indices, so
        // any stored index is in range; those past D decode as −Y, as on the CPU)
        let (packed, exit_dirs) = match table {
            Some(t) => {
                let mut packed: Vec<u32> = t.k.iter().zip(&t.exit).map(|(&k, &e)| (k as u32) << 16 | e as u32).collect();
                // The all-k = 1 cells after the samples (table_lookup.wgsl's cell_all_k1), as u32 words
                let (_, bits) = mirrorbake_core::table::k1::k1_cell_bits(t);
                packed.extend(bits.iter().flat_map(|&w| [w as u32, (w >> 32) as u32]));
                // Then the texel bits (table_lookup.wgsl's texel_all_k1), 8 words a vertex
                let (_, texels) = mirrorbake_core::table::k1::k1_texel_bits(t, &bits);
                packed.extend(texels.iter().flat_map(|&w| [w as u32, (w >> 32) as u32]));
                let q = t.header.params.quantizer;
                let dirs: Vec<[f32; 4]> = (0..=u16::MAX as u32).map(|i| q.decode(i)).map(|d| [d.x, d.y, d.z, 0.0]).collect();
                (packed, dirs)
            }
            None => (vec![1u32 << 16], vec![[0.0, 1.0, 0.0, 0.0]]),
        };
        let table_buf = storage("table samples", bytemuck::cast_slice(&packed));
        let exit_buf = storage("exit directions", bytemuck::cast_slice(&exit_dirs));
        let table_buffers = TableBuffers { samples: table_buf, exits: exit_buf, normals: normals_buf, positions: positions_buf };
        // hybrid's direction masks (direction_masks.wgsl), the table's if it has them
        let masks = table.and_then(|t| t.masks.as_ref());
        let (mask_index_buf, mask_words_buf) = mask_buffers(device, masks, &bvh.leaf_triangles);
        let table_bind_group = table_bind_group(device, &layouts.table, &table_buffers, &mask_index_buf, &mask_words_buf);
        let radiance_buf = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vertex radiance"),
            size: (mesh.vertex_count().max(1) * 32) as u64,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let one = |layout: &wgpu::BindGroupLayout, label: &str| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: radiance_buf.as_entire_binding() }],
            })
        };
        let radiance_read_bind_group = one(&layouts.radiance_read, "vertex radiance (read)");
        let radiance_write_bind_group = one(&layouts.radiance_write, "vertex radiance (write)");

        let bvh_nodes_buf = storage("bvh nodes", bytemuck::cast_slice(&bvh.nodes));
        let bvh_tris_buf = storage("bvh triangles", bytemuck::cast_slice(&bvh.tris));
        let bvh_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("bvh"),
            layout: &layouts.bvh,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: bvh_nodes_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: bvh_tris_buf.as_entire_binding() },
            ],
        });
        let offset_scale = table.map_or(mirrorbake_core::table::DEFAULT_OFFSET_SCALE, |t| t.header.params.offset_scale);
        let trace_offset = offset_scale * mesh.extent();

        let vertex_radiance_pipeline = compute_pipeline(
            device,
            &shaders::VERTEX_RADIANCE,
            "cs_vertex_radiance",
            &[Some(&layouts.frame), Some(&layouts.table), Some(&layouts.radiance_write)],
        );

        let (lo, hi) = mesh.bounds();
        let table_bytes = table.map_or(0, |_| (packed.len() * 4 + exit_dirs.len() * 16) as u64);
        let stats = SceneStats {
            vertex_count: mesh.vertex_count(),
            triangle_count: mesh.triangle_count(),
            table_bytes,
            samples_per_vertex: table.map(|t| t.sample_count()),
        };
        let renderer = GpuRenderer {
            layouts,
            uniforms,
            env_texture,
            env_sampler,
            frame_bind_group,
            vertices,
            vertex_draw_count,
            table_bind_group,
            radiance_read_bind_group,
            radiance_write_bind_group,
            bvh_bind_group,
            hybrid_passes: OnceLock::new(),
            hybrid_targets: Mutex::new(None),
            bvh_leaf_triangles: bvh.leaf_triangles,
            table_buffers,
            has_masks: masks.is_some(),
            mask_bytes: masks.map_or(0, |m| m.bytes() as u64),
            trace_offset,
            vertex_radiance_pipeline,
            pipelines: Mutex::new(Vec::new()),
            table_params,
            has_table: table.is_some(),
            flag_only: table.is_some_and(|t| t.is_flag_only()),
            table_max_bounces: table.map_or(0, |t| t.header.params.max_bounces),
            bounds_centre: (lo + hi) * 0.5,
            bounds_radius: (hi - lo).length() * 0.5,
            stats,
            vertex_interp: VertexInterp::default(),
            material: Default::default(),
            headless: Mutex::new(None),
            ctx,
        };
        renderer.ctx.check()?;
        Ok(renderer)
    }

    /// Replaces the environment map (its rotation comes from each view's `env_rotate_deg`).
    ///
    /// # Errors
    /// [`GpuError::EnvTooLarge`] when the map exceeds the device's texture size.
    pub fn set_env(&mut self, env: &EnvMap) -> Result<(), GpuError> {
        self.env_texture = upload_env(&self.ctx, env)?;
        self.frame_bind_group = frame_bind_group(&self.ctx.device, &self.layouts.frame, &self.uniforms, &self.env_texture, &self.env_sampler);
        self.ctx.check()
    }

    /// The device this renderer draws with.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    pub fn stats(&self) -> SceneStats {
        self.stats
    }

    pub fn has_table(&self) -> bool {
        self.has_table
    }

    /// Whether hybrid flags by direction masks (conservative: never misses) rather than by the
    /// table's samples (round one's flag).
    pub fn has_direction_masks(&self) -> bool {
        self.has_masks
    }

    /// Bytes of the uploaded direction masks (0 without them).
    pub fn direction_mask_bytes(&self) -> u64 {
        self.mask_bytes
    }

    /// Uploads `masks` (for this renderer's mesh: `mirrorbake_bake::visibility::direction_masks`
    /// or a table's) so that hybrid flags by them from the next frame on.
    ///
    /// # Errors
    /// [`GpuError::Masks`] when they do not fit the mesh.
    pub fn set_direction_masks(&mut self, masks: &mirrorbake_core::visibility::DirectionMasks) -> Result<(), GpuError> {
        masks.validate(self.stats.triangle_count).map_err(GpuError::Masks)?;
        let device = &self.ctx.device;
        let (index, words) = mask_buffers(device, Some(masks), &self.bvh_leaf_triangles);
        self.table_bind_group = table_bind_group(device, &self.layouts.table, &self.table_buffers, &index, &words);
        self.has_masks = true;
        self.mask_bytes = masks.bytes() as u64;
        Ok(())
    }

    /// Whether `mode` can be drawn: on the GPU at all, and with a table where it needs one.
    ///
    /// # Errors
    /// [`GpuError::UnsupportedMode`], [`GpuError::NoTable`] or [`GpuError::FlagOnly`].
    pub fn check_mode(&self, mode: Mode) -> Result<(), GpuError> {
        if !GPU_MODES.contains(&mode) {
            return Err(GpuError::UnsupportedMode(mode));
        }
        // hybrid with direction masks needs no table
        if mode.needs_table() && !self.has_table && !(mode == Mode::Hybrid && self.has_masks) {
            return Err(GpuError::NoTable(mode));
        }
        if self.flag_only && mode != Mode::Hybrid && mode.needs_table() {
            return Err(GpuError::FlagOnly(mode));
        }
        Ok(())
    }

    /// Whether `view` can be rendered in `mode`: the mode is available, spp is in 1..=65536 and,
    /// for table modes, the view's K is the table's (as the CPU renderer requires).
    ///
    /// # Errors
    /// [`GpuError::UnsupportedMode`], [`GpuError::NoTable`], [`GpuError::Spp`],
    /// [`GpuError::BounceMismatch`] or a bad camera.
    pub fn check_view(&self, mode: Mode, view: &View) -> Result<(), GpuError> {
        self.check_mode(mode)?;
        if view.spp == 0 || view.spp > 65_536 {
            return Err(GpuError::Spp(view.spp));
        }
        // hybrid with direction masks reads no table, so its K does not matter
        let reads_table = mode.needs_table() && !(mode == Mode::Hybrid && self.has_masks);
        if reads_table && view.max_bounces != self.table_max_bounces {
            return Err(GpuError::BounceMismatch { table: self.table_max_bounces, view: view.max_bounces });
        }
        view.camera.try_build(view.width, view.height)?;
        Ok(())
    }

    /// The environment rotation a view sees: the view's `env_rotate_deg`, which replaces the
    /// map's own (as mirrorbake-render's `Scene::render` does).
    pub fn env_rotation_rad(&self, view: &View) -> f32 {
        view.env_rotate_deg.to_radians()
    }

    /// Writes the uniforms of one pass: `view`'s camera at `width` × `height` (which may differ
    /// from `view.width/height`, e.g. a resized window), sampling sub-pixel `offset`.
    ///
    /// # Errors
    /// A camera that cannot define rays.
    pub fn write_frame(&self, view: &View, width: u32, height: u32, offset: (f32, f32), output: OutputEncoding) -> Result<(), GpuError> {
        let rays = view.camera.try_build(width, height)?;
        let depth = depth_range(&rays, self.bounds_centre, self.bounds_radius);
        let mut u = FrameUniforms::new(&rays, view.camera.fov_y_deg, width, height, offset, depth, self.env_rotation_rad(view), self.table_params, output, self.vertex_interp);
        // The mirror paths of hybrid and raytrace: K and the origin offset
        u.options[1] = view.max_bounces as u32;
        u.env[2] = self.trace_offset;
        u.set_material(&self.material);
        self.ctx.queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        Ok(())
    }

    fn pipelines_for(&self, format: wgpu::TextureFormat) -> Arc<ModePipelines> {
        let mut cache = self.pipelines.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(p) = cache.iter().find(|p| p.format == format) {
            return p.clone();
        }
        let p = Arc::new(ModePipelines::new(&self.ctx.device, &self.layouts, format));
        cache.push(p.clone());
        p
    }

    /// Records one frame of `mode` into `encoder`: the per-vertex compute pass (`table-vertex`),
    /// then background and mesh into `target`, restricted to `scissor` if given. `clear` clears
    /// the colour first (pass false to draw a second mode into the other half of a split view).
    /// The uniforms are those of the last [`GpuRenderer::write_frame`].
    ///
    /// # Errors
    /// [`GpuError::UnsupportedMode`] or [`GpuError::NoTable`].
    pub fn draw(&self, encoder: &mut wgpu::CommandEncoder, target: &DrawTarget<'_>, mode: Mode, scissor: Option<Scissor>, clear: bool) -> Result<(), GpuError> {
        self.check_mode(mode)?;
        let pipelines = self.pipelines_for(target.format);

        // table-vertex, step 1: the lookup once per vertex
        if mode == Mode::TableVertex {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("vertex radiance"), timestamp_writes: None });
            pass.set_pipeline(&self.vertex_radiance_pipeline);
            pass.set_bind_group(0, &self.frame_bind_group, &[]);
            pass.set_bind_group(1, &self.table_bind_group, &[]);
            pass.set_bind_group(2, &self.radiance_write_bind_group, &[]);
            pass.dispatch_workgroups((self.stats.vertex_count as u32).div_ceil(64).max(1), 1, 1);
        }

        // hybrid and raytrace: the visibility target (cleared to "not flagged") and the counters
        let mut hybrid_slot = self.hybrid_targets.lock().unwrap_or_else(|p| p.into_inner());
        let hybrid = if crate::hybrid::traces(mode) {
            let passes = self.hybrid_passes();
            let targets = match hybrid_slot.take() {
                Some(t) if t.width == target.width && t.height == target.height => hybrid_slot.insert(t),
                _ => hybrid_slot.insert(HybridTargets::new(&self.ctx.device, passes, &self.layouts.hybrid_composite, target.width, target.height)),
            };
            encoder.clear_buffer(&targets.counts, 0, None);
            Some((passes, &*targets))
        } else {
            None
        };

        // Background, then the mesh over it
        let load = if clear { wgpu::LoadOp::Clear(wgpu::Color::BLACK) } else { wgpu::LoadOp::Load };
        let visibility = hybrid.map(|(_, t)| color_attachment(&t.visibility_view, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)));
        let attachments = [Some(color_attachment(target.color, load)), visibility];
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(mode.name()),
            color_attachments: if hybrid.is_some() { &attachments } else { &attachments[..1] },
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: target.depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        set_scissor(&mut pass, scissor, target);
        pass.set_bind_group(0, &self.frame_bind_group, &[]);
        pass.set_bind_group(1, &self.table_bind_group, &[]);
        pass.set_bind_group(2, &self.radiance_read_bind_group, &[]);
        pass.set_pipeline(if hybrid.is_some() { &pipelines.hybrid_background } else { &pipelines.background });
        pass.draw(0..3, 0..1);
        let mesh_pipeline = match mode {
            Mode::TableVertex => &pipelines.table_vertex,
            Mode::TablePixel => &pipelines.table_pixel,
            Mode::Hybrid => &pipelines.hybrid,
            Mode::Raytrace => &pipelines.raytrace,
            _ => &pipelines.envmap,
        };
        pass.set_pipeline(mesh_pipeline);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.draw(0..self.vertex_draw_count, 0..1);
        drop(pass);

        // hybrid and raytrace: trace the flagged pixels, then put their colours over the frame
        if let Some((passes, targets)) = hybrid {
            passes.record_trace(encoder, targets, &self.frame_bind_group, &self.table_bind_group, &self.bvh_bind_group);
            let mut pass = begin_overlay_pass(encoder, "hybrid composite", target.color);
            set_scissor(&mut pass, scissor, target);
            pass.set_bind_group(0, &self.frame_bind_group, &[]);
            pass.set_bind_group(1, &self.table_bind_group, &[]);
            pass.set_bind_group(2, &targets.composite_bind_group, &[]);
            pass.set_pipeline(&pipelines.hybrid_composite);
            pass.draw(0..3, 0..1);
        }
        Ok(())
    }

    /// `hybrid`'s compute passes, built on first use.
    fn hybrid_passes(&self) -> &HybridPasses {
        self.hybrid_passes.get_or_init(|| HybridPasses::new(&self.ctx.device, &self.layouts.frame, &self.layouts.table, &self.layouts.bvh))
    }

    /// The table bind group and layouts, for the probe pass (`headless.rs`).
    /// The BVH bind group, its layout and the leaf → mesh triangle map, for the trace probe.
    pub(crate) fn trace_parts(&self) -> (&wgpu::BindGroupLayout, &wgpu::BindGroup, &[u32]) {
        (&self.layouts.bvh, &self.bvh_bind_group, &self.bvh_leaf_triangles)
    }

    pub(crate) fn probe_parts(&self) -> (&wgpu::BindGroupLayout, &wgpu::BindGroup, &wgpu::BindGroupLayout, &wgpu::BindGroup, &wgpu::BindGroupLayout) {
        (&self.layouts.frame, &self.frame_bind_group, &self.layouts.table, &self.table_bind_group, &self.layouts.probe)
    }
}

/// A colour attachment that is stored after `load`.
fn color_attachment(view: &wgpu::TextureView, load: wgpu::LoadOp<wgpu::Color>) -> wgpu::RenderPassColorAttachment<'_> {
    wgpu::RenderPassColorAttachment { view, depth_slice: None, resolve_target: None, ops: wgpu::Operations { load, store: wgpu::StoreOp::Store } }
}

/// A render pass drawing over what `view` holds, without depth (hybrid's composite, the
/// viewer's panel).
pub(crate) fn begin_overlay_pass<'e>(encoder: &'e mut wgpu::CommandEncoder, label: &str, view: &wgpu::TextureView) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(color_attachment(view, wgpu::LoadOp::Load))],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Restricts `pass` to `scissor`, clamped to the target.
fn set_scissor(pass: &mut wgpu::RenderPass<'_>, scissor: Option<Scissor>, target: &DrawTarget<'_>) {
    if let Some((x, y, w, h)) = scissor {
        let x = x.min(target.width);
        let y = y.min(target.height);
        pass.set_scissor_rect(x, y, w.min(target.width - x), h.min(target.height - y));
    }
}

/// Checks that `table` fits `mesh` and the device; returns the lookup constants.
fn check_table(mesh: &Mesh, table: &Table, limits: &wgpu::Limits, adapter: &str) -> Result<[u32; 4], GpuError> {
    let mismatch = |reason: String| GpuError::TableMismatch { mesh: mesh.source().to_string(), reason };
    let h = &table.header;
    if h.vertex_count as usize != mesh.vertex_count() || h.mesh_fingerprint != mesh.fingerprint() {
        return Err(mismatch(format!(
            "the table was baked from {} vertices with fingerprint {:016x}; the mesh has {} with {:016x}",
            h.vertex_count,
            h.mesh_fingerprint,
            mesh.vertex_count(),
            mesh.fingerprint()
        )));
    }
    let s = table.sample_count();
    let expected = mesh.vertex_count() * s;
    if table.k.len() != expected || table.exit.len() != expected {
        return Err(mismatch(format!("{} k and {} exit entries for {} vertices × {s} samples", table.k.len(), table.exit.len(), mesh.vertex_count())));
    }
    let bytes = expected as u64 * 4;
    let limit = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
    if bytes > limit {
        return Err(GpuError::TableTooLarge { bytes, limit, adapter: adapter.to_string() });
    }
    let SampleLayout::LatLong { azimuths, rings } = h.params.layout;
    Ok([s as u32, azimuths, rings, mesh.vertex_count() as u32])
}

/// Uploads `env` as a mip-mapped texture: Rgba32Float where the device can filter it, else
/// Rgba16Float. The mips are 2 × 2 box averages (only level 0 is sampled, so the GPU matches the
/// CPU's bilinear exactly; the chain is there for a future filtered mode).
fn upload_env(ctx: &GpuContext, env: &EnvMap) -> Result<wgpu::Texture, GpuError> {
    let limit = ctx.device.limits().max_texture_dimension_2d;
    let (w, h) = (env.width(), env.height());
    if w > limit as usize || h > limit as usize {
        return Err(GpuError::EnvTooLarge { width: w, height: h, limit });
    }
    let f32_ok = ctx.float32_filterable();
    let format = if f32_ok { wgpu::TextureFormat::Rgba32Float } else { wgpu::TextureFormat::Rgba16Float };
    let levels = 32 - (w.max(h) as u32).leading_zeros();
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("environment"),
        size: wgpu::Extent3d { width: w as u32, height: h as u32, depth_or_array_layers: 1 },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let mut level: Vec<[f32; 4]> = env.texels().iter().map(|t| [t.x, t.y, t.z, 1.0]).collect();
    let (mut lw, mut lh) = (w, h);
    for mip in 0..levels {
        let bytes: Vec<u8> = if f32_ok {
            bytemuck::cast_slice(&level).to_vec()
        } else {
            level.iter().flat_map(|p| p.map(f32_to_f16)).flat_map(u16::to_le_bytes).collect()
        };
        let texel_bytes = if f32_ok { 16 } else { 8 };
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo { texture: &texture, mip_level: mip, origin: wgpu::Origin3d::ZERO, aspect: wgpu::TextureAspect::All },
            &bytes,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some((lw * texel_bytes) as u32), rows_per_image: Some(lh as u32) },
            wgpu::Extent3d { width: lw as u32, height: lh as u32, depth_or_array_layers: 1 },
        );
        // Next level: 2 × 2 box average (odd sizes clamp)
        let (nw, nh) = ((lw / 2).max(1), (lh / 2).max(1));
        let mut next = vec![[0.0f32; 4]; nw * nh];
        for y in 0..nh {
            for x in 0..nw {
                let mut sum = [0.0f32; 4];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let p = level[(2 * y + dy).min(lh - 1) * lw + (2 * x + dx).min(lw - 1)];
                    for c in 0..4 {
                        sum[c] += 0.25 * p[c];
                    }
                }
                next[y * nw + x] = sum;
            }
        }
        level = next;
        (lw, lh) = (nw, nh);
    }
    Ok(texture)
}

/// f32 → IEEE half, round to nearest even; overflow saturates to infinity.
fn f32_to_f16(x: f32) -> u16 {
    let bits = x.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exp = ((bits >> 23) & 0xff) as i32;
    let man = bits & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = m >> shift;
        let rem = m & ((1 << shift) - 1);
        let mid = 1 << (shift - 1);
        let round = (rem > mid || (rem == mid && half & 1 == 1)) as u32;
        return sign | (half + round) as u16;
    }
    let half = ((e as u32) << 10) | (man >> 13);
    let rem = man & 0x1fff;
    let round = (rem > 0x1000 || (rem == 0x1000 && half & 1 == 1)) as u32;
    sign | (half + round) as u16
}

/// The table group's buffers other than the masks (kept so the masks can be replaced).
struct TableBuffers {
    samples: wgpu::Buffer,
    exits: wgpu::Buffer,
    normals: wgpu::Buffer,
    positions: wgpu::Buffer,
}

/// The masks' index in BVH leaf order (2 · leaf + side, what the fragment knows) and their
/// pool; a single-word index says "no masks" to the shader.
fn mask_buffers(device: &wgpu::Device, masks: Option<&mirrorbake_core::visibility::DirectionMasks>, leaf_triangles: &[u32]) -> (wgpu::Buffer, wgpu::Buffer) {
    let (index, words): (Vec<u32>, Vec<u32>) = match masks {
        Some(m) if m.triangle_count() > 0 => {
            let index = leaf_triangles.iter().flat_map(|&t| [m.index[2 * t as usize], m.index[2 * t as usize + 1]]).collect();
            (index, m.words.clone())
        }
        _ => (vec![0], vec![0]),
    };
    let storage = |label: &str, v: &[u32]| device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: bytemuck::cast_slice(v), usage: wgpu::BufferUsages::STORAGE });
    (storage("direction mask index", &index), storage("direction mask words", &words))
}

fn table_bind_group(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, t: &TableBuffers, mask_index: &wgpu::Buffer, mask_words: &wgpu::Buffer) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("table"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: t.samples.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: t.exits.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: t.normals.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 3, resource: t.positions.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 4, resource: mask_index.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 5, resource: mask_words.as_entire_binding() },
        ],
    })
}

fn frame_bind_group(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, uniforms: &wgpu::Buffer, env: &wgpu::Texture, sampler: &wgpu::Sampler) -> wgpu::BindGroup {
    let view = env.create_view(&wgpu::TextureViewDescriptor::default());
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("frame"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&view) },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(sampler) },
        ],
    })
}

/// trace.wgsl's group 3: the BVH's nodes and triangles (`bvh.rs`), read by compute passes.
pub(crate) fn bvh_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("bvh"),
        entries: &[storage_entry(0, wgpu::ShaderStages::COMPUTE, true), storage_entry(1, wgpu::ShaderStages::COMPUTE, true)],
    })
}

pub(crate) fn storage_entry(binding: u32, visibility: wgpu::ShaderStages, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Storage { read_only }, has_dynamic_offset: false, min_binding_size: None },
        count: None,
    }
}

impl Layouts {
    fn new(device: &wgpu::Device) -> Layouts {
        let all = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE;
        let frame = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: all,
                    ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: all,
                    ty: wgpu::BindingType::Texture {
                        // Filterable either way: Rgba32Float only where FLOAT32_FILTERABLE is on
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry { binding: 2, visibility: all, ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering), count: None },
            ],
        });
        let table = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("table"),
            entries: &[storage_entry(0, all, true), storage_entry(1, all, true), storage_entry(2, all, true), storage_entry(3, all, true), storage_entry(4, all, true), storage_entry(5, all, true)],
        });
        let radiance_read = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("vertex radiance (read)"),
            entries: &[storage_entry(0, wgpu::ShaderStages::FRAGMENT, true)],
        });
        let radiance_write = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("vertex radiance (write)"),
            entries: &[storage_entry(0, wgpu::ShaderStages::COMPUTE, false)],
        });
        let probe = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("probe"),
            entries: &[storage_entry(0, wgpu::ShaderStages::COMPUTE, true), storage_entry(1, wgpu::ShaderStages::COMPUTE, false)],
        });
        let bvh = bvh_layout(device);
        let hybrid_composite = HybridPasses::composite_layout(device);
        Layouts { frame, table, radiance_read, radiance_write, probe, bvh, hybrid_composite }
    }
}

pub(crate) fn compute_pipeline(
    device: &wgpu::Device,
    source: &shaders::ShaderSource,
    entry: &str,
    layouts: &[Option<&wgpu::BindGroupLayout>],
) -> wgpu::ComputePipeline {
    let module = source.create_module(device);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some(source.name), bind_group_layouts: layouts, immediate_size: 0 });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(source.name),
        layout: Some(&layout),
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

impl ModePipelines {
    fn new(device: &wgpu::Device, layouts: &Layouts, format: wgpu::TextureFormat) -> ModePipelines {
        let mesh_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mesh modes"),
            bind_group_layouts: &[Some(&layouts.frame), Some(&layouts.table), Some(&layouts.radiance_read)],
            immediate_size: 0,
        });
        let composite_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("hybrid composite"),
            bind_group_layouts: &[Some(&layouts.frame), Some(&layouts.table), Some(&layouts.hybrid_composite)],
            immediate_size: 0,
        });
        // hybrid's raster pass also writes the visibility target (its background leaves it alone)
        let color = Some(wgpu::ColorTargetState { format, blend: None, write_mask: wgpu::ColorWrites::ALL });
        let visibility = |write_mask| Some(wgpu::ColorTargetState { format: VISIBILITY_FORMAT, blend: None, write_mask });
        let plain = [color.clone()];
        let with_visibility = [color.clone(), visibility(wgpu::ColorWrites::ALL)];
        let background_with_visibility = [color, visibility(wgpu::ColorWrites::empty())];
        #[derive(Clone, Copy, PartialEq)]
        enum Draws {
            // A fullscreen triangle behind everything
            Background,
            // The mesh, depth-tested
            Mesh,
            // A fullscreen triangle with no depth buffer
            Composite,
        }
        let build = |source: &shaders::ShaderSource, vs: &str, fs: &str, draws: Draws, targets: &[Option<wgpu::ColorTargetState>]| {
            let module = source.create_module(device);
            let buffers = [Some(MeshVertex::layout())];
            let mesh = draws == Draws::Mesh;
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(source.name),
                layout: Some(if draws == Draws::Composite { &composite_layout } else { &mesh_layout }),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: if mesh { &buffers } else { &[] },
                },
                // Two-sided: no culling; the shaders turn the normal on back faces
                primitive: wgpu::PrimitiveState { topology: wgpu::PrimitiveTopology::TriangleList, front_face: wgpu::FrontFace::Ccw, cull_mode: None, ..Default::default() },
                depth_stencil: (draws != Draws::Composite).then(|| wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(mesh),
                    depth_compare: Some(if mesh { wgpu::CompareFunction::Less } else { wgpu::CompareFunction::Always }),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState { module: &module, entry_point: Some(fs), compilation_options: Default::default(), targets }),
                multiview_mask: None,
                cache: None,
            })
        };
        ModePipelines {
            format,
            background: build(&shaders::BACKGROUND, "vs_background", "fs_background", Draws::Background, &plain),
            envmap: build(&shaders::ENVMAP, "vs_mesh", "fs_envmap", Draws::Mesh, &plain),
            table_vertex: build(&shaders::TABLE_VERTEX, "vs_mesh", "fs_table_vertex", Draws::Mesh, &plain),
            table_pixel: build(&shaders::TABLE_PIXEL, "vs_mesh", "fs_table_pixel", Draws::Mesh, &plain),
            hybrid_background: build(&shaders::BACKGROUND, "vs_background", "fs_background", Draws::Background, &background_with_visibility),
            hybrid: build(&shaders::HYBRID, "vs_mesh", "fs_hybrid", Draws::Mesh, &with_visibility),
            raytrace: build(&shaders::HYBRID, "vs_mesh", "fs_raytrace", Draws::Mesh, &with_visibility),
            hybrid_composite: build(&shaders::HYBRID_COMPOSITE, "vs_background", "fs_hybrid_composite", Draws::Composite, &plain),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_conversion_matches_known_values() {
        assert_eq!(f32_to_f16(0.0), 0);
        assert_eq!(f32_to_f16(1.0), 0x3c00);
        assert_eq!(f32_to_f16(-2.0), 0xc000);
        assert_eq!(f32_to_f16(65504.0), 0x7bff);
        assert_eq!(f32_to_f16(1e6), 0x7c00);
        assert_eq!(f32_to_f16(0.5), 0x3800);
        assert_eq!(f32_to_f16(6.0e-8), 0x0001);
    }
}
