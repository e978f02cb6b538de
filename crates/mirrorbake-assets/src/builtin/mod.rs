//! Meshes mirrorbake carries itself, so it works without `../shared` (SPEC "Data"): the Utah
//! teapot of the paper, and closed-form test scenes (a sphere, two parallel mirrors, a corner
//! reflector) whose reflections other crates check against exact answers.
//!
//! | name | what |
//! | --- | --- |
//! | `teapot` | [`teapot::teapot`]: Newell's teapot, 12,802 vertices, largest extent 2.0, centred, spout +X |
//! | `teapot:SEGMENTS` | the same patches at SEGMENTS per patch edge (2..=400): about 32 · SEGMENTS² vertices, for big test meshes (`load_mesh`) |
//! | `sphere` | [`sphere::sphere`]: icosphere, radius 1, centre at the origin, exact radial normals |
//! | `mirrors` | [`mirrors::mirrors`]: squares at y = 0 (facing +Y) and y = 1 (facing −Y), side 10 |
//! | `corner` | [`mirrors::corner`]: three perpendicular squares of side 4 in the positive octant |

pub mod mirrors;
pub mod sphere;
pub mod teapot;
mod teapot_data;

use mirrorbake_core::mesh::Mesh;

/// The names [`builtin_mesh`] knows, in the order a listing should show them.
pub const BUILTIN_MESHES: &[&str] = &["teapot", "sphere", "mirrors", "corner"];

/// The built-in mesh called `name` (see [`BUILTIN_MESHES`]), or `None` if there is none.
/// Names are matched exactly (lower case).
pub fn builtin_mesh(name: &str) -> Option<Mesh> {
    match name {
        "teapot" => Some(teapot::teapot()),
        "sphere" => Some(sphere::sphere()),
        "mirrors" => Some(mirrors::mirrors()),
        "corner" => Some(mirrors::corner()),
        _ => None,
    }
}
