//! The `mirrorbake` binary end to end: help for every subcommand, bake → info → render round
//! trips, reproducibility (`--scene` file = flags, any thread count = the same table), and every
//! bad input: a non-zero exit, a message on stderr naming the file or the flag at fault, no
//! panic, and no output file written (an existing one left as it was).
//!
//! The built-in `corner` (75 vertices) keeps each bake to milliseconds.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mirrorbake"));
    // No colour, no progress bars: plain stderr to match against.
    c.env("NO_COLOR", "1").env_remove("CLICOLOR_FORCE");
    c
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    bin().current_dir(dir).args(args).output().expect("the mirrorbake binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[track_caller]
fn assert_ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: exit {:?}\nstdout:\n{}\nstderr:\n{}", o.status, String::from_utf8_lossy(&o.stdout), stderr(o));
}

/// A bad-input run: non-zero exit, no panic, and stderr names `needle` (case-insensitive).
#[track_caller]
fn assert_rejected(o: &Output, what: &str, needle: &str) {
    let err = stderr(o);
    assert!(!o.status.success(), "{what}: exited 0\nstderr:\n{err}");
    assert!(o.status.code().is_some(), "{what}: killed by a signal\nstderr:\n{err}");
    assert!(!err.contains("panicked"), "{what}: panicked\nstderr:\n{err}");
    assert!(!err.contains("RUST_BACKTRACE"), "{what}: panicked\nstderr:\n{err}");
    assert!(err.to_lowercase().contains(&needle.to_lowercase()), "{what}: stderr does not name {needle:?}\nstderr:\n{err}");
}

/// The files in `dir`, sorted: a failed command must leave exactly the inputs there (no output,
/// no temporary file from an interrupted atomic write).
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// Tables baked once for all tests: corner at K = 8 (the render default) and K = 4, sphere at
/// K = 8, all with the coarse layout. Kept in a directory no test writes to.
struct Fixtures {
    _dir: tempfile::TempDir,
    corner: PathBuf,
    corner_k4: PathBuf,
    sphere: PathBuf,
}

fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path();
        for (mesh, out, k) in [("corner", "corner.mbt", "8"), ("corner", "corner-k4.mbt", "4"), ("sphere", "sphere.mbt", "8")] {
            let o = run_in(p, &["bake", mesh, "--samples", "coarse", "-K", k, "-o", out]);
            assert_ok(&o, &format!("bake {mesh} -K {k}"));
        }
        Fixtures { corner: p.join("corner.mbt"), corner_k4: p.join("corner-k4.mbt"), sphere: p.join("sphere.mbt"), _dir: dir }
    })
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

// ---------------------------------------------------------------------------------------------
// Help, round trips, reproducibility

#[test]
fn every_subcommand_has_help() {
    let top = bin().arg("--help").output().unwrap();
    assert_ok(&top, "--help");
    let text = String::from_utf8_lossy(&top.stdout).into_owned();
    for sub in ["bake", "merge", "info", "render", "compare", "demo", "bench", "export"] {
        assert!(text.contains(sub), "top-level help does not list {sub}:\n{text}");
        let o = bin().args([sub, "--help"]).output().unwrap();
        assert_ok(&o, &format!("{sub} --help"));
        let help = String::from_utf8_lossy(&o.stdout);
        assert!(help.contains("Usage:") && help.contains(&format!("mirrorbake {sub}")), "{sub} --help:\n{help}");
    }
}

#[test]
fn baked_table_is_described_by_info() {
    let f = fixtures();
    let o = bin().args(["info", s(&f.corner), "--mesh", "corner"]).output().unwrap();
    assert_ok(&o, "info corner.mbt");
    let out = String::from_utf8_lossy(&o.stdout);
    // corner: 3 squares × 25 vertices, 3 × 32 triangles; coarse = 8 × 8 + 1 samples; K = 8.
    for needle in ["75 vertices", "96 triangles", "latlong:8x8", "65 per vertex", "K = 8", "corner: matches"] {
        assert!(out.contains(needle), "info does not say {needle:?}:\n{out}");
    }
    let o = bin().args(["info", s(&f.corner_k4)]).output().unwrap();
    assert_ok(&o, "info corner-k4.mbt");
    assert!(String::from_utf8_lossy(&o.stdout).contains("K = 4"));
}

#[test]
fn render_writes_a_decodable_png_in_every_mode() {
    let f = fixtures();
    let dir = tempfile::tempdir().unwrap();
    for mode in ["envmap", "table-vertex", "table-pixel", "raytrace", "hybrid"] {
        let out = dir.path().join(format!("{mode}.png"));
        let mask = dir.path().join(format!("{mode}-mask.png"));
        let o = bin()
            .args(["render", "sphere", "--table", s(&f.sphere), "--mode", mode, "--size", "32x24", "-o", s(&out), "--mask", s(&mask)])
            .output()
            .unwrap();
        assert_ok(&o, &format!("render --mode {mode}"));
        let img = mirrorbake_assets::read_image(&out).unwrap_or_else(|e| panic!("{mode}: {e}"));
        assert_eq!((img.width, img.height), (32, 24), "{mode}");
        // Auto-framed: the sphere covers the middle and the environment the corners, and a mirror
        // sphere under `city` is not black.
        let (w, h, m) = mirrorbake_assets::read_mask(&mask).unwrap();
        assert_eq!((w, h), (32, 24));
        assert_eq!(m[(12 * 32 + 16) as usize], 1.0, "{mode}: the centre pixel misses the sphere");
        assert_eq!(m[0], 0.0, "{mode}: the corner pixel hits the sphere");
        assert!(img.get(16, 12).max_element() > 0.0, "{mode}: the sphere is black");
    }
}

