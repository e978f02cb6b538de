//! # mirrorbake-render
//!
//! The CPU renderer: every mode of SPEC "Modes every renderer offers" (`envmap`,
//! `table-vertex`, `table-pixel`, `raytrace`, `hybrid`), image comparison against the
//! ray-traced truth, and the figures of reports.
//!
//! ```
//! use mirrorbake_core::{camera::Camera, env::EnvMap, glam::Vec3, mesh::Mesh, mode::Mode, view::View};
//! use mirrorbake_render::Scene;
//! // One triangle under a constant white sky renders white where it is seen.
//! let mesh = Mesh::new("tri", vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)], None, vec![[0, 1, 2]]).unwrap();
//! let env = EnvMap::new("white", 8, 4, vec![Vec3::ONE; 32]).unwrap();
//! let scene = Scene::new(mesh, None, env).unwrap();
//! let camera = Camera { origin: Vec3::new(0.0, 0.0, 3.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 40.0 };
//! let view = View { camera, width: 16, height: 16, spp: 1, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 };
//! let out = scene.render(Mode::Envmap, &view).unwrap();
//! assert!((out.image.get(8, 8) - Vec3::ONE).length() < 1e-5 && out.mask[8 * 16 + 8] == 1.0);
//! ```

pub mod compare;
pub mod figure;
pub mod film;
pub mod framing;
pub mod modes;
pub mod plot;
pub mod scene;

pub use framing::auto_camera;
pub use scene::{RenderError, RenderOutput, RenderStats, RowProgress, Scene, VertexInterp};
