//! Crash safety of every command's output (issue 13; `docs/hostile-input.md`, "Outputs"):
//! devices, FIFOs and standard output are written through, never replaced; a directory is
//! refused before any work; a full disk or an unwritable folder gives a clear error and leaves
//! no partial file; SIGKILL at any moment leaves the old table or the new one; Ctrl-C stops a
//! bake or a render within a second and leaves the old file and no temporary behind.
//!
//! The full-disk and read-only cases mount small tmpfs file systems where the test may (root
//! with CAP_SYS_ADMIN, as in CI's container), and otherwise say so and use what works for any
//! user: `ulimit -f` (EFBIG, a full disk as far as the writer can tell) and a path through a
//! regular file (ENOTDIR, which root's privileges do not bypass).

#![cfg(unix)]

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mirrorbake"));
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
    assert!(o.status.success(), "{what}: exit {:?}\nstderr:\n{}", o.status, stderr(o));
}

/// Non-zero exit, no panic, and stderr says `needle`.
#[track_caller]
fn assert_fails_saying(o: &Output, what: &str, needle: &str) {
    let err = stderr(o);
    assert!(!o.status.success(), "{what}: exited 0\nstdout:\n{}\nstderr:\n{err}", String::from_utf8_lossy(&o.stdout));
    assert!(o.status.code().is_some(), "{what}: killed by a signal\nstderr:\n{err}");
    assert!(!err.contains("panicked"), "{what}: panicked\nstderr:\n{err}");
    assert!(err.contains(needle), "{what}: stderr does not say {needle:?}\nstderr:\n{err}");
}

/// `.NAME.tmp*` siblings of `path` (the temporaries `mirrorbake_core::output` writes).
fn temps(path: &Path) -> Vec<PathBuf> {
    let dir = path.parent().unwrap();
    let prefix = format!(".{}.tmp", path.file_name().unwrap().to_string_lossy());
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().starts_with(&prefix)).map(|e| e.path()).collect();
    v.sort();
    v
}

/// Every command that writes one file, with its output flag set to `out(extension)`. The
/// built-in `corner` (75 vertices) keeps each bake to milliseconds.
fn writers(dir: &Path, out: impl Fn(&str) -> String) -> Vec<(String, Vec<String>)> {
    let png = dir.join("a.png");
    if !png.exists() {
        assert_ok(&run_in(dir, &["render", "corner", "--mode", "envmap", "--size", "16x16", "-o", "a.png"]), "render a.png");
    }
    let s = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    vec![
        ("bake".into(), s(&["bake", "corner", "-o", &out("mbt")])),
        ("render".into(), s(&["render", "corner", "--mode", "envmap", "--size", "16x16", "-o", &out("png")])),
        ("export".into(), s(&["export", "corner", "-o", &out("glb")])),
        ("compare --heatmap".into(), s(&["compare", "a.png", "a.png", "--heatmap", &out("png")])),
    ]
}

/// The same command writing to `to` instead of the file `file.EXT`.
fn retarget(args: &[String], to: &str) -> Vec<String> {
    args.iter().map(|a| if a.starts_with("file.") { to.to_string() } else { a.clone() }).collect()
}

/// The file `args` wrote (`file.EXT`).
fn written(dir: &Path, args: &[String]) -> Vec<u8> {
    std::fs::read(dir.join(args.iter().find(|a| a.starts_with("file.")).unwrap())).unwrap()
}

fn run_args(dir: &Path, args: &[String]) -> Output {
    bin().current_dir(dir).args(args).output().unwrap()
}

#[test]
fn dev_full_is_a_clear_error_in_every_command_and_stays_a_device() {
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in writers(dir.path(), |_| "/dev/full".into()) {
        let o = run_args(dir.path(), &args);
        assert_fails_saying(&o, &name, "No space left on device");
        assert!(!String::from_utf8_lossy(&o.stdout).contains("wrote"), "{name}: says it wrote /dev/full");
        assert!(std::fs::metadata("/dev/full").unwrap().file_type().is_char_device(), "{name}: /dev/full was replaced");
    }
}

