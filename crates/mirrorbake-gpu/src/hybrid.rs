//! `hybrid` on the GPU: ray tracing only where the tables flag self-reflection, in compute
//! passes over the flagged pixels.
//!
//! One frame (recorded by [`GpuRenderer::draw`](crate::GpuRenderer::draw)):
//! 1. raster: background, then the mesh with `fs_hybrid` (`shaders/hybrid.wgsl`), which draws
//!    exact envmap where no table can self-reflect and writes the surface point (BVH leaf,
//!    barycentrics) of every flagged pixel to a visibility target;
//! 2. `cs_hybrid_queue` gathers the flagged pixels into a queue and `cs_hybrid_args` sizes
//!    the next dispatch from its length (`shaders/hybrid_trace.wgsl`);
//! 3. `cs_hybrid_trace`, dispatched indirectly, rebuilds each queued pixel's reflection and
//!    follows its mirror path through the BVH (`shaders/trace.wgsl`);
//! 4. a fullscreen composite copies the traced colours over the flagged pixels.
//!
//! `raytrace` runs the same passes with every fragment flagged (`fs_raytrace`).
//!
//! The trace is a compute pass rather than a loop in the fragment shader: full workgroups of
//! flagged pixels only, no quad helpers, and on lavapipe the fragment-stage loop returned misses
//! for rays that the same WGSL finds in compute (`tests/trace_matches_cpu.rs` pins the latter).

use crate::renderer::compute_pipeline;
use mirrorbake_core::mode::Mode;
use crate::shaders;

/// Whether `mode` runs the trace passes: `hybrid`, and `raytrace` with every pixel flagged.
pub fn traces(mode: Mode) -> bool {
    matches!(mode, Mode::Hybrid | Mode::Raytrace)
}

/// The visibility target's format: leaf + 1 (0 = not flagged) and the barycentrics as bits.
pub const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;

/// Byte size of WGSL `HybridCounts`.
pub(crate) const COUNTS_BYTES: u64 = 16;

/// What the trace passes of `hybrid` or `raytrace` did in one frame (or summed over a render's sub-pixel passes): the
/// GPU side of mirrorbake-render's `RenderStats`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraceCounts {
    /// Pixel samples on the object.
    pub object_samples: u64,
    /// Of those, the samples ray traced (flagged).
    pub traced_samples: u64,
    /// Secondary rays cast for them.
    pub secondary_rays: u64,
}

impl TraceCounts {
    /// Share of the object's samples that were ray traced.
    pub fn traced_share(&self) -> f64 {
        self.traced_samples as f64 / self.object_samples.max(1) as f64
    }

    /// From WGSL `HybridCounts` (pixels, rays, covered, pad).
    pub(crate) fn from_words(w: [u32; 4]) -> TraceCounts {
        TraceCounts { object_samples: w[2] as u64, traced_samples: w[0] as u64, secondary_rays: w[1] as u64 }
    }
}

impl std::ops::AddAssign for TraceCounts {
    fn add_assign(&mut self, o: TraceCounts) {
        self.object_samples += o.object_samples;
        self.traced_samples += o.traced_samples;
        self.secondary_rays += o.secondary_rays;
    }
}

/// Bind group layouts and compute pipelines, built once per renderer on first use.
pub(crate) struct HybridPasses {
    pub targets_layout: wgpu::BindGroupLayout,
    pub args_layout: wgpu::BindGroupLayout,
    queue: wgpu::ComputePipeline,
    args: wgpu::ComputePipeline,
    trace: wgpu::ComputePipeline,
}

