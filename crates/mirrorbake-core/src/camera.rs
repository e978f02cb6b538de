//! The pinhole camera of SPEC "Camera": origin, target, up and the vertical field of view;
//! pixel (0, 0) at the top-left; `d = normalize(f + sx r + sy u)`.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// A camera as the user gives it. Validate with [`Camera::try_build`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub origin: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

/// Why a camera was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraError {
    #[error("camera origin equals its target ({0:?}): there is no view direction")]
    OriginIsTarget([f32; 3]),
    #[error("camera up {up:?} is parallel to the view direction {forward:?}")]
    UpParallel { up: [f32; 3], forward: [f32; 3] },
    #[error("field of view {0}° must lie strictly between 0° and 180°")]
    BadFov(f32),
    #[error("camera has a non-finite component")]
    NonFinite,
    #[error("image size {0}×{1} must be at least 1×1")]
    EmptyImage(u32, u32),
}

/// A camera ready to generate rays for one image size.
#[derive(Clone, Copy, Debug)]
pub struct CameraRays {
    pub origin: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    tan_half: f32,
    aspect: f32,
    width: f32,
    height: f32,
}

impl Camera {
    /// # Errors
    /// A [`CameraError`] when the camera or the image size cannot define rays.
    pub fn try_build(&self, width: u32, height: u32) -> Result<CameraRays, CameraError> {
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage(width, height));
        }
        if !(self.origin.is_finite() && self.target.is_finite() && self.up.is_finite() && self.fov_y_deg.is_finite()) {
            return Err(CameraError::NonFinite);
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(CameraError::BadFov(self.fov_y_deg));
        }
        let forward = (self.target - self.origin).try_normalize().ok_or(CameraError::OriginIsTarget(self.origin.to_array()))?;
        let right = forward.cross(self.up);
        if right.length() < 1e-6 * self.up.length().max(1e-30) || self.up.length_squared() == 0.0 {
            return Err(CameraError::UpParallel { up: self.up.to_array(), forward: forward.to_array() });
        }
        let right = right.normalize();
        let up = right.cross(forward);
        Ok(CameraRays {
            origin: self.origin,
            forward,
            right,
            up,
            tan_half: (self.fov_y_deg.to_radians() * 0.5).tan(),
            aspect: width as f32 / height as f32,
            width: width as f32,
            height: height as f32,
        })
    }
}

impl CameraRays {
    /// Unit direction through continuous pixel position (px, py); (0.5, 0.5) is pixel (0, 0)'s centre.
    #[inline]
    pub fn direction(&self, px: f32, py: f32) -> Vec3 {
        let sx = (2.0 * px / self.width - 1.0) * self.tan_half * self.aspect;
        let sy = (1.0 - 2.0 * py / self.height) * self.tan_half;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }

    /// Continuous pixel position a world point projects to, or `None` behind the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let v = p - self.origin;
        let z = v.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let sx = v.dot(self.right) / z;
        let sy = v.dot(self.up) / z;
        let px = (sx / (self.tan_half * self.aspect) + 1.0) * 0.5 * self.width;
        let py = (1.0 - sy / self.tan_half) * 0.5 * self.height;
        Some((px, py))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn front() -> Camera {
        Camera { origin: Vec3::new(0.0, 0.0, 5.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 90.0 }
    }

    #[test]
    fn plus_x_is_on_the_right_looking_down_minus_z() {
        let rays = front().try_build(100, 50).unwrap();
        let right_edge = rays.direction(100.0, 25.0);
        assert!(right_edge.x > 0.0);
        let top = rays.direction(50.0, 0.0);
        assert!(top.y > 0.0);
        let centre = rays.direction(50.0, 25.0);
        assert!((centre - Vec3::NEG_Z).length() < 1e-6);
        // fov 90° vertical: the top edge centre is 45° up; width 2 × height so the right edge is at tan = 2.
        assert!((top.y / -top.z - 1.0).abs() < 1e-5);
        assert!((right_edge.x / -right_edge.z - 2.0).abs() < 1e-5);
    }

    #[test]
    fn project_inverts_direction() {
        let rays = front().try_build(64, 48).unwrap();
        let d = rays.direction(10.25, 30.5);
        let (px, py) = rays.project(rays.origin + 3.0 * d).unwrap();
        assert!((px - 10.25).abs() < 1e-3 && (py - 30.5).abs() < 1e-3);
    }

    #[test]
    fn bad_cameras_are_refused() {
        let mut c = front();
        c.target = c.origin;
        assert!(matches!(c.try_build(8, 8), Err(CameraError::OriginIsTarget(_))));
        let mut c = front();
        c.up = Vec3::Z;
        assert!(matches!(c.try_build(8, 8), Err(CameraError::UpParallel { .. })));
        assert!(matches!(front().try_build(0, 8), Err(CameraError::EmptyImage(0, 8))));
        let mut c = front();
        c.fov_y_deg = 180.0;
        assert!(matches!(c.try_build(8, 8), Err(CameraError::BadFov(_))));
    }
}