#[test]
fn gpu_render_matches_the_cpu_in_every_mode() {
    // `render --gpu` on the corner (three mirrors that reflect each other): the same image as the
    // CPU in every mode, mirror and gold; hybrid and raytrace report what they traced. Without an adapter the
    // command falls back to the CPU and says so (under CI=true an adapter is required).
    let f = fixtures();
    let dir = tempfile::tempdir().unwrap();
    for (metal, mode) in ["mirror", "gold"].into_iter().flat_map(|m| ["envmap", "table-vertex", "table-pixel", "raytrace", "hybrid"].map(|mode| (m, mode))) {
        let (cpu, gpu) = (dir.path().join(format!("{mode}-{metal}-cpu.exr")), dir.path().join(format!("{mode}-{metal}-gpu.exr")));
        let base = ["render", "corner", "--table", s(&f.corner), "--mode", mode, "--metal", metal, "--size", "48x40"];
        assert_ok(&bin().args(base).args(["-o", s(&cpu)]).output().unwrap(), &format!("render --mode {mode}"));
        let o = bin().args(base).args(["--gpu", "-o", s(&gpu)]).output().unwrap();
        assert_ok(&o, &format!("render --gpu --mode {mode}"));
        let err = stderr(&o);
        if err.contains("rendering on the CPU instead") {
            assert!(std::env::var("CI").map_or(true, |v| v != "true"), "CI=true but the GPU render fell back: {err}");
            eprintln!("SKIP gpu_render_matches_the_cpu_in_every_mode: {err}");
            return;
        }
        if mode == "hybrid" || mode == "raytrace" {
            assert!(err.contains("traced") && err.contains("secondary rays"), "{mode}: {err}");
        }
        let (a, b) = (mirrorbake_assets::read_image(&cpu).unwrap(), mirrorbake_assets::read_image(&gpu).unwrap());
        let worst = a.pixels.iter().zip(&b.pixels).filter(|(p, q)| (**p - **q).abs().max_element() > 0.02).count();
        // Rasterization and ray casting may part on a few silhouette pixels
        assert!(worst <= a.pixels.len() / 100, "{mode}: {worst} of {} pixels differ by > 0.02", a.pixels.len());
    }
}

#[test]
fn scene_file_and_flags_give_identical_images() {
    let f = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let scene = p.join("view.json");
    std::fs::write(
        &scene,
        format!(
            r#"{{"mesh": "corner", "table": {:?}, "mode": "table-pixel", "origin": [5.0, 4.0, 6.0], "target": [1.0, 1.0, 1.0],
               "up": [0.0, 1.0, 0.0], "fov": 40.0, "width": 40, "height": 30, "spp": 2, "max_bounces": 8, "exposure": 0.5, "env_rotate": 30.0}}"#,
            s(&f.corner)
        ),
    )
    .unwrap();
    assert_ok(&run_in(p, &["render", "--scene", "view.json", "-o", "from-file.png"]), "render --scene");
    let flags = [
        "render", "corner", "--table", s(&f.corner), "--mode", "table-pixel", "--origin", "5,4,6", "--target", "1,1,1", "--up", "0,1,0",
        "--fov", "40", "--size", "40x30", "--spp", "2", "-K", "8", "--exposure", "0.5", "--env-rotate", "30", "-o", "from-flags.png",
    ];
    assert_ok(&run_in(p, &flags), "render with flags");
    let a = std::fs::read(p.join("from-file.png")).unwrap();
    let b = std::fs::read(p.join("from-flags.png")).unwrap();
    assert!(a == b, "the --scene render and the flag render differ");
    // And the view matters: a different camera gives a different image (the comparison is live).
    let mut other = flags.to_vec();
    other[7] = "5,4.5,6";
    *other.last_mut().unwrap() = "other.png";
    assert_ok(&run_in(p, &other), "render with another origin");
    assert!(std::fs::read(p.join("other.png")).unwrap() != a, "moving the camera did not change the image");
    // A ../shared/reference/scenes.json entry as is: its camera object, max_reflections, and the
    // reference's own fields (name, image, mask, preview), which the render ignores
    let entry = p.join("entry.json");
    std::fs::write(
        &entry,
        format!(
            r#"{{"name": "corner_k8", "mesh": "corner", "table": {:?}, "mode": "table-pixel",
               "camera": {{"origin": [5.0, 4.0, 6.0], "target": [1.0, 1.0, 1.0], "up": [0.0, 1.0, 0.0], "vfov": 40.0}},
               "max_reflections": 8, "width": 40, "height": 30, "spp": 2, "exposure": 0.5, "env_rotate": 30.0,
               "image": "reference/corner_k8.exr", "mask": "reference/corner_k8_mask.exr", "preview": "reference/corner_k8.png"}}"#,
            s(&f.corner)
        ),
    )
    .unwrap();
    assert_ok(&run_in(p, &["render", "--scene", "entry.json", "-o", "from-entry.png"]), "render --scene with a scenes.json entry");
    assert!(std::fs::read(p.join("from-entry.png")).unwrap() == a, "the scenes.json entry gives another image");
}