impl HybridPasses {
    /// `frame`, `table` and `bvh` are the renderer's groups 0, 1 and 3.
    pub fn new(device: &wgpu::Device, frame: &wgpu::BindGroupLayout, table: &wgpu::BindGroupLayout, bvh: &wgpu::BindGroupLayout) -> HybridPasses {
        let compute = wgpu::ShaderStages::COMPUTE;
        let storage = |binding, stages, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: stages,
            ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Storage { read_only }, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        let targets_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hybrid targets"),
            entries: &[visibility_entry(0, compute), storage(1, compute, false), storage(2, compute, false), storage(3, compute, false)],
        });
        let args_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hybrid dispatch args"),
            entries: &[storage(3, compute, false), storage(4, compute, false)],
        });
        let pipeline = |entry, group2| compute_pipeline(device, &shaders::HYBRID_TRACE, entry, &[Some(frame), Some(table), Some(group2), Some(bvh)]);
        HybridPasses {
            queue: pipeline("cs_hybrid_queue", &targets_layout),
            args: pipeline("cs_hybrid_args", &args_layout),
            trace: pipeline("cs_hybrid_trace", &targets_layout),
            targets_layout,
            args_layout,
        }
    }

    /// The composite pass's layout (group 2): the visibility and the traced colours, read.
    pub fn composite_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hybrid composite"),
            entries: &[
                visibility_entry(0, fragment),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: fragment,
                    ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Storage { read_only: true }, has_dynamic_offset: false, min_binding_size: None },
                    count: None,
                },
            ],
        })
    }

    /// Records steps 2 and 3 (the queue, its size, the trace) after the raster pass.
    pub fn record_trace(&self, encoder: &mut wgpu::CommandEncoder, targets: &HybridTargets, frame: &wgpu::BindGroup, table: &wgpu::BindGroup, bvh: &wgpu::BindGroup) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("hybrid trace"), timestamp_writes: None });
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, table, &[]);
        pass.set_bind_group(2, &targets.bind_group, &[]);
        pass.set_bind_group(3, bvh, &[]);
        pass.set_pipeline(&self.queue);
        pass.dispatch_workgroups(targets.width.div_ceil(8), targets.height.div_ceil(8), 1);
        pass.set_pipeline(&self.args);
        pass.set_bind_group(2, &targets.args_bind_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
        pass.set_pipeline(&self.trace);
        pass.set_bind_group(2, &targets.bind_group, &[]);
        pass.dispatch_workgroups_indirect(&targets.dispatch, 0);
    }
}

fn visibility_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture { sample_type: wgpu::TextureSampleType::Uint, view_dimension: wgpu::TextureViewDimension::D2, multisampled: false },
        count: None,
    }
}

/// The per-image resources of `hybrid`, kept while the image size stays the same.
pub(crate) struct HybridTargets {
    pub width: u32,
    pub height: u32,
    pub visibility_view: wgpu::TextureView,
    /// WGSL `HybridCounts`: cleared before each frame, copied out for [`TraceCounts`].
    pub counts: wgpu::Buffer,
    /// WGSL `DispatchArgs`, written by `cs_hybrid_args`.
    dispatch: wgpu::Buffer,
    pub bind_group: wgpu::BindGroup,
    args_bind_group: wgpu::BindGroup,
    pub composite_bind_group: wgpu::BindGroup,
}

impl HybridTargets {
    pub fn new(device: &wgpu::Device, passes: &HybridPasses, composite_layout: &wgpu::BindGroupLayout, width: u32, height: u32) -> HybridTargets {
        let visibility = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("hybrid visibility"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: VISIBILITY_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let visibility_view = visibility.create_view(&wgpu::TextureViewDescriptor::default());
        let pixels = width as u64 * height as u64;
        let buffer = |label, size, usage| device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false });
        let traced = buffer("hybrid traced", pixels * 16, wgpu::BufferUsages::STORAGE);
        let queue = buffer("hybrid queue", pixels * 4, wgpu::BufferUsages::STORAGE);
        let counts = buffer(
            "hybrid counts",
            COUNTS_BYTES,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
        );
        let dispatch = buffer("hybrid dispatch", 12, wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT);
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hybrid targets"),
            layout: &passes.targets_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&visibility_view) },
                wgpu::BindGroupEntry { binding: 1, resource: traced.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: queue.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: counts.as_entire_binding() },
            ],
        });
        let args_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hybrid dispatch args"),
            layout: &passes.args_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 3, resource: counts.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: dispatch.as_entire_binding() },
            ],
        });
        let composite_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hybrid composite"),
            layout: composite_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&visibility_view) },
                wgpu::BindGroupEntry { binding: 1, resource: traced.as_entire_binding() },
            ],
        });
        HybridTargets { width, height, visibility_view, counts, dispatch, bind_group, args_bind_group, composite_bind_group }
    }
}
