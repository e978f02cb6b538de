//! The fuzz run the normal suite always makes (issue 13: "a minute or two in all, so that a
//! regression of a fixed crash fails CI"), on stable Rust and without instrumentation: for every
//! reader target of `fuzz/fuzz_targets/` (the same reader calls and invariants,
//! `fuzz/fuzz_targets/common.rs`, under the same small limits), a fixed-seed PRNG mutates a seed
//! corpus and feeds each mutant to the reader. The corpus is what the writers produce here
//! (tables in every encoding and both versions, exported GLBs, PNG and EXR images), small
//! hand-made meshes and scene files, the start of `../shared/assets`' meshes where that folder
//! exists, and every file in `fuzz/regressions/<target>/`. The mutations are the ones that
//! broke readers before: bit flips, bytes set to 0, 0xff or 0x80, little-endian words set to
//! lying sizes, truncation, deletion, duplication, splicing two seeds, numbers in text replaced
//! by huge, negative or non-finite ones, and huge counts written into PLY, OBJ and STL headers;
//! the `_crc` targets reseal every mutant so that it reaches the decoding behind the checksums.
//!
//! A mutant fails the test when its reader panics or breaks an invariant (caught, the rest
//! still run), takes longer than [`SLOW_S`], or asks for one allocation of more than
//! [`ALLOC_LIMIT`] (the `-malloc_limit_mb=64` of the libFuzzer runs, seen by a counting global
//! allocator). A reader that hangs past [`HANG_S`] aborts the run, naming the mutant. Each
//! failing mutant is written to `$CARGO_TARGET_TMPDIR/fuzz-smoke/` and printed with the
//! mutations that made it; fix the reader and copy the file into `fuzz/regressions/<target>/`.
//! Everything is deterministic: the same build gives the same mutants.
//!
//! `MIRRORBAKE_FUZZ_SMOKE_MUTANTS` changes the number of mutants per target (default
//! [`MUTANTS`]); the long, coverage-guided runs are `bash fuzz/run.sh SECONDS`
//! (docs/hostile-input.md, "Fuzzing").

#[path = "../../../fuzz/fuzz_targets/common.rs"]
mod common;

use mirrorbake_core::dirs::{ExitQuantizer, SampleLayout};
use mirrorbake_core::image::RgbImage;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Encoding, Table, TableHeader, FORMAT_VERSION, TRAPPED};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, Once, OnceLock};
use std::time::{Duration, Instant};

/// Mutants per target by default.
const MUTANTS: usize = 150_000;
/// One input taking longer than this (debug build) is a failure.
const SLOW_S: f64 = 5.0;
/// One input running longer than this aborts the whole run (a hang cannot be caught).
const HANG_S: u64 = 60;
/// The largest single allocation a reader may ask for under the fuzz limits.
const ALLOC_LIMIT: usize = 64 << 20;
/// Bytes live in the whole test process (every target's thread) past which the watchdog stops
/// the run, naming the input (libFuzzer's `-rss_limit_mb=512`, with room for parallel tests).
const LIVE_LIMIT: usize = 2 << 30;
/// Past this the allocator refuses outright.
const HARD_LIVE_LIMIT: usize = 6 << 30;

// A global allocator that notes the largest single request on each thread and the bytes live
// in the whole process; past HARD_LIVE_LIMIT it refuses (the process aborts with "memory
// allocation of N bytes failed" instead of meeting the OOM killer).
struct CountingAlloc;
thread_local!(static LARGEST: Cell<usize> = const { Cell::new(0) });
static LIVE: AtomicUsize = AtomicUsize::new(0);
fn note(size: usize) -> bool {
    let _ = LARGEST.try_with(|c| c.set(c.get().max(size)));
    LIVE.fetch_add(size, Ordering::Relaxed) + size <= HARD_LIVE_LIMIT || {
        LIVE.fetch_sub(size, Ordering::Relaxed);
        false
    }
}
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !note(layout.size()) {
            return std::ptr::null_mut();
        }
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !note(layout.size()) {
            return std::ptr::null_mut();
        }
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if !note(new_size) {
            return std::ptr::null_mut();
        }
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        System.dealloc(ptr, layout)
    }
}
#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// SplitMix64: small, fixed, good enough to pick mutations.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// A seed: a name and its bytes.
type Seed = (String, Vec<u8>);

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A deterministic table for `mesh`: mostly k = 1, some k = 2..=K, some trapped.
fn synthetic_table(mesh: &Mesh, params: BakeParams) -> Table {
    let (v, s) = (mesh.vertex_count(), params.layout.count());
    let mut rng = Rng(7);
    let mut k = vec![1u8; v * s];
    let mut exit = vec![0u16; v * s];
    for i in 0..v * s {
        k[i] = match rng.below(100) {
            0..=69 => 1,
            70..=89 => (2 + rng.below(params.max_bounces as usize - 1)) as u8,
            _ => TRAPPED,
        };
        if k[i] >= 2 {
            exit[i] = rng.below(params.quantizer.count() as usize) as u16;
        }
    }
    let header = TableHeader {
        version: FORMAT_VERSION,
        encoding: Encoding::COMPACT.to_bits(),
        mesh_fingerprint: mesh.fingerprint(),
        vertex_count: v as u32,
        triangle_count: mesh.triangle_count() as u32,
        params,
        rays_traced: 12_345,
    };
    Table { header, k, exit, masks: None }
}

