//! The precomputation (paper 2.1; SPEC steps 1–3): for every vertex and each of its S sample
//! rays, reflect the view ray about the vertex normal, follow the mirror path on the object, and
//! store its reflection count k and, for k ≥ 2, the quantized exit direction.
//! Parallel over vertices with rayon; each vertex writes only its own slice, so the table is
//! the same byte for byte at any thread count. For the same reason a range of vertices can be
//! baked on its own ([`bake_shard`]) and the shards joined ([`mirrorbake_core::table::merge`])
//! into the same bytes as one bake.

use crate::bvh::Bvh;
use crate::first_hit::FirstRays;
use crate::report::BakeReport;
use crate::trace::{PathEnd, Tracer};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::ENCODING_DENSE;
use mirrorbake_core::table::{BakeParams, Shard, Table, TableHeader, FORMAT_VERSION, TRAPPED};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Why a bake could not run.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    #[error("invalid bake parameter: {0}")]
    Params(String),
    #[error("the table would need {needed_mib} MiB but this machine has {available_mib} MiB of memory: use fewer samples")]
    TooLarge { needed_mib: u64, available_mib: u64 },
    #[error("could not start {threads} bake threads: {reason}")]
    Threads { threads: usize, reason: String },
    #[error("vertices {start}..{end}: {reason}")]
    Range { start: usize, end: usize, reason: String },
    #[error("the bake was cancelled")]
    Cancelled,
}

/// Progress callback: (vertices done, vertices in all). Called from worker threads.
pub type ProgressFn = Arc<dyn Fn(u64, u64) + Send + Sync>;

/// How a bake runs (not what it computes: the table does not depend on these).
#[derive(Clone, Default)]
pub struct BakeOptions {
    /// Worker threads; `None` uses all cores.
    pub threads: Option<usize>,
    pub progress: Option<ProgressFn>,
    /// Set it from any thread (a Ctrl-C handler) to stop the bake: workers check it before every
    /// tile of vertices (one, or 16 on a big tree), so it returns [`BakeError::Cancelled`]
    /// within a few vertices' work.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Also compute the hybrid's direction masks ([`crate::visibility::direction_masks`]) and
    /// store them in the table (a whole bake only: masks are per triangle, shards per vertex).
    pub direction_masks: bool,
}

#[derive(Debug)]
pub struct BakeOutput {
    pub table: Table,
    pub report: BakeReport,
}

/// A baked range of vertices: the shard and its report.
#[derive(Debug)]
pub struct ShardOutput {
    pub shard: Shard,
    pub report: BakeReport,
}

/// Bakes the self-reflection table of `mesh`.
///
/// # Errors
/// [`BakeError`] for K = 0, an invalid sample layout, a table larger than the machine's memory,
/// a thread pool that cannot start, or a cancelled bake.
pub fn bake(mesh: &Mesh, params: &BakeParams, options: &BakeOptions) -> Result<BakeOutput, BakeError> {
    let (table, report) = bake_range(mesh, params, 0..mesh.vertex_count(), options, options.direction_masks, None)?;
    Ok(BakeOutput { table, report })
}

/// Bakes the vertices `vertices` of `mesh` only: a shard, which [`mirrorbake_core::table::merge`]
/// joins with the shards of the other vertices into the table [`bake`] gives, byte for byte.
///
/// # Errors
/// As [`bake`], and [`BakeError::Range`] for an empty range or one past the mesh's vertices.
pub fn bake_shard(mesh: &Mesh, params: &BakeParams, vertices: Range<usize>, options: &BakeOptions) -> Result<ShardOutput, BakeError> {
    let n = mesh.vertex_count();
    let range_err = |reason: String| BakeError::Range { start: vertices.start, end: vertices.end, reason };
    if vertices.start >= vertices.end {
        return Err(range_err("the range is empty".into()));
    }
    if vertices.end > n {
        return Err(range_err(format!("the mesh has only {n} vertices (0..{n})")));
    }
    let first_vertex = vertices.start as u32;
    let (table, mut report) = bake_range(mesh, params, vertices.clone(), options, false, None)?;
    report.shard = Some([vertices.start, vertices.end]);
    Ok(ShardOutput { shard: Shard { table, first_vertex, mesh_vertex_count: n as u32 }, report })
}

