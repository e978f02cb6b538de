//! `mirrorbake bake --gpu`: the bake (mirrorbake-bake's `bake`) in compute passes. Each
//! invocation of `shaders/bake.wgsl` traces one (vertex, sample): the sample ray reflected at the
//! vertex and its mirror path through the BVH, with the WGSL traversal `hybrid` and `raytrace`
//! use (`trace.wgsl`). The CPU then quantises the exit directions with the CPU bake's own
//! `ExitQuantizer`, so a table differs from the CPU's only where a path itself differs (f32
//! round-off in the shader's arithmetic; see `tests/bake_matches_cpu.rs`).
//!
//! The vertices go in batches, each one dispatch, submitted and read back before the next: the
//! first batch is small, and batches double while one takes under [`TARGET_BATCH_SECS`], up to
//! the device's buffer and dispatch limits and 2^24 samples (256 MiB of results). So no dispatch runs long enough to trip a driver's
//! watchdog (about 2 s on Windows), progress and Ctrl-C are seen between batches, and a fast GPU
//! is not held back by per-batch overhead.

use crate::bvh::GpuBvh;
use crate::context::GpuContext;
use crate::error::GpuError;
use crate::headless::read_mapped_prefix;
use crate::renderer::{bvh_layout, compute_pipeline, storage_entry};
use crate::shaders;
use crate::uniforms::FrameUniforms;
use bytemuck::Zeroable;
use mirrorbake_bake::{check_memory, check_params, dense_header, BakeError, BakeOptions, BakeOutput, BakeReport, ShardOutput};
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Shard, Table, TRAPPED};
use std::ops::Range;
use std::sync::atomic::Ordering;
use std::time::Instant;
use wgpu::util::DeviceExt;

/// One sample's result, field for field WGSL's `BakeSample`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct BakeSample {
    exit_dir: [f32; 3],
    k: u32,
}

/// WGSL's `BakeBatch`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct BakeBatch {
    first_vertex: u32,
    vertices: u32,
    samples: u32,
    row: u32,
}

/// Samples in the first batch (a quarter of a million: a fraction of a second even on lavapipe).
const FIRST_BATCH_SAMPLES: u64 = 1 << 18;
/// Samples in the largest batch (256 MiB of results): beyond it the per-batch overhead is
/// already small, and device and host memory stay bounded.
const MAX_BATCH_SAMPLES: u64 = 1 << 24;
/// Batches double while one takes less than this.
pub const TARGET_BATCH_SECS: f64 = 0.25;
/// WGSL's `TRAPPED_K`.
const GPU_TRAPPED: u32 = 0;
const WORKGROUP: u32 = 64;

/// Bakes the table of `mesh` on the GPU of `ctx`: the table [`mirrorbake_bake::bake`] gives, up
/// to f32 round-off in the shader (same layout, K, quantiser and header). `options.threads` is
/// not used; `options.direction_masks` computes the masks on the CPU afterwards.
///
/// # Errors
/// As the CPU bake ([`GpuError::Bake`]: parameters, memory, cancellation), a mesh larger than
/// the device's storage buffers, or a device error.
pub fn bake(ctx: &GpuContext, mesh: &Mesh, params: &BakeParams, options: &BakeOptions) -> Result<BakeOutput, GpuError> {
    let (table, report) = bake_range(ctx, mesh, params, 0..mesh.vertex_count(), options, options.direction_masks)?;
    Ok(BakeOutput { table, report })
}

/// Bakes the vertices `vertices` of `mesh` only, on the GPU: a shard, as
/// [`mirrorbake_bake::bake_shard`] makes.
///
/// # Errors
/// As [`bake`], and an empty range or one past the mesh's vertices.
pub fn bake_shard(ctx: &GpuContext, mesh: &Mesh, params: &BakeParams, vertices: Range<usize>, options: &BakeOptions) -> Result<ShardOutput, GpuError> {
    let n = mesh.vertex_count();
    let range_err = |reason: String| GpuError::Bake(BakeError::Range { start: vertices.start, end: vertices.end, reason });
    if vertices.start >= vertices.end {
        return Err(range_err("the range is empty".into()));
    }
    if vertices.end > n {
        return Err(range_err(format!("the mesh has only {n} vertices (0..{n})")));
    }
    let (table, mut report) = bake_range(ctx, mesh, params, vertices.clone(), options, false)?;
    report.shard = Some([vertices.start, vertices.end]);
    Ok(ShardOutput { shard: Shard { table, first_vertex: vertices.start as u32, mesh_vertex_count: n as u32 }, report })
}