/// `synthetic_table` with direction masks (hybrid's, per triangle side): empty, full and a few
/// patterns, pooled as the bake pools them.
fn with_masks(mesh: &Mesh, mut table: Table) -> Table {
    let masks: Vec<[u32; mirrorbake_core::visibility::WORDS]> =
        (0..2 * mesh.triangle_count()).map(|i| std::array::from_fn(|w| [0, u32::MAX, 0x0f0f_0f0f << (w % 4), 1 << w][i % 4])).collect();
    table.masks = Some(mirrorbake_core::visibility::DirectionMasks::from_masks(&masks));
    table
}

fn small_params() -> BakeParams {
    BakeParams { layout: SampleLayout::LatLong { azimuths: 4, rings: 4 }, max_bounces: 4, quantizer: ExitQuantizer { azimuths: 16, rings: 7 }, offset_scale: 1e-4 }
}

/// A small mesh of the built-ins (the corner reflector).
fn corner() -> Mesh {
    mirrorbake_assets::load_mesh("corner").expect("the built-in corner")
}

/// Seeds every target starts from.
fn seeds(target: &str) -> Vec<Seed> {
    let mut v: Vec<Seed> = Vec::new();
    let mut add = |name: &str, bytes: Vec<u8>| v.push((name.to_string(), bytes));
    match target {
        "mesh_obj" => {
            add("small.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 1 0 0\nf 1/1/1 2/2/2 3/3/3\nf 1//4 3//4 4//4\nf 1 2 4 3\no second\nv 2 2 2\nv 3 2 2\nv 2 3 2\nf -3 -2 -1\n".to_vec());
            if let Ok(bunny) = std::fs::read(root().join("../shared/assets/mesh/bunny.obj")) {
                let head = &bunny[..bunny.len().min(8192)];
                let end = head.iter().rposition(|&b| b == b'\n').unwrap_or(0);
                add("bunny-head.obj", head[..end + 1].to_vec());
            }
        }
        "mesh_ply" => {
            add("ascii.ply", b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n1 1 0 0 0 1\n3 0 1 2\n4 0 1 3 2\n".to_vec());
            let header = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
            let pos: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.].iter().flat_map(|x| x.to_le_bytes()).collect();
            let mut le = header.clone();
            le.extend(&pos);
            le.push(3);
            le.extend([0u32, 1, 2].iter().flat_map(|x| x.to_le_bytes()));
            add("binary_le.ply", le);
            let mut be = String::from_utf8(header).unwrap().replace("binary_little_endian", "binary_big_endian").replace("uint", "int").into_bytes();
            be.extend([0f32, 0., 0., 1., 0., 0., 0., 1., 0.].iter().flat_map(|x| x.to_be_bytes()));
            be.push(3);
            be.extend([0i32, 1, 2].iter().flat_map(|x| x.to_be_bytes()));
            add("binary_be.ply", be);
        }
        "mesh_stl" => {
            let tri = |n: [f32; 3], a: [f32; 3], b: [f32; 3], c: [f32; 3]| -> Vec<u8> {
                let mut t: Vec<u8> = [n, a, b, c].iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
                t.extend([0, 0]);
                t
            };
            let mut bin = vec![0u8; 80];
            bin.extend(2u32.to_le_bytes());
            bin.extend(tri([0., 0., 1.], [0., 0., 0.], [1., 0., 0.], [0., 1., 0.]));
            bin.extend(tri([0., 0., -1.], [0., 0., 0.], [0., 1., 0.], [1., 0., 0.]));
            add("binary.stl", bin);
            add("ascii.stl", b"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n".to_vec());
        }
        "mesh_gltf" => {
            add("triangle.gltf", br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":44,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIAAAA="}],"bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#.to_vec());
            let mesh = corner();
            add("corner-export.glb", mirrorbake_assets::baked_glb::write_baked_glb(&mesh, &synthetic_table(&mesh, small_params()), "corner").unwrap());
        }
        "baked_glb" | "baked_glb_crc" => {
            let mesh = corner();
            let table = synthetic_table(&mesh, small_params());
            add("corner.glb", mirrorbake_assets::baked_glb::write_baked_glb(&mesh, &table, "corner").unwrap());
            add("corner-flags.glb", mirrorbake_assets::baked_glb::write_baked_glb(&mesh, &table.to_flag_only(), "corner").unwrap());
            add("corner-masks.glb", mirrorbake_assets::baked_glb::write_baked_glb(&mesh, &with_masks(&mesh, table.to_flag_only()), "corner").unwrap());
        }
        "table" | "table_crc" => {
            let table = synthetic_table(&corner(), small_params());
            for enc in ["paper", "compact", "flags", "sparse+oct16+zstd", "sparse+latlong16+raw+full", "dense+oct16+zstd+full"] {
                add(&format!("corner-{enc}.mbt"), table.encode(Encoding::parse(enc).unwrap()));
            }
            add("corner-v1.mbt", table.to_bytes_v1());
            add("corner-compact-masks.mbt", with_masks(&corner(), table.clone()).encode(Encoding::parse("compact").unwrap()));
        }
        "env_image" => {
            let dir = tempfile::tempdir().unwrap();
            let mut img = RgbImage::new(8, 4);
            for (i, p) in img.pixels.iter_mut().enumerate() {
                *p = mirrorbake_core::glam::Vec3::new((i % 8) as f32 * 0.25, (i / 8) as f32 * 0.5, 2.0);
            }
            for ext in ["png", "exr"] {
                let p = dir.path().join(format!("render.{ext}"));
                mirrorbake_assets::write_image(&p, &img, 0.0).unwrap();
                add(&format!("render.{ext}"), std::fs::read(&p).unwrap());
            }
            let mut hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n".to_vec();
            hdr.extend([128u8, 64, 32, 129].repeat(32));
            add("flat.hdr", hdr);
        }
        "scene_file" => {
            add("flat.json", br#"{"mesh": "corner", "env": "studio", "table": "corner.mbt", "mode": "table-pixel", "origin": [5.0, 4.0, 6.0], "target": [1.0, 1.0, 1.0], "up": [0.0, 1.0, 0.0], "fov": 40.0, "width": 40, "height": 30, "spp": 2, "max_bounces": 8, "exposure": 0.5, "env_rotate": 30.0}"#.to_vec());
            add("camera.json", br#"{"name": "corner_k8", "mesh": "corner", "camera": {"origin": [5, 4, 6], "target": [1, 1, 1], "up": [0, 1, 0], "vfov": 40}, "max_reflections": 8, "width": 40, "height": 30, "spp": 2, "image": "a.exr", "mask": "m.exr", "preview": "p.png"}"#.to_vec());
            add("flat.toml", b"mesh = \"teapot\"\nenv = \"city\"\nmode = \"hybrid\"\norigin = [2.6, 1.6, 4.2]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov = 35\nwidth = 64\nheight = 32\nspp = 1\nmax_bounces = 3\nexposure = -1.5\nenv_rotate = 90\n".to_vec());
            add("camera.toml", b"mesh = \"sphere\"\nmax_reflections = 2\n\n[camera]\norigin = [0, 0, 4]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov = 30.5\n".to_vec());
        }
        other => panic!("no seeds for {other}"),
    }
    // The regression files (small ones: mutants of a 600 KB file are slow and add nothing)
    let dir = root().join("fuzz/regressions").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).flatten().map(|e| e.path()).collect();
    files.sort();
    for f in files {
        let bytes = std::fs::read(&f).unwrap();
        if bytes.len() <= 65536 {
            v.push((format!("regressions/{}", f.file_name().unwrap().to_string_lossy()), bytes));
        }
    }
    v
}

