//! `bake --gpu` (`mirrorbake_gpu::bake`, shaders/bake.wgsl) against the CPU bake on the same
//! mesh and parameters: the same header, and the same k and exit index for at least 99.9 % of
//! samples. The rest are paths that part in f32 round-off: the shader's frame, reflection and
//! traversal arithmetic is not the CPU's bit for bit, so a ray grazing an edge may pick the other
//! triangle, and an exit direction on a cell boundary of the quantiser may round to the
//! neighbouring cell. The test sorts the differing samples into those kinds and prints them.

mod common;

use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Table};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// (samples differing in k, differing only in the exit index, of which exit cells adjacent).
fn differences(cpu: &Table, gpu: &Table) -> (usize, usize, usize) {
    let q = cpu.header.params.quantizer;
    let (mut k_differs, mut exit_differs, mut adjacent) = (0, 0, 0);
    for i in 0..cpu.k.len() {
        if cpu.k[i] != gpu.k[i] {
            k_differs += 1;
        } else if cpu.exit[i] != gpu.exit[i] {
            exit_differs += 1;
            let angle = q.decode(cpu.exit[i] as u32).angle_between(q.decode(gpu.exit[i] as u32));
            if angle <= 2.5 * q.max_error_rad() {
                adjacent += 1;
            }
        }
    }
    (k_differs, exit_differs, adjacent)
}

fn compare(name: &str, mesh: &Mesh, params: &BakeParams) {
    let Some(ctx) = common::context_or_skip(name) else {
        return;
    };
    let cpu = bake(mesh, params, &BakeOptions::default()).unwrap();
    let calls = Arc::new(AtomicU64::new(0));
    let calls2 = calls.clone();
    let options = BakeOptions { progress: Some(Arc::new(move |done, total| {
        assert!(done <= total);
        calls2.fetch_add(1, Ordering::Relaxed);
    })), ..Default::default() };
    let gpu = mirrorbake_gpu::bake::bake(&ctx, mesh, params, &options).unwrap();
    assert!(calls.load(Ordering::Relaxed) >= 1);
    let (c, g) = (&cpu.table, &gpu.table);
    assert_eq!(c.header.mesh_fingerprint, g.header.mesh_fingerprint);
    assert_eq!((c.header.vertex_count, c.header.triangle_count, c.header.params), (g.header.vertex_count, g.header.triangle_count, g.header.params));
    let (k_differs, exit_differs, adjacent) = differences(c, g);
    let n = c.k.len();
    let share = (k_differs + exit_differs) as f64 / n as f64;
    println!(
        "{name}: {} of {n} samples differ ({:.4} %): k {k_differs}, exit only {exit_differs} ({adjacent} in a neighbouring cell); rays CPU {} GPU {} ({:.2} M rays/s on {})",
        k_differs + exit_differs,
        100.0 * share,
        c.header.rays_traced,
        g.header.rays_traced,
        gpu.report.rays_per_sec / 1e6,
        gpu.report.device.as_deref().unwrap_or("?"),
    );
    assert!(share <= 1e-3, "{name}: {:.4} % of samples differ", 100.0 * share);
    // The ray counts follow from the tables, so they agree as closely
    assert!((c.header.rays_traced as f64 - g.header.rays_traced as f64).abs() <= 1e-3 * c.header.rays_traced as f64);
    // A shard is the same rows of the whole GPU table
    let shard = mirrorbake_gpu::bake::bake_shard(&ctx, mesh, params, 5..mesh.vertex_count() / 2, &BakeOptions::default()).unwrap().shard;
    let s = params.layout.count();
    assert_eq!(shard.first_vertex, 5);
    assert_eq!(shard.table.k, g.k[5 * s..mesh.vertex_count() / 2 * s]);
    assert_eq!(shard.table.exit, g.exit[5 * s..mesh.vertex_count() / 2 * s]);
}

#[test]
fn gpu_bake_of_a_coarse_teapot_is_the_cpu_table() {
    let mesh = mirrorbake_assets::load_mesh("teapot:6").unwrap();
    compare("teapot:6, paper samples", &mesh, &BakeParams::paper());
}

#[test]
fn gpu_bake_of_the_teapot_is_the_cpu_table() {
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    compare("teapot, coarse samples", &mesh, &BakeParams::try_new("coarse", 8).unwrap());
}

#[test]
fn gpu_bake_refuses_bad_parameters_and_stops_when_cancelled() {
    let Some(ctx) = common::context_or_skip("gpu_bake_refuses_bad_parameters") else {
        return;
    };
    let mesh = mirrorbake_assets::load_mesh("teapot:4").unwrap();
    let bad = BakeParams { max_bounces: 0, ..BakeParams::paper() };
    let e = mirrorbake_gpu::bake::bake(&ctx, &mesh, &bad, &BakeOptions::default()).unwrap_err();
    assert!(e.to_string().contains("max-bounces"), "{e}");
    let e = mirrorbake_gpu::bake::bake_shard(&ctx, &mesh, &BakeParams::paper(), 0..mesh.vertex_count() + 1, &BakeOptions::default()).unwrap_err();
    assert!(e.to_string().contains("only"), "{e}");
    let cancel = Arc::new(AtomicBool::new(true));
    let e = mirrorbake_gpu::bake::bake(&ctx, &mesh, &BakeParams::paper(), &BakeOptions { cancel: Some(cancel), ..Default::default() }).unwrap_err();
    assert!(matches!(e, mirrorbake_gpu::GpuError::Bake(mirrorbake_bake::BakeError::Cancelled)), "{e}");
}