#[test]
fn dev_null_works_in_every_command_and_stays_a_device() {
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in writers(dir.path(), |_| "/dev/null".into()) {
        assert_ok(&run_args(dir.path(), &args), &name);
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device(), "{name}: /dev/null was replaced");
    }
}

#[test]
fn a_fifo_gets_the_same_bytes_as_a_file() {
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in writers(dir.path(), |e| format!("file.{e}")) {
        assert_ok(&run_args(dir.path(), &args), &name);
        let want = written(dir.path(), &args);
        let fifo = dir.path().join("pipe");
        let _ = std::fs::remove_file(&fifo);
        assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        assert_ok(&run_args(dir.path(), &retarget(&args, "pipe")), &format!("{name} to a FIFO"));
        assert_eq!(reader.join().unwrap(), want, "{name}: the FIFO got other bytes than the file");
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo(), "{name}: the FIFO was replaced");
    }
}

#[test]
fn dash_writes_the_file_to_stdout_and_the_report_to_stderr() {
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in writers(dir.path(), |e| format!("file.{e}")) {
        assert_ok(&run_args(dir.path(), &args), &name);
        let want = written(dir.path(), &args);
        for stream in ["-", "/dev/stdout"] {
            let o = run_args(dir.path(), &retarget(&args, stream));
            assert_ok(&o, &format!("{name} -o {stream}"));
            assert!(o.stdout == want, "{name} -o {stream}: {} bytes on stdout, the file has {}", o.stdout.len(), want.len());
        }
    }
}

#[test]
fn a_directory_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("folder");
    std::fs::create_dir(&target).unwrap();
    for (name, args) in writers(dir.path(), |_| "folder".into()) {
        let o = run_args(dir.path(), &args);
        assert_fails_saying(&o, &name, "is a directory");
        assert!(!stderr(&o).contains("baked"), "{name}: baked before refusing the output");
        assert!(target.is_dir() && std::fs::read_dir(&target).unwrap().count() == 0, "{name}: the folder was touched");
    }
}

#[test]
fn a_path_through_a_regular_file_is_refused_for_root_too() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("plain"), b"x").unwrap();
    for (name, args) in writers(dir.path(), |e| format!("plain/out.{e}")) {
        let o = run_args(dir.path(), &args);
        assert_fails_saying(&o, &name, "Not a directory");
        assert_eq!(std::fs::read(dir.path().join("plain")).unwrap(), b"x");
    }
}

/// A file too large for `ulimit -f` fails with EFBIG, as a full disk fails with ENOSPC: the old
/// table stays, no temporary is left. Works for any user.
#[test]
fn a_write_that_runs_out_of_room_leaves_the_old_file_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.mbt");
    std::fs::write(&out, b"the old table").unwrap();
    // 200 blocks of 512 bytes: the teapot's compact table (862 KB) does not fit.
    let script = format!("trap '' XFSZ; ulimit -f 200; exec '{}' bake teapot -o t.mbt", env!("CARGO_BIN_EXE_mirrorbake"));
    let o = Command::new("sh").arg("-c").arg(&script).current_dir(dir.path()).output().unwrap();
    assert_fails_saying(&o, "bake under ulimit -f", "File too large");
    assert!(stderr(&o).contains("the file is as it was"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&out).unwrap(), b"the old table");
    assert!(temps(&out).is_empty(), "{:?}", temps(&out));
}