/// Little-endian values that lie about a size or a count.
const LIES: [u64; 12] = [0, 1, 2, 0x7f, 0xff, 0xffff, 0x7fff_ffff, 0x8000_0000, 0xffff_fffe, 0xffff_ffff, 1 << 40, u64::MAX];
/// Numbers a text format may be handed instead of a sane one.
const NUMBERS: [&str; 14] = ["0", "-1", "-0", "1.5", "2147483648", "4294967295", "4294967296", "18446744073709551615", "99999999999999999999999", "1e38", "-1e39", "nan", "inf", "1e-45"];

/// One mutation of `data` (picked by `rng`, `others` for splicing); what it did, for the report.
fn mutate_once(rng: &mut Rng, data: &mut Vec<u8>, others: &[Seed]) -> String {
    let len = data.len();
    match rng.below(10) {
        0 if len > 0 => {
            let n = 1 + rng.below(8);
            for _ in 0..n {
                let i = rng.below(len);
                data[i] ^= 1 << rng.below(8);
            }
            format!("flip {n} bits")
        }
        1 if len > 0 => {
            let i = rng.below(len);
            let random = rng.next() as u8;
            let b = *rng.pick(&[0u8, 0xff, 0x80, 0x7f, random]);
            data[i] = b;
            format!("byte {i} = {b:#x}")
        }
        2 if len >= 4 => {
            let lie = *rng.pick(&LIES);
            let width = if len >= 8 && rng.below(3) == 0 { 8 } else { 4 };
            let mut i = rng.below(len - width + 1);
            if rng.below(2) == 0 {
                i &= !3; // aligned, where binary formats keep their counts
            }
            data[i..i + width].copy_from_slice(&lie.to_le_bytes()[..width]);
            let written = if width == 4 { lie & 0xffff_ffff } else { lie };
            format!("u{} at {i} = {written:#x}", 8 * width)
        }
        3 => {
            let n = rng.below(len + 1);
            data.truncate(n);
            format!("truncate to {n}")
        }
        4 if len > 0 => {
            let a = rng.below(len);
            let b = (a + 1 + rng.below(64)).min(len);
            data.drain(a..b);
            format!("delete {a}..{b}")
        }
        5 if len > 0 => {
            let a = rng.below(len);
            let b = (a + 1 + rng.below(256)).min(len);
            let chunk = data[a..b].to_vec();
            let at = rng.below(len + 1);
            let times = 1 + rng.below(4);
            for _ in 0..times {
                data.splice(at..at, chunk.iter().copied());
            }
            format!("insert {a}..{b} × {times} at {at}")
        }
        6 if !others.is_empty() => {
            let (name, other) = rng.pick(others);
            let cut = rng.below(len + 1);
            let from = rng.below(other.len() + 1);
            data.truncate(cut);
            data.extend_from_slice(&other[from..]);
            format!("splice at {cut} with {name} from {from}")
        }
        7 => replace_number(rng, data),
        8 => lie_in_header(rng, data),
        _ => {
            let at = rng.below(len + 1);
            let n = 1 + rng.below(16);
            let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            data.splice(at..at, bytes);
            format!("insert {n} random bytes at {at}")
        }
    }
}

