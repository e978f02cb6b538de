//! Headless rendering: [`GpuRenderer::render`] draws a view into an offscreen Rgba32Float target
//! once per sub-pixel offset (`View::pixel_offsets`, the CPU's stratified box filter), averages
//! the passes in a storage buffer and reads the linear image back as an `RgbImage`. Tone mapping
//! stays on the CPU (`RgbImage::to_srgb8`).

use crate::error::GpuError;
use crate::hybrid::{TraceCounts, COUNTS_BYTES};
use crate::renderer::{compute_pipeline, DrawTarget, GpuRenderer, DEPTH_FORMAT};
use crate::shaders;
use crate::uniforms::{AccumUniforms, MaskQuery, OutputEncoding, ProbeQuery, ProbeResult, TraceQuery, TraceResult};
use glam::Vec3;
use mirrorbake_core::{camera::Camera, image::RgbImage, mesh::Mesh, mode::Mode, view::View};
use wgpu::util::DeviceExt;

/// The colour format of offscreen passes: linear float, read back exactly.
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// Offscreen targets for one image size, kept between renders of that size.
pub(crate) struct Offscreen {
    pub width: u32,
    pub height: u32,
    pub color_view: wgpu::TextureView,
    pub depth_view: wgpu::TextureView,
    accum: wgpu::Buffer,
    readback: wgpu::Buffer,
    accum_uniforms: wgpu::Buffer,
    accum_bind_group: wgpu::BindGroup,
    accum_pipeline: wgpu::ComputePipeline,
}

/// A colour texture and a depth texture of one size.
pub(crate) fn create_targets(device: &wgpu::Device, width: u32, height: u32, format: wgpu::TextureFormat) -> (wgpu::Texture, wgpu::Texture) {
    let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
    let tex = |label, format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let color = tex("offscreen colour", format, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC);
    let depth = tex("depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
    (color, depth)
}

impl Offscreen {
    fn new(device: &wgpu::Device, width: u32, height: u32) -> Offscreen {
        let (color, depth) = create_targets(device, width, height, OFFSCREEN_FORMAT);
        let color_view = color.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());
        let bytes = width as u64 * height as u64 * 16;
        let accum = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("accumulated image"),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let accum_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("accumulate uniforms"),
            size: std::mem::size_of::<AccumUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("accumulate"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Storage { read_only: false }, has_dynamic_offset: false, min_binding_size: None },
                    count: None,
                },
            ],
        });
        let accum_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("accumulate"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: accum_uniforms.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&color_view) },
                wgpu::BindGroupEntry { binding: 2, resource: accum.as_entire_binding() },
            ],
        });
        let accum_pipeline = compute_pipeline(device, &shaders::ACCUMULATE, "cs_accumulate", &[Some(&layout)]);
        Offscreen { width, height, color_view, depth_view, accum, readback, accum_uniforms, accum_bind_group, accum_pipeline }
    }
}

/// Maps `buffer` (MAP_READ), waits, and copies its bytes out.
pub(crate) fn read_mapped(ctx: &crate::context::GpuContext, buffer: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    read_mapped_prefix(ctx, buffer, buffer.size())
}

/// As [`read_mapped`], the first `bytes` of the buffer only (a batch smaller than its buffer).
pub(crate) fn read_mapped_prefix(ctx: &crate::context::GpuContext, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, ..bytes, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait_idle()?;
    match rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(GpuError::Readback(e.to_string())),
        Err(_) => return Err(GpuError::Readback("the map callback never ran".into())),
    }
    let bytes = buffer.get_mapped_range(..bytes).map_err(|e| GpuError::Readback(e.to_string()))?.to_vec();
    buffer.unmap();
    Ok(bytes)
}

