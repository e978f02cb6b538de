//! Automatic framing: a camera that shows the whole object when the user gives none.

use mirrorbake_core::camera::Camera;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;

/// Looks at the bounding box centre from the front-right-above (+X, +Y, +Z), far enough that
/// the bounding sphere fills about 80 % of the vertical field of view.
pub fn auto_camera(mesh: &Mesh, fov_y_deg: f32) -> Camera {
    let (lo, hi) = mesh.bounds();
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let distance = radius / (fov_y_deg.to_radians() * 0.5 * 0.8).sin().max(1e-3);
    let dir = Vec3::new(0.5, 0.35, 0.8).normalize();
    Camera { origin: centre + distance * dir, target: centre, up: Vec3::Y, fov_y_deg }
}