/// A small tmpfs, unmounted on drop; `None` where this process may not mount.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, options: &str) -> Option<Tmpfs> {
        std::fs::create_dir_all(at).unwrap();
        let ok = Command::new("mount").args(["-t", "tmpfs", "-o", options, "tmpfs"]).arg(at).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
        if !ok {
            eprintln!("skipped: cannot mount a tmpfs at {} (needs root with CAP_SYS_ADMIN); the ulimit -f and ENOTDIR tests stand in", at.display());
        }
        ok.then(|| Tmpfs(at.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_tmpfs_gives_a_clear_error_and_keeps_the_old_table() {
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("small");
    let Some(_fs) = Tmpfs::mount(&mnt, "size=1200k") else { return };
    // The old table (862,663 bytes) fits; it and a new copy of it together do not.
    assert_ok(&run_in(&mnt, &["bake", "teapot", "-o", "t.mbt"]), "bake into the tmpfs");
    let old = std::fs::read(mnt.join("t.mbt")).unwrap();
    let o = run_in(&mnt, &["bake", "teapot", "-K", "2", "-o", "t.mbt"]);
    assert_fails_saying(&o, "bake into a full tmpfs", "No space left on device");
    assert!(std::fs::read(mnt.join("t.mbt")).unwrap() == old, "the old table changed");
    assert!(temps(&mnt.join("t.mbt")).is_empty(), "{:?}", temps(&mnt.join("t.mbt")));
    // A new file that does not fit is not created at all
    let o = run_in(&mnt, &["render", "teapot", "--mode", "envmap", "--size", "1024x1024", "-o", "big.exr"]);
    assert_fails_saying(&o, "render into a full tmpfs", "No space left on device");
    assert!(!mnt.join("big.exr").exists());
    assert_eq!(std::fs::read_dir(&mnt).unwrap().count(), 1, "stray files in the tmpfs");
}

#[test]
fn a_read_only_folder_is_reported_before_the_bake_and_nothing_changes() {
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("ro");
    let Some(_fs) = Tmpfs::mount(&mnt, "size=2m") else { return };
    std::fs::write(mnt.join("t.mbt"), b"the old table").unwrap();
    assert!(Command::new("mount").args(["-o", "remount,ro"]).arg(&mnt).status().unwrap().success());
    for (name, args) in writers(dir.path(), |e| format!("ro/t.{e}")) {
        let o = run_args(dir.path(), &args);
        assert_fails_saying(&o, &name, "Read-only file system");
        assert!(!stderr(&o).contains("baked"), "{name}: baked before refusing the output");
    }
    assert_eq!(std::fs::read(mnt.join("t.mbt")).unwrap(), b"the old table");
}

/// A small xorshift generator: the kill times, reproducible from the printed seed.
fn xorshift(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

#[test]
fn sigkill_at_random_moments_leaves_the_old_or_the_new_table() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The old table and the new one differ (K = 8 against K = 2); the dense preset (2.5 MB
    // with 65 samples per vertex) makes the write a visible share of the run.
    let new_args = ["bake", "teapot", "--samples", "coarse", "-K", "2", "--preset", "paper", "-o", "t.mbt"];
    assert_ok(&run_in(d, &["bake", "teapot", "--samples", "coarse", "--preset", "paper", "-o", "old.mbt"]), "the old table");
    let start = Instant::now();
    assert_ok(&run_in(d, &new_args), "the new table");
    let full = start.elapsed();
    std::fs::rename(d.join("t.mbt"), d.join("new.mbt")).unwrap();
    let (old, new) = (std::fs::read(d.join("old.mbt")).unwrap(), std::fs::read(d.join("new.mbt")).unwrap());
    assert_ne!(old, new);
    let target = d.join("t.mbt");
    let mut seed = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64 | 1;
    eprintln!("kill -9 test: seed {seed}, a full run takes {:.0} ms", full.as_secs_f64() * 1e3);
    let (mut saw_old, mut saw_new, mut max_temps, mut mid_write) = (0, 0, 0, 0);
    for i in 0..20 {
        std::fs::copy(d.join("old.mbt"), &target).unwrap();
        let mut child = bin().current_dir(d).args(new_args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        let spawned = Instant::now();
        // This run's own temporary (output.rs names it by pid; a killed run's leftover stays
        // until the next run starts), once it holds bytes: the start's writability probe has
        // the same name but stays empty
        let own_temp = d.join(format!(".t.mbt.tmp{}", child.id()));
        let writing = || std::fs::metadata(&own_temp).is_ok_and(|m| m.len() > 0);
        let delay;
        if i % 2 == 0 {
            // Even kills: uniform over the whole run, and a little past it (then it has finished)
            delay = Duration::from_secs_f64(full.as_secs_f64() * 1.1 * (xorshift(&mut seed) % 10_000) as f64 / 10_000.0);
            std::thread::sleep(delay);
        } else {
            // Odd kills: inside the write, at once or (every other one) 0–5 ms after this run's
            // temporary holds bytes (on a tmpfs the write may be over sooner). Waited for
            // as long as the run lasts, not for a multiple of `full`: with the other tests of
            // this file running beside it, a run can take many times the first one's time.
            while !writing() && matches!(child.try_wait(), Ok(None)) && spawned.elapsed() < Duration::from_secs(60) {
                std::hint::spin_loop();
            }
            if i % 4 == 3 {
                std::thread::sleep(Duration::from_micros(xorshift(&mut seed) % 5_000));
            }
            delay = spawned.elapsed();
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        mid_write += own_temp.exists() as usize;
        let now = std::fs::read(&target).unwrap();
        if now == old {
            saw_old += 1;
        } else if now == new {
            saw_new += 1;
        } else {
            panic!("kill {i} after {delay:?}: the target is neither table ({} bytes)", now.len());
        }
        // A killed run leaves at most its own temporary: the next run removes it
        max_temps = max_temps.max(temps(&target).len());
        assert!(temps(&target).len() <= 1, "kill {i}: temporaries accumulate: {:?}", temps(&target));
    }
    eprintln!("kill -9 test: 20 kills, {saw_old} left the old table, {saw_new} the new one; {mid_write} landed mid-write (a temporary left), at most {max_temps} temporary at a time");
    assert!(mid_write > 0, "no kill landed inside the write: the test did not test the rename");
    assert_ok(&run_in(d, &new_args), "a run after the kills");
    assert!(temps(&target).is_empty(), "the run after the kills left {:?}", temps(&target));
    assert_eq!(std::fs::read(&target).unwrap(), new);
}

/// SIGINT to a running child; how long it took to exit, and its output.
fn interrupt_after(dir: &Path, args: &[&str], after: Duration) -> (Duration, Output) {
    let child = bin().current_dir(dir).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(after);
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let sent = Instant::now();
    let out = child.wait_with_output().unwrap();
    (sent.elapsed(), out)
}

#[test]
fn ctrl_c_stops_a_long_bake_within_a_second_and_leaves_the_old_table() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("t.mbt");
    std::fs::write(&target, b"the old table").unwrap();
    // 1025 samples per vertex on the teapot: several seconds on any machine
    let (took, o) = interrupt_after(dir.path(), &["bake", "teapot", "--samples", "fine", "-o", "t.mbt"], Duration::from_millis(700));
    assert_eq!(o.status.code(), Some(130), "stderr:\n{}", stderr(&o));
    assert!(took < Duration::from_secs(1), "took {took:?} to stop");
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("error:"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&target).unwrap(), b"the old table");
    assert!(temps(&target).is_empty(), "{:?}", temps(&target));
    let (_, o) = interrupt_after(dir.path(), &["bake", "teapot", "--samples", "fine", "-o", "fresh.mbt"], Duration::from_millis(700));
    assert_eq!(o.status.code(), Some(130));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "an interrupted bake left a file");
}

#[test]
fn ctrl_c_stops_a_long_render_within_a_second_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    // raytrace at 1024² and 16 spp: tens of seconds; the render does not poll the flag, the
    // watchdog ends it.
    let (took, o) = interrupt_after(dir.path(), &["render", "teapot", "--mode", "raytrace", "--size", "1024x1024", "--spp", "16", "-o", "r.png"], Duration::from_millis(700));
    assert_eq!(o.status.code(), Some(130), "stderr:\n{}", stderr(&o));
    assert!(took < Duration::from_millis(1500), "took {took:?} to stop");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
