//! An orbit camera about a target, +Y up: left drag orbits, the wheel zooms, right or middle
//! drag pans. Until the user moves it, it returns the camera it was made from unchanged (so a
//! screenshot matches a headless render of the same view bit for bit in its rays).

use glam::Vec3;
use mirrorbake_core::camera::Camera;

/// Radians per pixel of drag.
const ORBIT_RAD_PER_PX: f32 = 0.008;
/// Distance factor per wheel line.
const ZOOM_PER_LINE: f32 = 0.9;

#[derive(Clone, Copy, Debug)]
pub struct Orbit {
    initial: Camera,
    moved: bool,
    target: Vec3,
    distance: f32,
    yaw: f32,
    pitch: f32,
    fov_y_deg: f32,
}

impl Orbit {
    pub fn new(camera: Camera) -> Orbit {
        let offset = camera.origin - camera.target;
        let distance = offset.length().max(1e-4);
        let yaw = offset.x.atan2(offset.z);
        let pitch = (offset.y / distance).clamp(-1.0, 1.0).asin();
        Orbit { initial: camera, moved: false, target: camera.target, distance, yaw, pitch, fov_y_deg: camera.fov_y_deg }
    }

    pub fn camera(&self) -> Camera {
        if !self.moved {
            return self.initial;
        }
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let origin = self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy);
        Camera { origin, target: self.target, up: Vec3::Y, fov_y_deg: self.fov_y_deg }
    }

    /// Orbits by a drag of (dx, dy) pixels.
    pub fn rotate(&mut self, dx: f32, dy: f32) {
        self.moved = true;
        self.yaw -= dx * ORBIT_RAD_PER_PX;
        // Stay off the poles, where +Y up is parallel to the view
        self.pitch = (self.pitch + dy * ORBIT_RAD_PER_PX).clamp(-1.5, 1.5);
    }

    /// Zooms by `lines` wheel lines (positive: closer).
    pub fn zoom(&mut self, lines: f32) {
        self.moved = true;
        self.distance = (self.distance * ZOOM_PER_LINE.powf(lines)).max(1e-3);
    }

    /// Pans by a drag of (dx, dy) pixels in a window `height` pixels tall: the point under the
    /// cursor stays under it at the target's depth.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let cam = self.camera();
        let forward = (cam.target - cam.origin).normalize_or(Vec3::NEG_Z);
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let per_px = 2.0 * self.distance * (self.fov_y_deg.to_radians() * 0.5).tan() / height.max(1.0);
        self.moved = true;
        self.target += (-dx * right + dy * up) * per_px;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unmoved_orbit_returns_its_camera_and_moved_orbit_keeps_distance() {
        let cam = Camera { origin: Vec3::new(1.0, 2.0, 3.0), target: Vec3::new(0.0, 0.5, 0.0), up: Vec3::Y, fov_y_deg: 40.0 };
        let mut o = Orbit::new(cam);
        assert_eq!(o.camera(), cam);
        o.rotate(0.0, 0.0);
        let c = o.camera();
        assert!((c.origin - cam.origin).length() < 1e-4, "{:?}", c.origin);
        o.rotate(100.0, 30.0);
        let c = o.camera();
        assert!(((c.origin - c.target).length() - (cam.origin - cam.target).length()).abs() < 1e-4);
        o.zoom(1.0);
        assert!((o.camera().origin - o.camera().target).length() < (cam.origin - cam.target).length());
        let before = o.camera().target;
        o.pan(10.0, 0.0, 100.0);
        assert!((o.camera().target - before).length() > 0.0);
    }
}