/// The header of a freshly baked table of `vertices` vertices of `mesh` (dense, this format
/// version): what every baker (this one, the GPU's) writes.
pub fn dense_header(mesh: &Mesh, params: &BakeParams, vertices: usize, rays_traced: u64) -> TableHeader {
    TableHeader {
        version: FORMAT_VERSION,
        encoding: ENCODING_DENSE,
        mesh_fingerprint: mesh.fingerprint(),
        vertex_count: vertices as u32,
        triangle_count: mesh.triangle_count() as u32,
        params: *params,
        rays_traced,
    }
}

/// Whether `params` can be baked: a valid sample layout, K ≥ 1, an offset scale in (0, 0.1)
/// and exit indices that fit 16 bits. Every baker (this one, the GPU's) checks it first.
///
/// # Errors
/// [`BakeError::Params`] saying which.
pub fn check_params(params: &BakeParams) -> Result<(), BakeError> {
    params.layout.validate().map_err(BakeError::Params)?;
    if params.max_bounces == 0 {
        return Err(BakeError::Params("--max-bounces must be at least 1 (K counts reflections on the object)".into()));
    }
    if !(params.offset_scale.is_finite() && params.offset_scale > 0.0 && params.offset_scale < 0.1) {
        return Err(BakeError::Params(format!("offset scale {} must lie in (0, 0.1)", params.offset_scale)));
    }
    if params.quantizer.count() > u16::MAX as u32 + 1 {
        return Err(BakeError::Params(format!("{} exit directions do not fit 16 bits", params.quantizer.count())));
    }
    Ok(())
}

/// Whether a table of `vertices` vertices can be made: at most 2^32 − 1 samples (the table
/// format's counts and every renderer's sample index are 32-bit), and its dense form (3 bytes per
/// sample, and as much again while it is encoded) within half the machine's memory.
///
/// # Errors
/// [`BakeError::Params`] past the format, [`BakeError::TooLarge`] past the memory.
pub fn check_memory(vertices: usize, params: &BakeParams) -> Result<(), BakeError> {
    let samples = (vertices as u64).saturating_mul(params.layout.count() as u64);
    if samples > u32::MAX as u64 {
        return Err(BakeError::Params(format!("{vertices} vertices × {} samples exceed 2^32 samples, the table format's limit: bake in shards (--vertices) or with fewer samples", params.layout.count())));
    }
    let needed = samples.saturating_mul(3 + 3);
    let available = total_memory_bytes();
    if needed > available / 2 {
        return Err(BakeError::TooLarge { needed_mib: needed >> 20, available_mib: available >> 20 });
    }
    Ok(())
}

