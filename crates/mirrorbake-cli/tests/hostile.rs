//! Headers that lie (issue 13; `docs/hostile-input.md`, "Bounded memory"): a PLY saying 2^40
//! vertices in 200 bytes, an STL saying 2^32 − 1 triangles, a glTF accessor of 10^9 vertices, a
//! GLB chunk of 4 GiB, an EXR of 10^6 × 10^6 pixels, an HDR and a PNG as large, a table header
//! claiming 10^9 samples with a valid checksum. Each runs through the `mirrorbake` binary in a
//! child process: it must fail with a clear message naming the file, no panic, no abort, and a
//! peak resident set (getrusage's ru_maxrss from wait4) under 64 MiB. Plus dense inputs just
//! under 1 MiB that hold what they claim (PLY, OBJ, STL), under the same bound.

#![cfg(target_os = "linux")]

use std::path::Path;
use std::process::Command;

const PEAK_LIMIT_MIB: f64 = 64.0;

/// Runs the binary with `args` in `dir`; (exit status, peak RSS in MiB, stderr). The child is
/// reaped by `wait4` (for its rusage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn run_measured(dir: &Path, args: &[&str]) -> (Option<i32>, f64, String) {
    let err_path = dir.join("stderr.txt");
    let child = Command::new(env!("CARGO_BIN_EXE_mirrorbake"))
        .current_dir(dir)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("the mirrorbake binary runs");
    let mut status = 0;
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4 failed");
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    (code, usage.ru_maxrss as f64 / 1024.0, std::fs::read_to_string(&err_path).unwrap())
}

fn le32(v: u32) -> [u8; 4] {
    v.to_le_bytes()
}

fn ply_header(format: &str, vertices: u64, faces: u64) -> Vec<u8> {
    format!("ply\nformat {format} 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\nelement face {faces}\nproperty list uint int vertex_indices\nend_header\n").into_bytes()
}

fn exr(width: i32, height: i32, compression: u8) -> Vec<u8> {
    fn attr(out: &mut Vec<u8>, name: &str, kind: &str, data: &[u8]) {
        out.extend_from_slice(name.as_bytes());
        out.push(0);
        out.extend_from_slice(kind.as_bytes());
        out.push(0);
        out.extend_from_slice(&(data.len() as i32).to_le_bytes());
        out.extend_from_slice(data);
    }
    let mut channels = Vec::new();
    for c in ["B", "G", "R"] {
        channels.extend_from_slice(c.as_bytes());
        channels.push(0);
        channels.extend_from_slice(&2i32.to_le_bytes()); // FLOAT
        channels.extend_from_slice(&[0, 0, 0, 0]);
        channels.extend_from_slice(&1i32.to_le_bytes());
        channels.extend_from_slice(&1i32.to_le_bytes());
    }
    channels.push(0);
    let window: Vec<u8> = [0, 0, width - 1, height - 1].iter().flat_map(|v: &i32| v.to_le_bytes()).collect();
    let mut out = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    attr(&mut out, "channels", "chlist", &channels);
    attr(&mut out, "compression", "compression", &[compression]);
    attr(&mut out, "dataWindow", "box2i", &window);
    attr(&mut out, "displayWindow", "box2i", &window);
    attr(&mut out, "lineOrder", "lineOrder", &[0]);
    attr(&mut out, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    attr(&mut out, "screenWindowCenter", "v2f", &[0; 8]);
    attr(&mut out, "screenWindowWidth", "float", &1f32.to_le_bytes());
    out.push(0);
    out
}

fn png(width: u32, height: u32) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    }
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    chunk(&mut out, b"IHDR", &ihdr);
    // A stored (uncompressed) zlib stream of 100 zero bytes
    let mut idat = vec![0x78, 0x01, 1, 100, 0, !100u8, 0xff];
    idat.extend_from_slice(&[0; 100]);
    idat.extend_from_slice(&adler32(&[0; 100]).to_be_bytes());
    chunk(&mut out, b"IDAT", &idat);
    chunk(&mut out, b"IEND", &[]);
    out
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