/// A decimal number in the text replaced by one of [`NUMBERS`].
fn replace_number(rng: &mut Rng, data: &mut Vec<u8>) -> String {
    let starts: Vec<usize> = (0..data.len()).filter(|&i| data[i].is_ascii_digit() && (i == 0 || !data[i - 1].is_ascii_digit())).collect();
    if starts.is_empty() {
        return "no number to replace".into();
    }
    let a = *rng.pick(&starts);
    let mut b = a;
    while b < data.len() && (data[b].is_ascii_digit() || data[b] == b'.') {
        b += 1;
    }
    let with = *rng.pick(&NUMBERS);
    data.splice(a..b, with.bytes());
    format!("number at {a} = {with}")
}

/// A huge count where a mesh header keeps one: PLY `element` lines, OBJ face indices, the
/// binary STL triangle count; elsewhere a lying word at the start.
fn lie_in_header(rng: &mut Rng, data: &mut Vec<u8>) -> String {
    let huge = *rng.pick(&["4294967295", "4294967296", "1099511627776", "2147483647", "99999999999"]);
    if data.starts_with(b"ply") {
        let text = String::from_utf8_lossy(data).into_owned();
        if let Some(at) = text.find("element ") {
            if let Some(line_end) = text[at..].find('\n') {
                let line = &text[at..at + line_end];
                if let Some(sp) = line.rfind(' ') {
                    let new = format!("{}{} {huge}{}", &text[..at], &line[..sp], &text[at + line_end..]);
                    *data = new.into_bytes();
                    return format!("PLY {} = {huge}", &line[..sp]);
                }
            }
        }
    }
    if data.len() >= 84 && !data.starts_with(b"solid") && !data.starts_with(b"glTF") && !data.starts_with(b"MIRRBAKE") && data[..80].iter().all(|&b| b == 0) {
        let n = *rng.pick(&[0xffff_ffffu32, 0x0fff_ffff, 1 << 31]);
        data[80..84].copy_from_slice(&n.to_le_bytes());
        return format!("STL count = {n:#x}");
    }
    if data.windows(2).any(|w| w == b"v ") {
        let line = rng.pick(&[format!("f 1 2 {huge}"), format!("f -{huge} 1 2"), format!("f 1/{huge}/1 2/1/1 3/1/1"), format!("f 1//{huge} 2//1 3//1"), "f 0 1 2".to_string()]).clone();
        data.extend_from_slice(format!("\n{line}\n").as_bytes());
        return format!("OBJ {line}");
    }
    let i = rng.below(data.len().min(128).saturating_sub(3).max(1)) & !3;
    if data.len() >= i + 4 {
        data[i..i + 4].copy_from_slice(&0xffff_fff0u32.to_le_bytes());
    }
    format!("u32 at {i} = 0xfffffff0")
}

