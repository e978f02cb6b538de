//! GPU frame times of every GPU mode on the built-in teapot (paper bake: S = 257, K = 8) under
//! the built-in `city` map, at 512 × 512 and 1920 × 1080:
//! `cargo run --release -p mirrorbake-gpu --example gpu_bench [FRAMES]`.

use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::table::BakeParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: usize = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(30);
    println!("adapter: {}", mirrorbake_gpu::adapter_info()?);
    let mesh = mirrorbake_assets::builtin_mesh("teapot").ok_or("no built-in teapot")?;
    let env = mirrorbake_assets::load_env("city")?;
    let start = std::time::Instant::now();
    let table = bake(&mesh, &BakeParams::paper(), &BakeOptions::default())?.table;
    println!("teapot: {} vertices, {} triangles; bake {:.1} s", mesh.vertex_count(), mesh.triangle_count(), start.elapsed().as_secs_f64());
    let rows = mirrorbake_gpu::bench(&mesh, Some(&table), &env, &[(512, 512), (1920, 1080)], frames)?;
    println!("| mode | size | median ms | × envmap |\n| --- | --- | --- | --- |");
    for r in rows {
        println!("| {} | {}×{} | {:.2} | {:.2} |", r.mode, r.width, r.height, r.median_ms, r.ratio_to_envmap);
    }
    Ok(())
}
