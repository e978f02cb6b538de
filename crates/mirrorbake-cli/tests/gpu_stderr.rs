//! Honest stderr (issue 13): a GPU render that succeeds prints no `error:` line. Without a
//! Wayland session (no `WAYLAND_DISPLAY`, no `XDG_RUNTIME_DIR`, as in CI and over ssh), Mesa's
//! device-select Vulkan layer used to print `error: XDG_RUNTIME_DIR is invalid or not set in
//! the environment.` twice (`mirrorbake_gpu::context::create_instance` has the why). Runs on
//! whatever adapter the environment picks (lavapipe in CI, `.ci/run`); with none it skips,
//! except under `CI=true`, where it fails.

use std::process::Command;

#[test]
fn a_successful_gpu_render_prints_no_error_line() {
    let dir = tempfile::tempdir().unwrap();
    for mode in ["envmap", "hybrid"] {
        let o = Command::new(env!("CARGO_BIN_EXE_mirrorbake"))
            .current_dir(dir.path())
            .args(["render", "corner", "--gpu", "--mode", mode, "--size", "32x32", "-o", "g.png"])
            .env_remove("XDG_RUNTIME_DIR")
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("NODEVICE_SELECT")
            .env("NO_COLOR", "1")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{mode}: exit {:?}\n{err}", o.status);
        if err.contains("GPU render unavailable") {
            assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true but no GPU adapter:\n{err}");
            eprintln!("skipped: no GPU adapter here ({})", err.trim());
            return;
        }
        assert!(err.contains("on the GPU"), "{mode}: did not render on the GPU:\n{err}");
        let bad: Vec<&str> = err.lines().filter(|l| l.trim_start().to_lowercase().starts_with("error")).collect();
        assert!(bad.is_empty(), "{mode}: a successful GPU render printed {bad:?}\nfull stderr:\n{err}");
    }
}