fn adler32(bytes: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for &x in bytes {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    (b << 16) | a
}

/// A version-1 table header for `vertices` × 257 samples with a valid checksum and a
/// `payload_len` that may lie.
fn table_v1(vertices: u32, payload_len: u64) -> Vec<u8> {
    let mut h = b"MIRRBAKE".to_vec();
    h.extend_from_slice(&le32(1));
    h.extend_from_slice(&le32(0));
    h.extend_from_slice(&0u64.to_le_bytes());
    for v in [vertices, 1, 0, 16, 16, 257, 8, 256, 127] {
        h.extend_from_slice(&le32(v));
    }
    h.extend_from_slice(&1e-3f32.to_le_bytes());
    h.extend_from_slice(&payload_len.to_le_bytes());
    h.extend_from_slice(&0u64.to_le_bytes());
    h.resize(96, 0);
    let crc = crc32(&h);
    h.extend_from_slice(&crc.to_le_bytes());
    h
}

fn glb(json: &str, bin: &[u8], chunk_len_lie: Option<u32>) -> Vec<u8> {
    let mut js = json.as_bytes().to_vec();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&le32(2));
    out.extend_from_slice(&le32(chunk_len_lie.unwrap_or(total as u32)));
    out.extend_from_slice(&le32(chunk_len_lie.unwrap_or(js.len() as u32)));
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&le32(bin.len() as u32));
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// (file name, bytes, what must appear in stderr) for every lying header.
fn corpus() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let mut ply_bin = ply_header("binary_little_endian", 1 << 40, u32::MAX as u64);
    ply_bin.extend_from_slice(&[0; 12]);
    let mut ply_list = ply_header("binary_little_endian", 3, 1);
    ply_list.extend_from_slice(&[0; 36]);
    ply_list.extend_from_slice(&le32(0xffff_fff0));
    let mut ply_ascii = ply_header("ascii", 1 << 40, 1);
    ply_ascii.extend_from_slice(b"0 0 0\n");
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&le32(u32::MAX));
    stl.extend_from_slice(&[0; 100]);
    let gltf_json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":1000000000000}],"bufferViews":[{"buffer":0,"byteLength":1000000000000}],"accessors":[{"bufferView":0,"componentType":5126,"count":1000000000,"type":"VEC3","min":[0,0,0],"max":[1,1,1]}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]}"#;
    let mut hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1000000 +X 1000000\n".to_vec();
    hdr.extend_from_slice(&[0; 64]);
    let mut hdr_mid = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 5000 +X 10000\n".to_vec();
    hdr_mid.extend_from_slice(&[0; 64]);
    vec![
        ("ply-ascii-2e40-vertices.ply", ply_ascii, "expected 1099511627776"),
        ("ply-binary-2e40-vertices.ply", ply_bin, "not a valid PLY file"),
        ("ply-list-of-4e9.ply", ply_list, "not a valid PLY file"),
        ("stl-4e9-triangles.stl", stl, "not a valid STL file"),
        ("obj-index-4e9.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4000000000\n".to_vec(), "4000000000"),
        ("gltf-accessor-1e9.glb", glb(gltf_json, &[0; 16], None), "1000000000000 bytes"),
        ("glb-chunk-4gib.glb", glb(gltf_json, &[0; 16], Some(0xffff_fff0)), "not a valid glTF file"),
        ("table-1e9-samples.mbt", table_v1(3_891_050, 0), "--max-table-samples"),
        ("table-payload-3gb.mbt", table_v1(100_000, 3 * 100_000 * 257), "truncated"),
        ("exr-1e6-square.exr", exr(1_000_000, 1_000_000, 0), "--max-image-pixels"),
        ("exr-16k-zip-no-data.exr", exr(16384, 8192, 3), "truncated EXR"),
        ("exr-2e31-lines.exr", exr(1, i32::MAX, 0), "not a readable RGB EXR file"),
        ("hdr-1e6-square.hdr", hdr, "--max-image-pixels"),
        ("hdr-10000x5000-no-data.hdr", hdr_mid, "not a valid Radiance HDR file"),
        ("png-1e6-square.png", png(1_000_000, 1_000_000), "--max-image-pixels"),
        ("png-16k-no-data.png", png(16384, 8192), "not a valid PNG/JPEG image"),
    ]
}

/// How the binary reads a file of this extension.
fn args_for(name: &str) -> Vec<&str> {
    match name.rsplit('.').next().unwrap() {
        "mbt" => vec!["info", name],
        "exr" | "hdr" | "png" => vec!["render", "corner", "--mode", "envmap", "--size", "8x8", "--env", name, "-o", "out.png"],
        _ => vec!["info", "corner.mbt", "--mesh", name],
    }
}