#[test]
fn bake_is_byte_identical_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    for t in ["1", "2"] {
        let out = format!("sphere-t{t}.mbt");
        assert_ok(&run_in(p, &["bake", "sphere", "--samples", "coarse", "--threads", t, "-o", &out]), &format!("bake --threads {t}"));
    }
    let a = std::fs::read(p.join("sphere-t1.mbt")).unwrap();
    let b = std::fs::read(p.join("sphere-t2.mbt")).unwrap();
    assert!(!a.is_empty() && a == b, "the 1- and 2-thread bakes differ ({} vs {} bytes)", a.len(), b.len());
}

#[test]
fn gpu_bake_writes_a_table_that_info_and_render_accept() {
    // `bake --gpu` on the corner: a table for the same mesh and parameters, which `info` checks
    // against the mesh and `render` reads; the report says which GPU traced it. (Sample for
    // sample against the CPU: mirrorbake-gpu's tests/bake_matches_cpu.rs.)
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let o = run_in(p, &["bake", "corner", "--samples", "coarse", "--gpu", "-o", "g.mbt"]);
    if !o.status.success() && stderr(&o).contains("no GPU adapter") && std::env::var("CI").map_or(true, |v| v != "true") {
        eprintln!("SKIP gpu_bake_writes_a_table_that_info_and_render_accept: {}", stderr(&o));
        return;
    }
    assert_ok(&o, "bake --gpu");
    assert!(String::from_utf8_lossy(&o.stdout).contains("on the GPU"), "{}", String::from_utf8_lossy(&o.stdout));
    let o = run_in(p, &["info", "g.mbt", "--mesh", "corner"]);
    assert_ok(&o, "info g.mbt");
    let out = String::from_utf8_lossy(&o.stdout);
    for needle in ["75 vertices", "65 per vertex", "corner: matches"] {
        assert!(out.contains(needle), "info does not say {needle:?}:\n{out}");
    }
    assert_ok(&run_in(p, &["render", "corner", "--table", "g.mbt", "--mode", "table-pixel", "--size", "32x32", "-o", "g.png"]), "render with the GPU table");
    // A shard on the GPU merges with a CPU shard into a whole table
    assert_ok(&run_in(p, &["bake", "corner", "--samples", "coarse", "--gpu", "--vertices", "0..40", "-o", "a.mbt"]), "bake --gpu --vertices");
    assert_ok(&run_in(p, &["bake", "corner", "--samples", "coarse", "--vertices", "40..75", "-o", "b.mbt"]), "bake --vertices");
    assert_ok(&run_in(p, &["merge", "a.mbt", "b.mbt", "-o", "m.mbt"]), "merge");
}

#[test]
fn bench_scale_and_bench_bake_report_json() {
    // `bench scale`: one line per size from child bakes, their peak memory read from wait4, and
    // a plot; `bench bake --json`: first-ray and bake rates and the whole-command times
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let o = run_in(p, &["bench", "scale", "--segments", "3,5", "--threads", "1", "--json", "--plot", "scale.png"]);
    assert_ok(&o, "bench scale");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);
    let v = |i: usize, k: &str| lines[i][k].as_f64().unwrap();
    // teapot:S has 32 S² + 2 vertices after welding (S = 3: 290, S = 5: 802)
    assert!(v(0, "vertices") < v(1, "vertices") && v(1, "table_bytes") > v(0, "table_bytes"));
    assert!(v(0, "peak_rss_bytes") > 1e6 && v(0, "peak_rss_bytes") < 1e9, "{}", v(0, "peak_rss_bytes"));
    assert!(p.join("scale.png").exists());
    let o = run_in(p, &["bench", "bake", "--mesh", "teapot:4", "--repeat", "1", "--threads", "1", "--json"]);
    assert_ok(&o, "bench bake");
    let out = String::from_utf8_lossy(&o.stdout);
    let first: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    assert!(first["first_rays_per_s"].as_f64().unwrap() > 0.0 && first["bake_rays_per_s"].as_f64().unwrap() > 0.0, "{out}");
    assert!(first["embree_rays_per_s"].is_null());
    assert!(out.contains("mirrorbake bake teapot --preset compact"), "{out}");
}