fn bake_range(ctx: &GpuContext, mesh: &Mesh, params: &BakeParams, vertices: Range<usize>, options: &BakeOptions, masks: bool) -> Result<(Table, BakeReport), GpuError> {
    let start = Instant::now();
    check_params(params)?;
    check_memory(vertices.len(), params)?;
    let device = &ctx.device;
    let limits = device.limits();
    let s = params.layout.count();
    let cancelled = || options.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed));

    // The mesh, its BVH and the sample directions on the device
    let bvh_start = Instant::now();
    let bvh = GpuBvh::build(mesh);
    let vertex_words: Vec<[f32; 4]> = mesh.positions().iter().zip(mesh.normals()).flat_map(|(p, n)| [[p.x, p.y, p.z, 0.0], [n.x, n.y, n.z, 0.0]]).collect();
    let sample_words: Vec<[f32; 4]> = (0..s as u32).map(|i| params.layout.direction(i).extend(0.0).to_array()).collect();
    let adapter = ctx.adapter_description();
    let storage = |label: &str, bytes: &[u8]| -> Result<wgpu::Buffer, GpuError> {
        if bytes.len() as u64 > limits.max_storage_buffer_binding_size as u64 {
            return Err(GpuError::MeshTooLarge { what: label.to_string(), bytes: bytes.len() as u64, limit: limits.max_storage_buffer_binding_size as u64, adapter: adapter.clone() });
        }
        // A zero-sized binding is invalid: an empty mesh still gets one element
        let bytes = if bytes.is_empty() { &[0u8; 16][..] } else { bytes };
        Ok(device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: bytes, usage: wgpu::BufferUsages::STORAGE }))
    };
    let nodes = storage("bvh nodes", bytemuck::cast_slice(&bvh.nodes))?;
    let tris = storage("bvh triangles", bytemuck::cast_slice(&bvh.tris))?;
    let vertex_buf = storage("bake vertices", bytemuck::cast_slice(&vertex_words))?;
    let sample_buf = storage("bake samples", bytemuck::cast_slice(&sample_words))?;
    let mut frame = FrameUniforms::zeroed();
    frame.options[1] = params.max_bounces as u32;
    frame.env[2] = params.offset_scale * mesh.extent();
    let frame_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("bake frame"), contents: bytemuck::bytes_of(&frame), usage: wgpu::BufferUsages::UNIFORM });
    let batch_buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("bake batch"),
        size: std::mem::size_of::<BakeBatch>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });

    // Batches: as many samples as one output buffer and one dispatch may hold
    let sample_bytes = std::mem::size_of::<BakeSample>() as u64;
    let max_groups = limits.max_compute_workgroups_per_dimension as u64;
    let max_samples = (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size) / sample_bytes;
    let max_samples = max_samples.min(max_groups * max_groups * WORKGROUP as u64).min(MAX_BATCH_SAMPLES).max(s as u64);
    let max_batch_vertices = (max_samples / s as u64).max(1) as usize;
    let out_bytes = max_batch_vertices.min(vertices.len().max(1)) as u64 * s as u64 * sample_bytes;
    let out_buf = device.create_buffer(&wgpu::BufferDescriptor { label: Some("bake out"), size: out_bytes, usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC, mapped_at_creation: false });
    let readback = device.create_buffer(&wgpu::BufferDescriptor { label: Some("bake readback"), size: out_bytes, usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST, mapped_at_creation: false });

    let uniform_entry = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
        count: None,
    };
    let storage_entry = |binding, read_only| storage_entry(binding, wgpu::ShaderStages::COMPUTE, read_only);
    let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("bake frame"), entries: &[uniform_entry(0)] });
    let bake_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("bake"),
        entries: &[storage_entry(0, true), storage_entry(1, true), storage_entry(2, false), uniform_entry(3)],
    });
    let bvh_layout = bvh_layout(device);
    let bind = |label, layout, buffers: &[&wgpu::Buffer]| {
        let entries: Vec<_> = buffers.iter().enumerate().map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() }).collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout, entries: &entries })
    };
    let frame_bg = bind("bake frame", &frame_layout, &[&frame_buf]);
    let bake_bg = bind("bake", &bake_layout, &[&vertex_buf, &sample_buf, &out_buf, &batch_buf]);
    let bvh_bg = bind("bvh", &bvh_layout, &[&nodes, &tris]);
    // Groups as trace.wgsl expects: 0 frame, 3 the BVH (2 unused)
    let pipeline = compute_pipeline(device, &shaders::BAKE, "cs_bake", &[Some(&frame_layout), Some(&bake_layout), None, Some(&bvh_layout)]);
    ctx.check()?;
    let bvh_secs = bvh_start.elapsed().as_secs_f64();

    // Trace batch after batch
    let trace_start = Instant::now();
    let v_count = vertices.len();
    let mut k = vec![0u8; v_count * s];
    let mut exit = vec![0u16; v_count * s];
    let mut rays = 0u64;
    let mut batch_vertices = ((FIRST_BATCH_SAMPLES / s as u64).max(1) as usize).min(max_batch_vertices);
    let mut done = 0usize;
    while done < v_count {
        if cancelled() {
            return Err(BakeError::Cancelled.into());
        }
        let n = batch_vertices.min(v_count - done);
        let samples = (n * s) as u64;
        let groups = samples.div_ceil(WORKGROUP as u64);
        let (gx, gy) = (groups.min(max_groups) as u32, groups.div_ceil(max_groups) as u32);
        let batch = BakeBatch { first_vertex: (vertices.start + done) as u32, vertices: n as u32, samples: s as u32, row: gx * WORKGROUP };
        ctx.queue.write_buffer(&batch_buf, 0, bytemuck::bytes_of(&batch));
        let batch_start = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("bake batch") });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("bake"), timestamp_writes: None });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &frame_bg, &[]);
            pass.set_bind_group(1, &bake_bg, &[]);
            pass.set_bind_group(3, &bvh_bg, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        encoder.copy_buffer_to_buffer(&out_buf, 0, &readback, 0, samples * sample_bytes);
        ctx.queue.submit([encoder.finish()]);
        ctx.check()?;
        let bytes = read_mapped_prefix(ctx, &readback, samples * sample_bytes)?;
        let batch_secs = batch_start.elapsed().as_secs_f64();
        let results: &[BakeSample] = bytemuck::cast_slice(&bytes);
        let base = done * s;
        for (i, r) in results.iter().enumerate() {
            // As the CPU bake (bake_tile): k reflections (k rays), or trapped (K rays); exits for k ≥ 2 only
            if r.k == GPU_TRAPPED {
                k[base + i] = TRAPPED;
                rays += params.max_bounces as u64;
            } else {
                k[base + i] = r.k as u8;
                rays += r.k as u64;
                if r.k >= 2 {
                    exit[base + i] = params.quantizer.encode(mirrorbake_core::glam::Vec3::from_array(r.exit_dir)) as u16;
                }
            }
        }
        done += n;
        if let Some(p) = &options.progress {
            p(done as u64, v_count as u64);
        }
        if batch_secs < TARGET_BATCH_SECS {
            batch_vertices = (batch_vertices * 2).min(max_batch_vertices);
        }
    }
    let trace_secs = trace_start.elapsed().as_secs_f64();

    let header = dense_header(mesh, params, v_count, rays);
    // The masks are a region query, not rays: the CPU's (mirrorbake_bake::visibility)
    let masks_start = Instant::now();
    let masks = masks.then(|| mirrorbake_bake::visibility::direction_masks(mesh, &mirrorbake_bake::Bvh::build(mesh), params.offset_scale));
    let masks_secs = masks.as_ref().map(|_| masks_start.elapsed().as_secs_f64());
    let table = Table { header, k, exit, masks };
    let mut report = BakeReport::new(mesh, &table, 1, bvh_secs, trace_secs, start.elapsed().as_secs_f64());
    report.masks_secs = masks_secs;
    report.device = Some(ctx.adapter_description());
    Ok((table, report))
}