/// The mutant `i` of a target: a seed with 1..=3 mutations, deterministic in `i`.
fn mutant(target: &str, i: usize, seeds: &[Seed]) -> (Vec<u8>, String) {
    let mut rng = Rng((i as u64) << 8 ^ target.bytes().fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64)));
    let (name, seed) = rng.pick(seeds);
    let mut data = seed.clone();
    let mut what = vec![format!("seed {name}")];
    for _ in 0..1 + rng.below(3) {
        what.push(mutate_once(&mut rng, &mut data, seeds));
    }
    (data, what.join(", "))
}

/// What each target's test is doing now, for the hang watchdog.
type Running = BTreeMap<String, (usize, String, Vec<u8>, Instant)>;
fn running() -> &'static Mutex<Running> {
    static RUNNING: OnceLock<Mutex<Running>> = OnceLock::new();
    RUNNING.get_or_init(Default::default)
}

fn start_watchdog() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        std::thread::spawn(|| loop {
            std::thread::sleep(Duration::from_millis(20));
            let live = LIVE.load(Ordering::Relaxed);
            let running = running().lock().unwrap_or_else(|e| e.into_inner());
            let hung = running.values().any(|r| r.3.elapsed() > Duration::from_secs(HANG_S));
            if !hung && live <= LIVE_LIMIT {
                continue;
            }
            for (target, (i, what, data, since)) in running.iter() {
                let problem = if since.elapsed() > Duration::from_secs(HANG_S) {
                    format!("has run for more than {HANG_S} s: a hang")
                } else if live > LIVE_LIMIT {
                    format!("was running when the process held {} MiB, past {} MiB", live >> 20, LIVE_LIMIT >> 20)
                } else {
                    "was running too".to_string()
                };
                let file = failure_dir().join(format!("{target}-{i}.bin"));
                let _ = std::fs::create_dir_all(failure_dir()).and_then(|_| std::fs::write(&file, data));
                eprintln!("fuzz smoke: {target} input {i} ({what}) {problem}\n    input: {}", file.display());
            }
            eprintln!("fuzz smoke: aborting the run");
            std::process::abort();
        });
    });
}

/// Where failing inputs are written.
fn failure_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-smoke")
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_else(|| "(not a string)".into())
}