impl GpuRenderer {
    /// Checks an image size against the device's texture and storage limits.
    ///
    /// # Errors
    /// [`GpuError::ImageTooLarge`].
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), GpuError> {
        let limits = self.ctx.device.limits();
        if width > limits.max_texture_dimension_2d || height > limits.max_texture_dimension_2d {
            return Err(GpuError::ImageTooLarge { width, height, reason: format!("max_texture_dimension_2d is {}", limits.max_texture_dimension_2d) });
        }
        let bytes = width as u64 * height as u64 * 16;
        if bytes > limits.max_storage_buffer_binding_size || bytes > limits.max_buffer_size {
            return Err(GpuError::ImageTooLarge { width, height, reason: format!("{bytes} bytes of float RGBA exceed the storage binding limit") });
        }
        Ok(())
    }

    /// Renders `mode` as `view` sees it: linear RGB, `view.width` × `view.height`, `view.spp`
    /// stratified sub-pixel passes averaged (the CPU's box filter).
    ///
    /// # Errors
    /// A mode the GPU does not run or that lacks a table, a table baked for another K, a bad
    /// camera or spp, an image beyond the device's limits, a lost device or a validation error.
    pub fn render(&self, mode: Mode, view: &View) -> Result<RgbImage, GpuError> {
        Ok(self.render_counted(mode, view)?.0)
    }

    /// As [`GpuRenderer::render`], with what the trace passes of `hybrid` and `raytrace` did,
    /// summed over the sub-pixel passes (all zero for the other modes).
    ///
    /// # Errors
    /// As [`GpuRenderer::render`].
    pub fn render_counted(&self, mode: Mode, view: &View) -> Result<(RgbImage, TraceCounts), GpuError> {
        self.check_view(mode, view)?;
        let (width, height) = (view.width, view.height);
        self.check_size(width, height)?;
        let device = &self.ctx.device;
        let queue = &self.ctx.queue;
        let mut slot = self.headless.lock().unwrap_or_else(|p| p.into_inner());
        let off = match slot.take() {
            Some(o) if o.width == width && o.height == height => slot.insert(o),
            _ => slot.insert(Offscreen::new(device, width, height)),
        };
        let target = DrawTarget { color: &off.color_view, depth: &off.depth_view, format: OFFSCREEN_FORMAT, width, height };

        // One pass per sub-pixel offset, accumulated with weight 1 / spp
        let offsets = View::pixel_offsets(view.spp);
        // The trace counters of every pass, copied out as each pass ends and read once at the end
        let counts_readback = crate::hybrid::traces(mode).then(|| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("hybrid counts readback"),
                size: COUNTS_BYTES * offsets.len() as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        let weight = 1.0 / offsets.len() as f32;
        for (i, &offset) in offsets.iter().enumerate() {
            self.write_frame(view, width, height, offset, OutputEncoding::LINEAR)?;
            let accum = AccumUniforms { width, height, weight, clear: (i == 0) as u32 };
            queue.write_buffer(&off.accum_uniforms, 0, bytemuck::bytes_of(&accum));
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render") });
            self.draw(&mut encoder, &target, mode, None, true)?;
            if let Some(readback) = &counts_readback {
                let targets = self.hybrid_targets.lock().unwrap_or_else(|p| p.into_inner());
                if let Some(t) = targets.as_ref() {
                    encoder.copy_buffer_to_buffer(&t.counts, 0, readback, COUNTS_BYTES * i as u64, COUNTS_BYTES);
                }
            }
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("accumulate"), timestamp_writes: None });
                pass.set_pipeline(&off.accum_pipeline);
                pass.set_bind_group(0, &off.accum_bind_group, &[]);
                pass.dispatch_workgroups(width.div_ceil(8), height.div_ceil(8), 1);
            }
            if i + 1 == offsets.len() {
                encoder.copy_buffer_to_buffer(&off.accum, 0, &off.readback, 0, off.accum.size());
            }
            queue.submit([encoder.finish()]);
            self.ctx.check()?;
        }
        let mut counts = TraceCounts::default();
        if let Some(readback) = &counts_readback {
            let bytes = read_mapped(&self.ctx, readback)?;
            for w in bytemuck::cast_slice::<u8, u32>(&bytes).chunks_exact(4) {
                counts += TraceCounts::from_words([w[0], w[1], w[2], w[3]]);
            }
        }

        // Read back the average
        let bytes = read_mapped(&self.ctx, &off.readback)?;
        let texels: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        Ok((RgbImage { width, height, pixels: texels.iter().map(|t| Vec3::new(t[0], t[1], t[2])).collect() }, counts))
    }

    /// What the last `hybrid` or `raytrace` frame drawn (by any path: headless, bench or viewer)
    /// traced; zero before the first.
    ///
    /// # Errors
    /// A lost device.
    pub fn last_trace_counts(&self) -> Result<TraceCounts, GpuError> {
        let slot = self.hybrid_targets.lock().unwrap_or_else(|p| p.into_inner());
        let Some(targets) = slot.as_ref() else {
            return Ok(TraceCounts::default());
        };
        let device = &self.ctx.device;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("hybrid counts readback"),
            size: COUNTS_BYTES,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("hybrid counts") });
        encoder.copy_buffer_to_buffer(&targets.counts, 0, &readback, 0, COUNTS_BYTES);
        self.ctx.queue.submit([encoder.finish()]);
        let bytes = read_mapped(&self.ctx, &readback)?;
        let words: &[u32] = bytemuck::cast_slice(&bytes);
        Ok(TraceCounts::from_words([words[0], words[1], words[2], words[3]]))
    }

    /// Runs the WGSL lookup (`table_lookup.wgsl`) on explicit queries and returns the groups it
    /// formed and their radiance under the current environment rotated by `env_rotate_deg`: the
    /// test hook that pins the shader to `BakedMesh::lookup_with_k1`.
    ///
    /// # Errors
    /// [`GpuError::NoTable`], a lost device or a validation error.
    pub fn probe_lookup(&self, queries: &[ProbeQuery], env_rotate_deg: f32) -> Result<Vec<ProbeResult>, GpuError> {
        if !self.has_table() {
            return Err(GpuError::NoTable(Mode::TablePixel));
        }
        if queries.is_empty() {
            return Ok(Vec::new());
        }
        // Frame uniforms: only the table constants and the env rotation matter here
        let camera = Camera { origin: Vec3::Z, target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 45.0 };
        let view = View { camera, width: 1, height: 1, spp: 1, max_bounces: 8, exposure: 0.0, env_rotate_deg };
        self.write_frame(&view, 1, 1, (0.5, 0.5), OutputEncoding::LINEAR)?;
        let (frame_layout, frame_bg, table_layout, table_bg, _) = self.probe_parts();
        self.run_probe(&shaders::LOOKUP_PROBE, "cs_probe", &[(frame_layout, frame_bg), (table_layout, table_bg)], &[], queries)
    }

    /// Runs the WGSL traversal (`trace.wgsl`) on explicit rays: the closest hit and where the
    /// mirror path from the same ray leaves after at most `max_bounces` reflections, with the
    /// secondary-ray offset of the renderer's table. The test hook that pins the shader to
    /// mirrorbake-bake's `Bvh::intersect` and `Tracer::follow`.
    ///
    /// # Errors
    /// A lost device or a validation error.
    pub fn probe_trace(&self, rays: &[(Vec3, Vec3)], max_bounces: u8) -> Result<Vec<TraceResult>, GpuError> {
        if rays.is_empty() {
            return Ok(Vec::new());
        }
        let camera = Camera { origin: Vec3::Z, target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 45.0 };
        let view = View { camera, width: 1, height: 1, spp: 1, max_bounces, exposure: 0.0, env_rotate_deg: 0.0 };
        self.write_frame(&view, 1, 1, (0.5, 0.5), OutputEncoding::LINEAR)?;
        let queries: Vec<TraceQuery> = rays.iter().map(|(o, d)| TraceQuery { origin: o.to_array(), _pad0: 0, dir: d.to_array(), _pad1: 0 }).collect();
        // Groups as hybrid's: 0 frame, 1 table (unused here), 2 the probe's, 3 the BVH
        let (frame_layout, frame_bg, table_layout, table_bg, _) = self.probe_parts();
        let (bvh_layout, bvh_bg, leaf_triangles) = self.trace_parts();
        let mut results: Vec<TraceResult> =
            self.run_probe(&shaders::TRACE_PROBE, "cs_trace_probe", &[(frame_layout, frame_bg), (table_layout, table_bg)], &[(bvh_layout, bvh_bg)], &queries)?;
        for r in &mut results {
            if r.triangle != u32::MAX {
                r.triangle = leaf_triangles[r.triangle as usize];
            }
        }
        Ok(results)
    }

    /// Runs hybrid's conservative flag (`direction_masks.wgsl`) on explicit (triangle, side,
    /// mirror direction) queries for `mesh` (this renderer's): whether each is traced. The test
    /// hook that pins the shader to `DirectionMasks::may_hit`.
    ///
    /// # Errors
    /// [`GpuError::Masks`] without masks or for a triangle out of range; a lost device.
    pub fn probe_direction_masks(&self, mesh: &Mesh, queries: &[(usize, usize, Vec3)]) -> Result<Vec<bool>, GpuError> {
        if !self.has_direction_masks() {
            return Err(GpuError::Masks("this renderer has none".into()));
        }
        if queries.is_empty() {
            return Ok(Vec::new());
        }
        let (_, _, leaf_triangles) = self.trace_parts();
        let mut leaf_of = vec![u32::MAX; mesh.triangle_count()];
        for (leaf, &t) in leaf_triangles.iter().enumerate() {
            if let Some(slot) = leaf_of.get_mut(t as usize) {
                *slot = leaf as u32;
            }
        }
        let mut packed = Vec::with_capacity(queries.len());
        for &(t, side, r) in queries {
            let leaf = *leaf_of.get(t).ok_or_else(|| GpuError::Masks(format!("triangle {t} of {}", mesh.triangle_count())))?;
            packed.push(MaskQuery { r: r.to_array(), leaf, ids: mesh.triangles()[t], side: side as u32 });
        }
        let (frame_layout, frame_bg, table_layout, table_bg, _) = self.probe_parts();
        let out: Vec<u32> = self.run_probe(&shaders::MASK_PROBE, "cs_mask_probe", &[(frame_layout, frame_bg), (table_layout, table_bg)], &[], &packed)?;
        Ok(out.into_iter().map(|v| v != 0).collect())
    }

    /// One compute dispatch of `entry` over `queries`: the bind groups `before` at groups 0..,
    /// then the probe's (queries, results), then `after`; returns the results.
    fn run_probe<Q: bytemuck::Pod, R: bytemuck::Pod>(
        &self,
        shader: &shaders::ShaderSource,
        entry: &str,
        before: &[(&wgpu::BindGroupLayout, &wgpu::BindGroup)],
        after: &[(&wgpu::BindGroupLayout, &wgpu::BindGroup)],
        queries: &[Q],
    ) -> Result<Vec<R>, GpuError> {
        let device = &self.ctx.device;
        let (_, _, _, _, probe_layout) = self.probe_parts();
        let layouts: Vec<Option<&wgpu::BindGroupLayout>> =
            before.iter().map(|(l, _)| Some(*l)).chain([Some(probe_layout)]).chain(after.iter().map(|(l, _)| Some(*l))).collect();
        let pipeline = compute_pipeline(device, shader, entry, &layouts);
        let query_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("probe queries"),
            contents: bytemuck::cast_slice(queries),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let size = (queries.len() * std::mem::size_of::<R>()) as u64;
        let results = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe results"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("probe"),
            layout: probe_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: query_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: results.as_entire_binding() },
            ],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("probe") });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("probe"), timestamp_writes: None });
            pass.set_pipeline(&pipeline);
            for (i, (_, bg)) in before.iter().enumerate() {
                pass.set_bind_group(i as u32, *bg, &[]);
            }
            pass.set_bind_group(before.len() as u32, &bind_group, &[]);
            for (i, (_, bg)) in after.iter().enumerate() {
                pass.set_bind_group((before.len() + 1 + i) as u32, *bg, &[]);
            }
            pass.dispatch_workgroups((queries.len() as u32).div_ceil(64), 1, 1);
        }
        encoder.copy_buffer_to_buffer(&results, 0, &readback, 0, size);
        self.ctx.queue.submit([encoder.finish()]);
        self.ctx.check()?;
        let bytes = read_mapped(&self.ctx, &readback)?;
        Ok(bytemuck::cast_slice(&bytes).to_vec())
    }
}