#[test]
#[cfg(unix)]
fn bench_bake_gives_embree_a_built_in_mesh_as_an_obj_file() {
    // A stand-in for the Python that runs embree_rays.py: it is given the script, then the mesh,
    // and reports as the script does; here it reports the OBJ's vertex, normal and face counts
    // as its rate, so the test sees what the file held
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let fake = p.join("fake-python");
    std::fs::write(&fake, r#"#!/bin/sh
v=$(grep -c '^v ' "$2"); vn=$(grep -c '^vn ' "$2"); f=$(grep -c '^f ' "$2")
cp "$2" seen.obj
printf '{"mrays_per_s_1t": %s.%s%s}\n' "$v" "$vn" "$f"
"#)
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = run_in(p, &["bench", "bake", "--mesh", "teapot:4", "--repeat", "1", "--threads", "1", "--json", "--embree", fake.to_str().unwrap()]);
    if String::from_utf8_lossy(&o.stderr).contains("embree_rays.py not found") {
        eprintln!("skipped: ../shared/bench/embree_rays.py is not beside this checkout");
        return;
    }
    assert_ok(&o, "bench bake --embree");
    let out = String::from_utf8_lossy(&o.stdout);
    let first: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    // teapot:4: 32 · 4² + 2 = 514 vertices, each with its normal, and 64 · 4² − 8 · 4 = 992 triangles
    assert_eq!(first["vertices"].as_u64(), Some(514), "{out}");
    let reported = first["embree_rays_per_s"].as_f64().unwrap();
    assert!((reported - 514.514992e6).abs() < 1.0, "the OBJ held other counts: {reported} ({out})");
    // The same triangles, corner by corner, with the same positions bit for bit (shortest
    // round-trip decimals) and the same normals (the OBJ loader numbers vertices in the order
    // the faces use them)
    let corners = |m: &mirrorbake_core::mesh::Mesh| -> Vec<(mirrorbake_core::glam::Vec3, mirrorbake_core::glam::Vec3)> {
        m.triangles().iter().flatten().map(|&i| (m.positions()[i as usize], m.normals()[i as usize])).collect()
    };
    let seen = corners(&mirrorbake_assets::load_mesh(p.join("seen.obj").to_str().unwrap()).unwrap());
    let built_in = corners(&mirrorbake_assets::load_mesh("teapot:4").unwrap());
    assert_eq!(seen.len(), built_in.len());
    for ((p0, n0), (p1, n1)) in seen.iter().zip(&built_in) {
        assert_eq!(p0, p1);
        assert!((*n0 - *n1).length() < 1e-6, "normal {n0} against {n1}");
    }
}

#[test]
fn bench_bake_that_fails_leaves_no_scratch_files_behind() {
    // A stand-in for Python whose embree_rays.py run fails after the bench has written its
    // temporary OBJ (teapot:4 is no OBJ file): the error names the script and says why, and the
    // bench's scratch folder under $TMPDIR is gone
    let dir = tempfile::tempdir().unwrap();
    let tmp = dir.path().join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    let fake = dir.path().join("failing-python");
    std::fs::write(&fake, "#!/bin/sh\necho 'embree: no device' >&2\nexit 3\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = bin()
        .current_dir(dir.path())
        .env("TMPDIR", &tmp)
        .args(["bench", "bake", "--mesh", "teapot:4", "--repeat", "1", "--threads", "1", "--embree", fake.to_str().unwrap()])
        .output()
        .unwrap();
    if stderr(&o).contains("embree_rays.py not found") {
        eprintln!("skipped: ../shared/bench/embree_rays.py is not beside this checkout");
        return;
    }
    assert_rejected(&o, "bench bake with a failing --embree", "embree_rays.py failed: embree: no device");
    let left: Vec<_> = std::fs::read_dir(&tmp).unwrap().map(|e| e.unwrap().path()).collect();
    assert!(left.is_empty(), "left behind in $TMPDIR: {left:?}");
}

// ---------------------------------------------------------------------------------------------
// Bad input

/// Writes `files` into a fresh directory, runs `args` there, and checks the run is rejected
/// naming `needle`, and that the directory holds only the inputs afterwards.
#[track_caller]
fn rejects(what: &str, files: &[(&str, &[u8])], args: &[&str], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let before = listing(dir.path());
    let o = run_in(dir.path(), args);
    assert_rejected(&o, what, needle);
    assert_eq!(listing(dir.path()), before, "{what}: the failed run left files behind");
}

/// The bad mesh files, each with what its message must name.
const BAD_MESHES: &[(&str, &str, &[u8], &str)] = &[
    ("garbage OBJ", "garbage.obj", b"\x00\x01\x02 this is not an OBJ file\nv 1 2\nf x y z\n", "garbage.obj"),
    ("OBJ with a NaN coordinate", "nan.obj", b"v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n", "nan.obj"),
    ("OBJ with an out-of-range index", "index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "index.obj"),
    ("OBJ with no faces", "nofaces.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "nofaces.obj"),
];

#[test]
fn bad_meshes_are_rejected_by_bake_and_render() {
    rejects("bake of a missing mesh file", &[], &["bake", "missing.obj", "-o", "t.mbt"], "missing.obj");
    rejects("render of a missing mesh file", &[], &["render", "missing.obj", "--mode", "envmap", "--size", "8x8", "-o", "o.png"], "missing.obj");
    for (what, name, bytes, needle) in BAD_MESHES {
        rejects(&format!("bake of a {what}"), &[(name, bytes)], &["bake", name, "-o", "t.mbt"], needle);
        rejects(&format!("render of a {what}"), &[(name, bytes)], &["render", name, "--mode", "envmap", "--size", "8x8", "-o", "o.png"], needle);
    }
}

#[test]
fn bad_bake_parameters_are_rejected() {
    rejects("--samples latlong:0x4", &[], &["bake", "corner", "--samples", "latlong:0x4", "-o", "t.mbt"], "azimuths");
    rejects("-K 0", &[], &["bake", "corner", "-K", "0", "-o", "t.mbt"], "max-bounces");
    // 4096 × 4096 + 1 samples × 2,562 sphere vertices × 3 bytes ≈ 120 GiB: the bake must refuse
    // before allocating, on any machine this runs on.
    rejects("--samples latlong:4096x4096", &[], &["bake", "sphere", "--samples", "latlong:4096x4096", "-o", "t.mbt"], "samples");
    rejects("render -K 0", &[], &["render", "corner", "--mode", "envmap", "-K", "0", "--size", "8x8", "-o", "o.png"], "max-bounces");
}

#[test]
fn bad_render_options_are_rejected() {
    let base = ["render", "corner", "--mode", "envmap", "--size", "8x8"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> { base.iter().copied().chain(extra.iter().copied()).collect() };
    rejects("an unknown mode", &[], &["render", "corner", "--mode", "phong", "-o", "o.png"], "phong");
    rejects("a zero-size image", &[], &["render", "corner", "--mode", "envmap", "--size", "0x10", "-o", "o.png"], "0x10");
    rejects("an origin equal to the target", &[], &with(&["--origin", "1,1,1", "--target", "1,1,1", "-o", "o.png"]), "origin");
    rejects("an up vector parallel to the view", &[], &with(&["--origin", "0,9,0", "--target", "0,0,0", "--up", "0,1,0", "-o", "o.png"]), "parallel");
    rejects("an output with an unknown extension", &[], &with(&["-o", "o.bmp"]), "o.bmp");
}

#[test]
fn environment_map_that_is_not_two_to_one_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let env = dir.path().join("square.png");
    mirrorbake_assets::write_png_rgb8(&env, 3, 3, &[128u8; 27]).unwrap();
    let before = listing(dir.path());
    let o = run_in(dir.path(), &["render", "corner", "--mode", "envmap", "--env", "square.png", "--size", "8x8", "-o", "o.png"]);
    assert_rejected(&o, "a 3×3 environment map", "square.png");
    assert_rejected(&o, "a 3×3 environment map", "2 × height");
    assert_eq!(listing(dir.path()), before);
}

#[test]
fn damaged_or_foreign_tables_are_rejected() {
    let f = fixtures();
    let good = std::fs::read(&f.corner).unwrap();
    let render = |table: &'static str, mesh: &'static str| -> Vec<&'static str> {
        vec!["render", mesh, "--table", table, "--mode", "table-pixel", "--size", "8x8", "-o", "o.png"]
    };
    // The file itself reads and renders: the failures below are the damage's.
    let ok = {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("t.mbt"), &good).unwrap();
        run_in(dir.path(), &render("t.mbt", "corner"))
    };
    assert_ok(&ok, "render with the undamaged table");

    for cut in [0, 7, 16, good.len() / 2, good.len() - 1] {
        rejects(&format!("a table truncated to {cut} of {} bytes", good.len()), &[("t.mbt", &good[..cut])], &render("t.mbt", "corner"), "t.mbt");
    }
    // A flipped byte anywhere, header or payload, is caught (magic, fields or checksum).
    let n = good.len();
    for at in [0, 9, 20, 40, n / 3, n / 2, n - 5, n - 1] {
        let mut bad = good.clone();
        bad[at] ^= 0x10;
        rejects(&format!("a table with byte {at} of {n} flipped"), &[("t.mbt", &bad)], &render("t.mbt", "corner"), "t.mbt");
    }
    let sphere = std::fs::read(&f.sphere).unwrap();
    rejects("a table baked for another mesh", &[("corner.mbt", &good)], &render("corner.mbt", "sphere"), "corner.mbt");
    rejects("a table baked for another mesh (info --mesh)", &[("sphere.mbt", &sphere)], &["info", "sphere.mbt", "--mesh", "corner"], "sphere.mbt");
    let k4 = std::fs::read(&f.corner_k4).unwrap();
    rejects("a table baked with K = 4 used at K = 8", &[("k4.mbt", &k4)], &render("k4.mbt", "corner"), "K = 4");
}

#[test]
fn failed_render_leaves_an_existing_output_untouched() {
    let f = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let old = b"not really a PNG, but the user's file".to_vec();
    std::fs::write(p.join("o.png"), &old).unwrap();
    std::fs::write(p.join("k4.mbt"), std::fs::read(&f.corner_k4).unwrap()).unwrap();
    let before = listing(p);
    // Fails late, after loading everything: the table's K differs from the render's.
    let o = run_in(p, &["render", "corner", "--table", "k4.mbt", "--mode", "table-pixel", "--size", "8x8", "-o", "o.png"]);
    assert_rejected(&o, "render with a K = 4 table at K = 8", "K = 4");
    // Fails early: a bad camera.
    let o = run_in(p, &["render", "corner", "--mode", "envmap", "--origin", "1,1,1", "--target", "1,1,1", "--size", "8x8", "-o", "o.png"]);
    assert_rejected(&o, "render with origin = target", "origin");
    assert_eq!(std::fs::read(p.join("o.png")).unwrap(), old, "the failed render changed the existing output");
    assert_eq!(listing(p), before);
    // And the same output is overwritten by a render that succeeds (the file was writable).
    assert_ok(&run_in(p, &["render", "corner", "--mode", "envmap", "--size", "8x8", "-o", "o.png"]), "render over o.png");
    assert!(std::fs::read(p.join("o.png")).unwrap() != old);
}

#[test]
fn exported_glb_carries_the_table_and_renders_like_the_table_file() {
    let f = fixtures();
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("corner.glb");
    assert_ok(&run_in(dir.path(), &["export", "corner", "--table", s(&f.corner), "-o", s(&glb)]), "export");
    // The GLB is both the mesh and the table: the same hybrid image as from the table file
    let common = ["--mode", "table-pixel", "--size", "48x48", "--spp", "1"];
    let from_file = dir.path().join("file.exr");
    let from_glb = dir.path().join("glb.exr");
    assert_ok(&run_in(dir.path(), &[&["render", "corner", "--table", s(&f.corner), "-o", s(&from_file)][..], &common].concat()), "render with the .mbt");
    assert_ok(&run_in(dir.path(), &[&["render", s(&glb), "--table", s(&glb), "-o", s(&from_glb)][..], &common].concat()), "render with the .glb");
    assert_eq!(std::fs::read(&from_file).unwrap(), std::fs::read(&from_glb).unwrap(), "the exported mesh and table render other bytes");
    // Without --table, the GLB's own table is used (no bake: the same bytes again)
    let implicit = dir.path().join("implicit.exr");
    assert_ok(&run_in(dir.path(), &[&["render", s(&glb), "-o", s(&implicit)][..], &common].concat()), "render of the .glb alone");
    assert_eq!(std::fs::read(&from_file).unwrap(), std::fs::read(&implicit).unwrap(), "the GLB's own table was not used");
    // A flags export drives hybrid only
    let flags = dir.path().join("flags.glb");
    assert_ok(&run_in(dir.path(), &["export", "corner", "--table", s(&f.corner), "--preset", "flags", "-o", s(&flags)]), "export --preset flags");
    let o = run_in(dir.path(), &["render", s(&flags), "--table", s(&flags), "--mode", "table-pixel", "--size", "8x8", "-o", "x.png"]);
    assert_rejected(&o, "table-pixel with a flags GLB", "flag-only");
}

#[test]
fn bad_exports_are_rejected_and_leave_no_file() {
    let f = fixtures();
    rejects("export of a missing mesh", &[], &["export", "missing.obj", "-o", "o.glb"], "missing.obj");
    for (what, name, bytes, needle) in BAD_MESHES {
        rejects(&format!("export of a {what}"), &[(name, bytes)], &["export", name, "-o", "o.glb"], needle);
    }
    rejects("export with another mesh's table", &[], &["export", "sphere", "--table", s(&f.corner), "-o", "o.glb"], "another mesh");
    rejects("export with a damaged table", &[("bad.mbt", b"MIRRBAKE not really")], &["export", "corner", "--table", "bad.mbt", "-o", "o.glb"], "bad.mbt");
    rejects("export to another format", &[], &["export", "corner", "--table", s(&f.corner), "-o", "o.gltf"], ".glb");
    rejects("export --preset paper", &[], &["export", "corner", "--preset", "paper", "-o", "o.glb"], "texture layout");
}

// ---------------------------------------------------------------------------------------------
// Sharded bakes: `bake --vertices A..B` and `merge`

#[test]
fn shards_merged_by_the_cli_are_the_whole_bake_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    // The teapot (12,802 vertices) at the coarse layout; splits off the bake's 64-vertex chunks
    assert_ok(&run_in(p, &["bake", "teapot", "--samples", "coarse", "-o", "whole.mbt"]), "bake teapot");
    let whole = std::fs::read(p.join("whole.mbt")).unwrap();
    for (split, ranges, threads) in [("halves", &["0..6401", "6401..12802"][..], "1"), ("uneven", &["0..1", "1..5000", "5000..12801", "12801..12802"][..], "2")] {
        let mut names = vec![];
        for (i, r) in ranges.iter().enumerate() {
            let name = format!("{split}-{i}.mbt");
            assert_ok(&run_in(p, &["bake", "teapot", "--samples", "coarse", "--vertices", r, "--threads", threads, "-o", &name]), &format!("bake --vertices {r}"));
            names.push(name);
        }
        names.reverse(); // any order
        let out = format!("{split}.mbt");
        let mut args = vec!["merge"];
        args.extend(names.iter().map(String::as_str));
        args.extend(["-o", &out]);
        assert_ok(&run_in(p, &args), &format!("merge {split}"));
        assert!(std::fs::read(p.join(&out)).unwrap() == whole, "{split}: the merged table differs from the whole bake");
    }
    // info describes a shard
    let o = run_in(p, &["info", "halves-1.mbt", "--mesh", "teapot"]);
    assert_ok(&o, "info on a shard");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("vertices 6401..12802 of 12802") && text.contains("matches"), "{text}");
}