/// The bake of `vertices` (a valid, non-empty range, or all of an empty mesh's), in tiles and
/// groups of paths as `walks` says ([`bake_tile`]; `None`: [`walks_for`] the tree).
fn bake_range(mesh: &Mesh, params: &BakeParams, vertices: Range<usize>, options: &BakeOptions, masks: bool, walks: Option<Walks>) -> Result<(Table, BakeReport), BakeError> {
    let start = Instant::now();
    check_params(params)?;
    if options.threads == Some(0) {
        return Err(BakeError::Params("--threads must be at least 1".into()));
    }
    let s = params.layout.count();
    let v_count = vertices.len();
    check_memory(v_count, params)?;

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| BakeError::Threads { threads: options.threads.unwrap_or(0), reason: e.to_string() })?;
    let threads = pool.current_num_threads();

    // Build the BVH (in parallel, on the bake's threads)
    let bvh_start = Instant::now();
    let bvh = pool.install(|| Bvh::build(mesh));
    let bvh_secs = bvh_start.elapsed().as_secs_f64();

    // Trace every vertex's samples
    let trace_start = Instant::now();
    let tracer = Tracer::with_offset_scale(mesh, &bvh, params.offset_scale);
    let walks = walks.unwrap_or_else(|| walks_for(&bvh));
    let mut k = vec![0u8; v_count * s];
    let mut exit = vec![0u16; v_count * s];
    let rays = AtomicU64::new(0);
    let done = AtomicU64::new(0);
    let sample_dirs: Vec<_> = (0..s as u32).map(|i| params.layout.direction(i)).collect();
    const CHUNK: usize = 64;
    let cancelled = || options.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed));
    // Each vertex's row of the table, taken in space-filling order ([`spatial_order`]) and cut
    // into chunks of neighbouring vertices, whatever order the mesh lists them in
    let mut free_rows: Vec<Option<(&mut [u8], &mut [u16])>> = k.chunks_mut(s).zip(exit.chunks_mut(s)).map(Some).collect();
    let mut rows: Vec<Row> = spatial_order(&mesh.positions()[vertices.clone()])
        .into_iter()
        .map(|r| {
            let (k, exit) = free_rows[r as usize].take().expect("spatial_order takes each row once");
            Row { vertex: vertices.start + r as usize, k, exit }
        })
        .collect();
    drop(free_rows);
    // The chunks in an order that spreads each thread's stretch over a part of the mesh
    // ([`bake_order`]): a vertex's cost varies some 50× across a mesh (paths trapped inside it
    // trace K rays each, and they crowd in a few parts), so in mesh order the progress bar's
    // rate and ETA would be a few parts'. Each vertex writes only its own row: the table does
    // not depend on the order.
    let mut chunks: Vec<(usize, &mut [Row])> = rows.chunks_mut(CHUNK).enumerate().collect();
    let chunk_count = chunks.len();
    chunks.sort_by_key(|c| bake_order(c.0, chunk_count, threads));
    pool.install(|| {
        chunks.into_par_iter().for_each(|(_, chunk)| {
            if cancelled() {
                return;
            }
            let mut chunk_rays = 0u64;
            let mut firsts: Vec<FirstRays> = vec![];
            for tile in chunk.chunks_mut(walks.tile.max(1)) {
                // Checked before every tile, so a Ctrl-C stops the bake within a few vertices' work
                if cancelled() {
                    return;
                }
                bake_tile(&tracer, params, &sample_dirs, tile, walks.together, &mut chunk_rays, &mut firsts);
            }
            rays.fetch_add(chunk_rays, Ordering::Relaxed);
            let now = done.fetch_add(chunk.len() as u64, Ordering::Relaxed) + chunk.len() as u64;
            if let Some(p) = &options.progress {
                p(now, v_count as u64);
            }
        });
    });
    if cancelled() {
        return Err(BakeError::Cancelled);
    }
    let trace_secs = trace_start.elapsed().as_secs_f64();
    let rays_traced = rays.into_inner();

    let header = dense_header(mesh, params, v_count, rays_traced);
    let masks_start = Instant::now();
    let masks = masks.then(|| pool.install(|| crate::visibility::direction_masks(mesh, &bvh, params.offset_scale)));
    let masks_secs = masks.as_ref().map(|_| masks_start.elapsed().as_secs_f64());
    let table = Table { header, k, exit, masks };
    let mut report = BakeReport::new(mesh, &table, threads, bvh_secs, trace_secs, start.elapsed().as_secs_f64());
    report.masks_secs = masks_secs;
    Ok((table, report))
}

/// Chunks taken one after another in the bake's order (256 neighbouring vertices, whose rays
/// share BVH nodes in the caches).
const ORDER_GROUP: usize = 4;

/// Where chunk `chunk` of `chunks` comes in the bake's order on `threads` threads (a sort key):
/// the mesh cut into [`order_parts`] parts, and in each part the groups of [`ORDER_GROUP`]
/// chunks spread by [`spread_key`], then the chunk within its group. A thread keeps to a part
/// of the mesh, so its part of the BVH stays in its core's cache (spreading over the whole mesh
/// made the teapot's 2-thread trace 10 % slower; this order is the mesh order's speed on the
/// teapot and, within noise, at 320 k and 1 M vertices: docs/figures.md).
fn bake_order(chunk: usize, chunks: usize, threads: usize) -> (usize, usize, usize) {
    let parts = order_parts(threads, chunks);
    let part = chunk * parts / chunks;
    let start = |p: usize| (p * chunks).div_ceil(parts);
    let (first, len) = (start(part), start(part + 1) - start(part));
    (part, spread_key((chunk - first) / ORDER_GROUP, len.div_ceil(ORDER_GROUP)), chunk)
}

/// The parts [`bake_order`] cuts `chunks` into on `threads` threads: rayon halves a parallel
/// iterator's work until each thread has a piece, so a power of two parts at least `threads`
/// line up with its pieces (at most one part per chunk).
fn order_parts(threads: usize, chunks: usize) -> usize {
    threads.max(1).next_power_of_two().min(chunks.max(1))
}

