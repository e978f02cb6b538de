//! The viewer under a virtual X server: it renders a few frames of a view, writes a screenshot
//! and exits; the screenshot matches the headless render of the same view (≥ 30 dB on the 8-bit
//! images; the surface's sRGB encoding and 8-bit rounding are the only differences expected), in
//! the split view with hybrid on the right.
#![cfg(feature = "viewer")]

mod common;

use mirrorbake_core::{image::RgbImage, mode::Mode};
use mirrorbake_gpu::{run_viewer, GpuError, ViewerOptions};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn skip_or_fail(test: &str, reason: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{test}: CI=true but {reason}");
    }
    eprintln!("SKIP {test}: {reason}");
}

/// Our own Xvfb on a free display; killed (by its pid) on drop.
struct Xvfb(Child);
impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start_xvfb() -> Option<(Xvfb, String)> {
    let exe = ["/usr/bin/Xvfb", "/usr/local/bin/Xvfb"].into_iter().find(|p| Path::new(p).exists())?;
    for n in 93..160 {
        if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() || Path::new(&format!("/tmp/.X{n}-lock")).exists() {
            continue;
        }
        let display = format!(":{n}");
        let child = Command::new(exe)
            .args([display.as_str(), "-screen", "0", "640x480x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let x = Xvfb(child);
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
                return Some((x, display));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        return None;
    }
    None
}

#[test]
fn viewer_screenshot_matches_headless_render() {
    const TEST: &str = "viewer_screenshot_matches_headless_render";
    let Some((_xvfb, display)) = start_xvfb() else {
        return skip_or_fail(TEST, "Xvfb could not be started (apt-get install xvfb)");
    };
    // SAFETY: this test binary has this one test; nothing else reads the environment concurrently
    std::env::set_var("DISPLAY", &display);
    std::env::remove_var("WAYLAND_DISPLAY");

    let mesh = common::two_spheres();
    let table = common::synthetic_table(&mesh);
    let env = common::test_env(256);
    let view = common::test_view(&mesh, 128, 128, 1);
    let shot = common::output_dir().join(format!("viewer-screenshot-{}.png", std::process::id()));
    let _ = std::fs::remove_file(&shot);
    let options = ViewerOptions {
        view: Some(view),
        // Split: envmap on the left, hybrid on the right (its raster, trace and composite passes
        // scissored to the right half of a surface-format target)
        mode: Some(Mode::Hybrid),
        show_panel: false,
        split: true,
        screenshot: Some((shot.clone(), 3)),
        title: "mirrorbake test".into(),
        material: Default::default(),
        load_mesh: None,
    };
    match run_viewer(mesh.clone(), Some(table.clone()), vec![("test".into(), env.clone())], options) {
        Ok(()) => {}
        Err(e @ (GpuError::NoAdapter { .. } | GpuError::AdapterNotFound { .. })) => return skip_or_fail(TEST, &e.to_string()),
        Err(e) => panic!("{TEST}: {e}"),
    }

    // The screenshot, and the headless render at the window's actual size
    let png = image::open(&shot).expect("screenshot written").to_rgb8();
    let (w, h) = png.dimensions();
    let _ = std::fs::remove_file(&shot);
    let Some(renderer) = common::renderer_or_skip(TEST, &mesh, Some(&table), &env) else {
        return;
    };
    let mut headless_view = view;
    headless_view.width = w;
    headless_view.height = h;
    let left = renderer.render(Mode::Envmap, &headless_view).expect("render envmap");
    let mut headless = renderer.render(Mode::Hybrid, &headless_view).expect("render hybrid");
    let half = (w / 2) as usize;
    for (i, p) in headless.pixels.iter_mut().enumerate() {
        if i % w as usize >= half {
            continue;
        }
        *p = left.pixels[i];
    }
    let decode = |bytes: &[u8]| RgbImage {
        width: w,
        height: h,
        pixels: bytes.chunks_exact(3).map(|c| mirrorbake_core::glam::Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0).collect(),
    };
    let shot_img = decode(png.as_raw());
    let headless_img = decode(&headless.to_srgb8(view.exposure));
    let db = common::psnr_db(&shot_img, &headless_img, None, 0.0);
    let pass = db >= 30.0;
    println!("{TEST}: {w}×{h}, PSNR {db:.1} dB on 8-bit sRGB: {}", if pass { "PASS" } else { "FAIL" });
    if !pass {
        common::write_failure_images(TEST, &shot_img, &headless_img);
    }
    assert!(pass, "screenshot vs headless: {db:.1} dB < 30 dB");
}