#[test]
fn bad_shards_are_rejected_naming_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    for (mesh, r, out) in [("corner", "0..40", "a.mbt"), ("corner", "40..75", "b.mbt"), ("corner", "30..75", "c.mbt"), ("sphere", "40..75", "s.mbt")] {
        assert_ok(&run_in(p, &["bake", mesh, "--samples", "coarse", "--vertices", r, "-o", out]), &format!("bake {mesh} --vertices {r}"));
    }
    assert_ok(&run_in(p, &["bake", "corner", "--samples", "coarse", "-K", "4", "--vertices", "40..75", "-o", "k4.mbt"]), "bake -K 4 shard");
    let files: Vec<(String, Vec<u8>)> = ["a.mbt", "b.mbt", "c.mbt", "s.mbt", "k4.mbt"].iter().map(|n| (n.to_string(), std::fs::read(p.join(n)).unwrap())).collect();
    let f: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (n.as_str(), b.as_slice())).collect();
    rejects("a missing range", &f, &["merge", "a.mbt", "-o", "t.mbt"], "40..75");
    rejects("overlapping shards", &f, &["merge", "a.mbt", "c.mbt", "-o", "t.mbt"], "c.mbt");
    rejects("overlapping shards", &f, &["merge", "a.mbt", "c.mbt", "-o", "t.mbt"], "overlap");
    rejects("shards of two meshes", &f, &["merge", "a.mbt", "s.mbt", "-o", "t.mbt"], "different meshes");
    rejects("shards of two K", &f, &["merge", "a.mbt", "k4.mbt", "-o", "t.mbt"], "k4.mbt");
    rejects("a missing shard file", &f, &["merge", "a.mbt", "nope.mbt", "-o", "t.mbt"], "nope.mbt");
    assert_ok(&run_in(p, &["bake", "corner", "--samples", "coarse", "-o", "whole.mbt"]), "bake corner");
    let whole = std::fs::read(p.join("whole.mbt")).unwrap();
    let mut f2 = f.clone();
    f2.push(("whole.mbt", &whole));
    rejects("a whole table given to merge", &f2, &["merge", "a.mbt", "whole.mbt", "-o", "t.mbt"], "whole.mbt: a whole table, not a shard");
    // A shard is no table: render, info --mesh of the wrong mesh and export refuse it
    rejects("render with a shard", &f, &["render", "corner", "--table", "b.mbt", "--size", "8x8", "-o", "o.png"], "b.mbt: a shard (vertices 40..75 of 75)");
    rejects("render with a shard", &f, &["render", "corner", "--table", "b.mbt", "--size", "8x8", "-o", "o.png"], "mirrorbake merge");
    rejects("export with a shard", &f, &["export", "corner", "--table", "b.mbt", "-o", "o.glb"], "b.mbt: a shard");
    rejects("info --mesh with another mesh", &f, &["info", "s.mbt", "--mesh", "corner"], "s.mbt");
    rejects("bad ranges", &[], &["bake", "corner", "--vertices", "10..10", "-o", "t.mbt"], "empty");
    rejects("bad ranges", &[], &["bake", "corner", "--vertices", "0..76", "-o", "t.mbt"], "only 75 vertices");
    rejects("bad ranges", &[], &["bake", "corner", "--vertices", "5-9", "-o", "t.mbt"], "FIRST..END");
}