#[test]
fn lying_headers_are_refused_in_under_64_mib() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (code, _, err) = run_measured(d, &["bake", "corner", "-o", "corner.mbt"]);
    assert_eq!(code, Some(0), "{err}");
    let mut report = Vec::new();
    for (name, bytes, needle) in corpus() {
        assert!(bytes.len() < 1 << 20);
        std::fs::write(d.join(name), &bytes).unwrap();
        let (code, peak_mib, err) = run_measured(d, &args_for(name));
        report.push(format!("{name:32} {:>7} bytes  peak {peak_mib:5.1} MiB  {}", bytes.len(), err.lines().next().unwrap_or("")));
        assert_eq!(code, Some(1), "{name}: exit {code:?} (killed or aborted?)\n{err}");
        assert!(!err.contains("panicked") && !err.contains("memory allocation"), "{name}:\n{err}");
        assert!(err.contains(name), "{name}: the error does not name the file:\n{err}");
        assert!(err.contains(needle), "{name}: the error does not say {needle:?}:\n{err}");
        assert!(peak_mib < PEAK_LIMIT_MIB, "{name}: peak RSS {peak_mib:.1} MiB ≥ {PEAK_LIMIT_MIB} MiB\n{err}");
        assert!(!d.join("out.png").exists());
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn dense_inputs_under_1_mib_stay_under_64_mib() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (code, _, err) = run_measured(d, &["bake", "corner", "-o", "corner.mbt"]);
    assert_eq!(code, Some(0), "{err}");
    // Files that hold what they claim, each just under 1 MiB: as many vertices or triangles as fit
    let n_ascii = 170_000;
    let mut ply_ascii = ply_header("ascii", n_ascii, 0);
    ply_ascii.extend(std::iter::repeat_n(b"0 0 0\n".as_slice(), n_ascii as usize).flatten());
    let n_bin = ((1 << 20) - 200) / 12;
    let mut ply_bin = ply_header("binary_little_endian", n_bin, 0);
    ply_bin.resize(ply_bin.len() + 12 * n_bin as usize, 0);
    let mut obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n".to_vec();
    obj.extend(std::iter::repeat_n(b"f 1 2 3\n".as_slice(), (1 << 20) / 9).flatten());
    let t = ((1 << 20) - 100) / 50;
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&le32(t));
    for i in 0..t {
        let facet: [f32; 12] = [0.0, 0.0, 1.0, i as f32, 0.0, 0.0, i as f32 + 1.0, 0.0, 0.0, i as f32, 1.0, 0.0];
        stl.extend(facet.iter().flat_map(|f| f.to_le_bytes()));
        stl.extend_from_slice(&[0, 0]);
    }
    let mut report = Vec::new();
    for (name, bytes) in [("dense-ascii.ply", ply_ascii), ("dense-binary.ply", ply_bin), ("dense.obj", obj), ("dense-binary.stl", stl)] {
        assert!(bytes.len() < 1 << 20, "{name}: {} bytes", bytes.len());
        std::fs::write(d.join(name), &bytes).unwrap();
        // They parse; the table check then fails (another mesh), or the mesh has no triangles
        let (code, peak_mib, err) = run_measured(d, &args_for(name));
        report.push(format!("{name:20} {:>7} bytes  peak {peak_mib:5.1} MiB", bytes.len()));
        assert_eq!(code, Some(1), "{name}:\n{err}");
        assert!(!err.contains("panicked"), "{name}:\n{err}");
        assert!(peak_mib < PEAK_LIMIT_MIB, "{name}: peak RSS {peak_mib:.1} MiB ≥ {PEAK_LIMIT_MIB} MiB\n{err}");
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn the_limits_are_flags_and_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = run_measured(dir.path(), &["--max-mesh-vertices", "100", "bake", "teapot", "-o", "t.mbt"]);
    assert_eq!(code, Some(0), "built-ins are not files: the limit is for what is read\n{err}");
    std::fs::write(dir.path().join("tri.obj"), b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n").unwrap();
    let (code, _, err) = run_measured(dir.path(), &["bake", "tri.obj", "-o", "t.mbt", "--max-mesh-vertices", "3"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("4 vertices exceed the limit of 3 (--max-mesh-vertices"), "{err}");
    let (code, _, err) = run_measured(dir.path(), &["render", "corner", "--mode", "envmap", "--size", "8x8", "-o", "o.png", "--max-image-pixels", "1000"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("512 × 256 pixels exceed the limit of 1000 (--max-image-pixels"), "{err}");
    let (code, _, err) = run_measured(dir.path(), &["info", "t.mbt", "--max-table-samples", "1000"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("--max-table-samples"), "{err}");
    let (code, _, err) = run_measured(dir.path(), &["info", "t.mbt", "--max-table-samples", "100000000"]);
    assert_eq!(code, Some(0), "{err}");
}