/// Runs the target's seeds and mutants; fails listing every mutant that broke it.
fn smoke(target: &str) {
    common::init();
    start_watchdog();
    let reader = common::TARGETS.iter().find(|(name, _)| *name == target).unwrap_or_else(|| panic!("no target {target}")).1;
    let seeds = seeds(target);
    let mutants = std::env::var("MIRRORBAKE_FUZZ_SMOKE_MUTANTS").ok().and_then(|s| s.parse().ok()).unwrap_or(MUTANTS);
    let out = failure_dir();
    let start = Instant::now();
    let (mut failures, mut accepted, mut slowest) = (Vec::new(), 0usize, (0.0f64, String::new()));
    let inputs = seeds.iter().map(|(name, data)| (data.clone(), format!("seed {name} as is"))).chain((0..mutants).map(|i| mutant(target, i, &seeds)));
    for (i, (data, what)) in inputs.enumerate() {
        running().lock().unwrap().insert(target.to_string(), (i, what.clone(), data.clone(), Instant::now()));
        LARGEST.with(|c| c.set(0));
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| reader(&data));
        let secs = t.elapsed().as_secs_f64();
        let largest = LARGEST.with(|c| c.get());
        let problem = match &r {
            Err(p) => Some(format!("panicked: {}", panic_message(p.as_ref()))),
            Ok(_) if secs > SLOW_S => Some(format!("took {secs:.1} s (limit {SLOW_S} s)")),
            Ok(_) if largest > ALLOC_LIMIT => Some(format!("allocated {largest} bytes at once (limit {ALLOC_LIMIT})")),
            Ok(_) => None,
        };
        accepted += matches!(r, Ok(Ok(_))) as usize;
        if secs > slowest.0 {
            slowest = (secs, what.clone());
        }
        if let Some(problem) = problem {
            std::fs::create_dir_all(&out).unwrap();
            let file = out.join(format!("{target}-{i}.bin"));
            std::fs::write(&file, &data).unwrap();
            failures.push(format!("  input {i} ({what}): {problem}\n    input: {}", file.display()));
        }
    }
    running().lock().unwrap().remove(target);
    eprintln!(
        "fuzz smoke {target}: {} seeds + {mutants} mutants in {:.1} s, {accepted} read, slowest {:.3} s ({})",
        seeds.len(),
        start.elapsed().as_secs_f64(),
        slowest.0,
        slowest.1
    );
    assert!(
        failures.is_empty(),
        "{target}: {} of {} inputs broke the reader (fix it, then copy the input into fuzz/regressions/{target}/):\n{}",
        failures.len(),
        seeds.len() + mutants,
        failures.join("\n")
    );
}

#[test]
fn mesh_obj() {
    smoke("mesh_obj");
}

#[test]
fn mesh_ply() {
    smoke("mesh_ply");
}

#[test]
fn mesh_stl() {
    smoke("mesh_stl");
}

#[test]
fn mesh_gltf() {
    smoke("mesh_gltf");
}

#[test]
fn baked_glb() {
    smoke("baked_glb");
}

#[test]
fn baked_glb_crc() {
    smoke("baked_glb_crc");
}

#[test]
fn table() {
    smoke("table");
}

#[test]
fn table_crc() {
    smoke("table_crc");
}

#[test]
fn env_image() {
    smoke("env_image");
}

#[test]
fn scene_file() {
    smoke("scene_file");
}

/// The mutants are what the seeds and the PRNG make, nothing else: two runs give the same bytes.
#[test]
fn mutants_are_deterministic() {
    let seeds = seeds("table");
    for i in [0, 1, 17, 999] {
        assert_eq!(mutant("table", i, &seeds), mutant("table", i, &seeds));
    }
    assert_ne!(mutant("table", 1, &seeds).0, mutant("table", 2, &seeds).0);
}

/// The `_crc` targets reach past the checksums: a resealed mutant of a valid file fails (when it
/// fails) at a field, a section or a sample, not at the checksum.
#[test]
fn resealed_mutants_get_past_the_checksum() {
    common::init();
    let tables = seeds("table_crc");
    let (mut checksum, mut total) = (0, 0);
    for i in 0..300 {
        let (data, _) = mutant("table_crc", i, &tables);
        if let Err(e) = common::table_crc(&data) {
            total += 1;
            checksum += e.contains("checksum") as usize;
        }
    }
    assert!(total > 100 && checksum == 0, "{checksum} of {total} resealed tables still fail their checksum");
    let glbs = seeds("baked_glb_crc");
    let (mut checksum, mut total) = (0, 0);
    for i in 0..300 {
        let (data, _) = mutant("baked_glb_crc", i, &glbs);
        if let Err(e) = common::baked_glb_crc(&data) {
            total += 1;
            checksum += (e.contains("dataCrc32") || e.contains("another mesh")) as usize;
        }
    }
    assert!(total > 100 && checksum * 10 < total, "{checksum} of {total} resealed GLBs still fail their checksum or fingerprint");
}