#[test]
fn conservative_hybrid_needs_no_table_and_audits_zero_misses() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["render", "corner", "--size", "48x48", "--mode", "hybrid", "--json", "--audit-misses"];
    let o = run_in(dir.path(), &[&args[..], &["--hybrid-flag", "conservative", "-o", "c.png"]].concat());
    assert_ok(&o, "render --hybrid-flag conservative");
    let stats: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(stats["missed_samples"], 0, "{stats}");
    assert!(stats["traced_samples"].as_u64().unwrap() > 0, "the corner reflector reflects on itself: {stats}");
    assert!(!listing(dir.path()).iter().any(|f| f.ends_with(".mbt")), "no table is baked for it");
    // The same pixels as raytrace, exactly
    assert_ok(&run_in(dir.path(), &["render", "corner", "--size", "48x48", "--mode", "raytrace", "-o", "r.png"]), "raytrace");
    let cmp = run_in(dir.path(), &["compare", "c.png", "r.png"]);
    assert_ok(&cmp, "compare");
    assert!(String::from_utf8_lossy(&cmp.stdout).contains("\"psnr_db\":100.0"), "{}", String::from_utf8_lossy(&cmp.stdout));
    let bad = run_in(dir.path(), &[&args[..], &["--hybrid-flag", "sometimes", "-o", "x.png"]].concat());
    assert_rejected(&bad, "an unknown flag", "sometimes");
}