/// Where item `i` of `n` comes in a spread order: i with its bits reversed (over the bits that
/// number n items), so that the items taken in any stretch of that order, and in each half of
/// it (rayon gives each thread a part), lie spread over all of them.
fn spread_key(i: usize, n: usize) -> usize {
    let bits = usize::BITS - n.saturating_sub(1).leading_zeros();
    if bits == 0 {
        return i;
    }
    i.reverse_bits() >> (usize::BITS - bits)
}

/// Vertices of a chunk baked together, sample by sample ([`bake_tile`]), on a tree larger than
/// [`TILE_TREE_BYTES`]. Against vertex by vertex, `bake teapot:177 --vertices 0..20000` (the
/// rim, 2 threads) traced in 0.86× the time and vertices 600,000..640,000 in 0.93×; 8 to 64
/// differ by less than the runs' noise (docs/figures.md, "In space-filling order, sample by
/// sample, and a sorting network").
const TILE: usize = 16;

/// Paths a bake on a tree larger than [`LANES_TREE_BYTES`] follows at once
/// ([`Tracer::follow_many`]: their walks interleaved, each one's waits on memory overlapping
/// the others' work). `bake teapot:177 --vertices 500000..510000 --threads 1`, two builds at
/// once: 2 at a time 0.79 × the trace of one at a time, 4 a further 0.87 ×, 6 and 8 no better
/// than 4 (docs/figures.md, "Four walks at once").
const LANES: usize = 4;

/// The tree size from which a bake takes [`TILE`] vertices sample by sample: below it the tree
/// stays in the caches anyway, and the teapot's trace (2 MB of tree) was 2 % slower in tiles
/// (the 16 vertices' rays and cuts, some 130 KB, do not stay in the first-level cache).
const TILE_TREE_BYTES: usize = 8 << 20;

/// The tree size from which a bake follows [`LANES`] paths at once: past a core's second-level
/// cache (1 MB on the EPYC here). The teapot's 1.6 MB tree: 1.07 × the bake's rays/s (`bench
/// bake`, alone, two rounds); the bunny's and `teapot:6`'s, some 0.2 MB: 0.95–0.98 × and
/// 1.02–1.05 ×, so they go one path at a time.
const LANES_TREE_BYTES: usize = 1 << 20;

/// How a bake takes its vertices' paths: `tile` vertices sample by sample ([`bake_tile`]),
/// and `together`, [`LANES`] paths at once. The table does not depend on either.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Walks {
    tile: usize,
    together: bool,
}

/// The walks a bake on `bvh` takes: [`TILE`] vertices on a tree larger than
/// [`TILE_TREE_BYTES`], else vertex by vertex; [`LANES`] paths at once on one larger than
/// [`LANES_TREE_BYTES`], else path by path.
fn walks_for(bvh: &Bvh) -> Walks {
    let bytes = bvh.walk_bytes();
    Walks { tile: if bytes > TILE_TREE_BYTES { TILE } else { 1 }, together: bytes > LANES_TREE_BYTES }
}

/// A vertex and its row of the table.
struct Row<'a> {
    vertex: usize,
    k: &'a mut [u8],
    exit: &'a mut [u16],
}