#[test]
fn bake_stores_the_direction_masks_that_hybrid_reads() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    assert_ok(&run_in(p, &["bake", "corner", "--samples", "coarse", "--masks", "-o", "m.mbt"]), "bake --masks");
    assert_ok(&run_in(p, &["bake", "corner", "--samples", "coarse", "-o", "plain.mbt"]), "bake");
    assert_ok(&run_in(p, &["bake", "corner", "--samples", "coarse", "--preset", "flags", "-o", "f.mbt"]), "bake --preset flags");
    let info = |f: &str| String::from_utf8_lossy(&run_in(p, &["info", f]).stdout).into_owned();
    assert!(info("m.mbt").contains("masks_index") && info("m.mbt").contains("hybrid masks   20 distinct"), "{}", info("m.mbt"));
    assert!(info("f.mbt").contains("masks_words"), "the flags preset carries the masks: {}", info("f.mbt"));
    assert!(info("plain.mbt").contains("hybrid masks   none") && !info("plain.mbt").contains("masks_index"), "{}", info("plain.mbt"));
    // The same table with and without masks: the masks add bytes, the rest is unchanged
    let (m, plain) = (std::fs::read(p.join("m.mbt")).unwrap(), std::fs::read(p.join("plain.mbt")).unwrap());
    assert!(m.len() > plain.len());
    // hybrid reads the stored masks (no "computed" line) and renders what it renders with masks
    // computed on the spot, byte for byte; the flag-only table alone drives it too
    let render = |table: &str, out: &str| run_in(p, &["render", "corner", "--table", table, "--size", "40x40", "--mode", "hybrid", "--json", "-o", out]);
    let (a, b, c) = (render("m.mbt", "a.png"), render("plain.mbt", "b.png"), render("f.mbt", "c.png"));
    for o in [&a, &b, &c] {
        assert_ok(o, "render hybrid");
    }
    assert!(!stderr(&a).contains("computed hybrid's direction masks") && !stderr(&c).contains("computed"), "{}", stderr(&a));
    assert!(stderr(&b).contains("computed hybrid's direction masks"), "{}", stderr(&b));
    let png = |f: &str| std::fs::read(p.join(f)).unwrap();
    assert!(png("a.png") == png("b.png") && png("a.png") == png("c.png"), "stored and computed masks must give the same image");
    // `export` carries them into the GLB: a table's own (m.mbt), computed ones (--masks), and
    // the flags preset's; hybrid reads them there as from the table file
    assert_ok(&run_in(p, &["export", "corner", "--table", "m.mbt", "-o", "m.glb"]), "export a table with masks");
    assert_ok(&run_in(p, &["export", "corner", "--table", "plain.mbt", "--masks", "-o", "computed.glb"]), "export --masks");
    assert_ok(&run_in(p, &["export", "corner", "--table", "plain.mbt", "-o", "plain.glb"]), "export");
    let glb = |f: &str| std::fs::read(p.join(f)).unwrap();
    assert_eq!(glb("m.glb"), glb("computed.glb"), "the table's masks and masks computed at export are the same bytes");
    assert!(glb("plain.glb").len() < glb("m.glb").len());
    // `info` reads the GLB: its format, the same masks, and its views
    assert!(info("m.glb").contains("format         GLB") && info("m.glb").contains("hybrid masks   20 distinct") && info("m.glb").contains("masks_words"), "{}", info("m.glb"));
    assert!(info("plain.glb").contains("hybrid masks   none") && info("plain.glb").contains("mesh+json"), "{}", info("plain.glb"));
    let from_glb = |f: &str, out: &str| run_in(p, &["render", f, "--size", "40x40", "--mode", "hybrid", "--json", "-o", out]);
    let (d, e) = (from_glb("m.glb", "d.png"), from_glb("plain.glb", "e.png"));
    assert_ok(&d, "render hybrid from a GLB with masks");
    assert!(!stderr(&d).contains("computed"), "{}", stderr(&d));
    assert!(stderr(&e).contains("computed hybrid's direction masks"), "{}", stderr(&e));
    assert!(png("d.png") == png("a.png") && png("e.png") == png("a.png"), "masks from the GLB must give the same image");
    // A shard cannot carry them
    let o = run_in(p, &["bake", "corner", "--masks", "--vertices", "0..10", "-o", "s.mbt"]);
    assert_rejected(&o, "bake --masks --vertices", "shard cannot carry direction masks");
    assert!(!p.join("s.mbt").exists());
}

#[test]
fn metals_are_chosen_by_flag_or_scene_file_and_bad_ones_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let base = ["render", "corner", "--size", "24x24", "--mode", "raytrace"];
    let render = |extra: &[&str]| run_in(p, &[&base[..], extra].concat());
    for (extra, out) in [(&["--metal", "gold"][..], "g.png"), (&["--eta", "0.183,0.421,1.373", "--k", "3.424,2.346,1.770"], "e.png"), (&["--metal", "mirror"], "m.png"), (&[], "d.png")] {
        assert_ok(&render(&[extra, &["-o", out]].concat()), out);
    }
    std::fs::write(p.join("gold.json"), r#"{"metal": {"name": "gold", "eta": [0.183, 0.421, 1.373], "k": [3.424, 2.346, 1.770]}}"#).unwrap();
    std::fs::write(p.join("copper.toml"), "metal = \"copper\"\n").unwrap();
    assert_ok(&render(&["--scene", "gold.json", "-o", "s.png"]), "scene file metal object");
    assert_ok(&render(&["--scene", "copper.toml", "-o", "c.png"]), "scene file metal name");
    assert_ok(&render(&["--scene", "copper.toml", "--metal", "gold", "-o", "o.png"]), "the flag wins over the file");
    let png = |f: &str| std::fs::read(p.join(f)).unwrap();
    // The preset is its eta and k; the mirror is the default; the flag wins over the file
    assert!(png("g.png") == png("e.png") && png("g.png") == png("s.png") && png("o.png") == png("g.png"));
    assert!(png("m.png") == png("d.png") && png("g.png") != png("m.png") && png("c.png") != png("g.png"));
    assert_rejected(&render(&["--metal", "unobtainium", "-o", "x.png"]), "an unknown metal", "gold, copper, silver, aluminium, chrome");
    assert_rejected(&render(&["--eta", "0.2,-1,0.3", "--k", "1,1,1", "-o", "x.png"]), "a negative eta", "green channel");
    assert_rejected(&render(&["--eta", "0.2,nan,0.3", "--k", "1,1,1", "-o", "x.png"]), "a NaN eta", "not finite");
    assert_rejected(&render(&["--eta", "1,1,1", "-o", "x.png"]), "eta without k", "--k");
    std::fs::write(p.join("bad.json"), r#"{"metal": "brass"}"#).unwrap();
    assert_rejected(&render(&["--scene", "bad.json", "-o", "x.png"]), "an unknown metal in a scene file", "brass");
    assert!(!p.join("x.png").exists());
}

#[test]
fn study_with_a_metal_measures_it_against_raytrace_with_the_same_metal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let o = run_in(dir.path(), &["study", "--scenes", "teapot_studio", "--size", "32x24", "--spp", "1", "--layouts", "coarse", "--encodings", "compact", "--metal", "gold", "--out", out.to_str().unwrap()]);
    assert_ok(&o, "study --metal gold");
    let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    let rows = file["rows"].as_array().unwrap();
    let of = |scene: &str, mode: &str| rows.iter().find(|r| r["scene"] == scene && r["mode"] == mode).unwrap_or_else(|| panic!("no {scene} {mode} row"));
    for scene in ["teapot_studio", "teapot_studio_gold"] {
        // hybrid is raytrace for the mirror and for gold alike; the table modes are not
        assert_eq!(of(scene, "hybrid conservative")["psnr_masked_db"], 100.0, "{scene}");
        assert!(of(scene, "table-pixel")["psnr_masked_db"].as_f64().unwrap() < 60.0, "{scene}");
    }
    assert!(std::fs::read_to_string(out.join("study.md")).unwrap().contains("teapot_studio_gold"));
}