/// The rows of the vertices at `positions` (0-based) in the order a bake takes them: by the
/// Morton code of the position in their bounding box, 21 bits an axis, then by row. Neighbours in
/// this order are neighbours on the surface, whose rays share the tree's nodes and leaves in
/// the caches and follow nearly the same paths ([`bake_tile`]); a mesh that lists its
/// vertices in another order (a scan, a mesh shuffled by an exporter) bakes as fast as one
/// in order (`teapot:56` with its vertices shuffled took 1.6× the time in mesh order;
/// docs/figures.md, "In space-filling order, sample by sample, and a sorting network").
fn spatial_order(positions: &[Vec3]) -> Vec<u32> {
    let (lo, hi) = positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &q| (lo.min(q), hi.max(q)));
    const CELLS: f32 = ((1u32 << 21) - 1) as f32;
    let scale = CELLS / (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
    let cell = |x: f32| x.clamp(0.0, CELLS) as u32;
    let mut keyed: Vec<(u64, u32)> = positions
        .iter()
        .enumerate()
        .map(|(row, &q)| {
            let c = (q - lo) * scale;
            (obvhs::ploc::morton::morton_encode_u64(cell(c.x), cell(c.y), cell(c.z)), row as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, row)| row).collect()
}

/// The vertices of `tile` (neighbours in [`spatial_order`]): S sample rays each, reflected at
/// the vertex and followed on the object, written to the vertex's row. Sample by sample across
/// the tile rather than vertex by vertex: neighbouring vertices' rays for one sample leave in
/// nearly the same direction and follow nearly the same path, so each path finds the last
/// one's nodes and leaves in the cache (a big mesh's tree is many times the cache). With
/// `together`, [`LANES`] paths at a time, in the order of the loops: neighbouring vertices'
/// paths for one sample, or one vertex's for neighbouring samples.
#[allow(clippy::too_many_arguments)]
fn bake_tile(tracer: &Tracer, params: &BakeParams, sample_dirs: &[Vec3], tile: &mut [Row], together: bool, rays: &mut u64, firsts: &mut Vec<FirstRays>) {
    firsts.resize_with(firsts.len().max(tile.len()), FirstRays::default);
    for (first, row) in firsts.iter_mut().zip(tile.iter()) {
        first.prepare(tracer, sample_dirs, row.vertex);
    }
    let write = |row: &mut Row, s: usize, end: PathEnd| match end {
        PathEnd::Exit { k, dir } => {
            row.k[s] = k;
            row.exit[s] = if k >= 2 { params.quantizer.encode(dir) as u16 } else { 0 };
        }
        PathEnd::Trapped => {
            row.k[s] = TRAPPED;
            row.exit[s] = 0;
        }
    };
    let group = if together { LANES } else { 1 };
    let mut waiting: arrayvec::ArrayVec<(usize, usize), LANES> = arrayvec::ArrayVec::new();
    let run = |waiting: &mut arrayvec::ArrayVec<(usize, usize), LANES>, tile: &mut [Row], rays: &mut u64| {
        if waiting.len() == LANES {
            let paths: [(usize, usize); LANES] = std::array::from_fn(|i| waiting[i]);
            let ends = tracer.follow_many(paths.map(|(i, s)| (firsts[i].origin, firsts[i].dirs[s], &firsts[i].skip)), params.max_bounces, rays);
            for ((i, s), end) in paths.into_iter().zip(ends) {
                write(&mut tile[i], s, end);
            }
        } else {
            // One at a time, and the last few of a tile
            for &(i, s) in waiting.iter() {
                let f = &firsts[i];
                write(&mut tile[i], s, tracer.follow_skipping(f.origin, f.dirs[s], params.max_bounces, rays, &f.skip));
            }
        }
        waiting.clear();
    };
    for s in 0..sample_dirs.len() {
        for (i, first) in firsts[..tile.len()].iter().enumerate() {
            if first.escapes(s) {
                // The path the walk would have traced: one ray, no hit (k = 1)
                *rays += 1;
                write(&mut tile[i], s, PathEnd::Exit { k: 1, dir: first.dirs[s] });
                continue;
            }
            waiting.push((i, s));
            if waiting.len() == group {
                run(&mut waiting, tile, rays);
            }
        }
    }
    run(&mut waiting, tile, rays);
}

/// Physical memory, from /proc/meminfo where there is one; 16 GiB otherwise.
fn total_memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("MemTotal:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok()))
        .map(|kib| kib * 1024)
        .unwrap_or(16 << 30)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order of `n` chunks the bake takes on `threads` threads.
    fn order(n: usize, threads: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&c| bake_order(c, n, threads));
        order
    }

    #[test]
    fn the_spatial_order_takes_every_row_once_and_neighbours_one_after_another() {
        // `teapot:20` with its vertices shuffled: the order is a permutation of the rows, and
        // consecutive vertices in it lie closer than consecutive ones in the mesh's own order
        // (its patches' rows), and far closer than in the shuffled order
        let mesh = mirrorbake_assets::builtin::teapot::teapot_with_segments(20);
        let n = mesh.vertex_count();
        let mut shuffled: Vec<usize> = (0..n).collect();
        let mut seed = 11u64;
        for i in (1..n).rev() {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            shuffled.swap(i, (seed >> 33) as usize % (i + 1));
        }
        let p: Vec<Vec3> = shuffled.iter().map(|&o| mesh.positions()[o]).collect();
        let order = spatial_order(&p);
        let mut seen = vec![false; n];
        order.iter().for_each(|&r| seen[r as usize] = true);
        assert!(order.len() == n && seen.iter().all(|&s| s), "a permutation of the rows");
        let step = |at: &dyn Fn(usize) -> Vec3| (1..n).map(|i| at(i).distance(at(i - 1))).sum::<f32>() / (n - 1) as f32;
        let (spatial, listed, in_mesh) = (step(&|i| p[order[i] as usize]), step(&|i| p[i]), step(&|i| mesh.positions()[i]));
        assert!(spatial < in_mesh && spatial * 10.0 < listed, "mean step {spatial} in the spatial order, {in_mesh} in the mesh's, {listed} shuffled");
        // A range is ordered within itself
        let part = spatial_order(&p[100..200]);
        assert!(part.len() == 100 && part.iter().all(|&r| r < 100));
    }

    #[test]
    fn the_table_is_the_same_in_tiles_of_any_size_and_paths_followed_together() {
        // Vertex by vertex (what a small mesh takes), in the big meshes' tiles, and in tiles
        // that do not divide a chunk, on a shard that starts and ends inside chunks
        let mesh = mirrorbake_assets::builtin::teapot::teapot_with_segments(6);
        let params = BakeParams::paper();
        let options = BakeOptions { threads: Some(2), ..Default::default() };
        let bake_in = |tile, together| bake_range(&mesh, &params, 37..1_101, &options, false, Some(Walks { tile, together })).unwrap().0.to_bytes();
        let one = bake_in(1, false);
        for together in [false, true] {
            assert_eq!(bake_in(TILE, together), one, "tiles of {TILE}, together: {together}");
            assert_eq!(bake_in(5, together), one, "tiles of 5, together: {together}");
            assert_eq!(bake_in(1_000, together), one, "tiles of 1000, together: {together}");
        }
        assert_eq!(bake_in(1, true), one, "vertex by vertex, paths together");
    }

    #[test]
    fn only_a_tree_past_the_caches_is_baked_in_tiles_and_paths_together() {
        let tiny = Bvh::build(&mirrorbake_assets::builtin::teapot::teapot_with_segments(6));
        assert!(tiny.walk_bytes() < LANES_TREE_BYTES && walks_for(&tiny) == Walks { tile: 1, together: false }, "teapot:6's tree: {} bytes", tiny.walk_bytes());
        let small = Bvh::build(&mirrorbake_assets::builtin::teapot::teapot_with_segments(20));
        assert!(small.walk_bytes() < TILE_TREE_BYTES && walks_for(&small) == Walks { tile: 1, together: true }, "the teapot's tree: {} bytes", small.walk_bytes());
        let big = Bvh::build(&mirrorbake_assets::builtin::teapot::teapot_with_segments(64));
        assert!(big.walk_bytes() > TILE_TREE_BYTES && walks_for(&big) == Walks { tile: TILE, together: true }, "teapot:64's tree: {} bytes", big.walk_bytes());
    }

    #[test]
    fn every_stretch_of_the_bake_order_is_spread_over_a_threads_part_of_the_mesh() {
        // 1 M vertices at 64 a chunk, on 1 to 5 threads (1, 2, 4, 4, 8 parts): the order takes
        // the parts (equal cuts of the mesh) one after another; the first 1/8 of a part's
        // order, and the first 1/8 of its second half (where another thread would start),
        // reach every quarter of the part; a group's chunks come one after another
        let n = 15_665;
        assert_eq!((1..=5).map(|t| order_parts(t, n)).collect::<Vec<_>>(), [1, 2, 4, 4, 8]);
        assert_eq!(order_parts(8, 3), 3, "no more parts than chunks");
        for threads in 1..=5 {
            let parts = order_parts(threads, n);
            let o = order(n, threads);
            let mut at = 0;
            for part in 0..parts {
                let (lo, hi) = ((part * n).div_ceil(parts), ((part + 1) * n).div_ceil(parts));
                let len = hi - lo;
                let own = &o[at..at + len];
                assert!(own.iter().all(|&c| (lo..hi).contains(&c)), "{threads} threads: part {part} is chunks {lo}..{hi}");
                for start in [0, len / 2] {
                    let first = &own[start..start + len / 8];
                    for quarter in 0..4 {
                        assert!(first.iter().any(|&c| (c - lo) * 4 / len == quarter), "{threads} threads, part {part}: quarter {quarter} is not in the stretch from {start}");
                    }
                }
                at += len;
            }
            let runs = o.windows(2).filter(|w| w[1] == w[0] + 1).count();
            assert!(runs >= n - n.div_ceil(ORDER_GROUP) - parts, "groups of {ORDER_GROUP} chunks stay together: {runs} consecutive pairs");
        }
    }
}
