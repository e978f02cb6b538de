//! # mirrorbake-gpu
//!
//! The GPU renderer of mirrorbake (wgpu): every mode of SPEC "Modes every renderer offers" —
//! `envmap`, `table-vertex`, `table-pixel`, and `hybrid` and `raytrace` ray tracing in compute
//! passes through a BVH (`hybrid.rs`) — headless, in an interactive viewer (feature `viewer`),
//! a frame-time benchmark, and the bake itself in compute passes (`bake.rs`, `bake --gpu`). The shaders mirror mirrorbake-core's conventions, lookup and
//! mirror paths (`src/shaders/common.wgsl`, `table_lookup.wgsl`, `trace.wgsl`); tests pin them
//! to the CPU.
//!
//! ```no_run
//! use mirrorbake_core::{camera::Camera, env::EnvMap, glam::Vec3, mesh::Mesh, mode::Mode, view::View};
//! let mesh = Mesh::new("tri", vec![Vec3::ZERO, Vec3::X, Vec3::Y], None, vec![[0, 1, 2]]).unwrap();
//! let env = EnvMap::new("grey", 4, 2, vec![Vec3::splat(0.5); 8]).unwrap();
//! let renderer = mirrorbake_gpu::GpuRenderer::new(&mesh, None, &env)?;
//! let camera = Camera { origin: Vec3::new(0.3, 0.3, 2.0), target: Vec3::new(0.3, 0.3, 0.0), up: Vec3::Y, fov_y_deg: 45.0 };
//! let view = View { camera, width: 128, height: 128, spp: 4, max_bounces: 8, exposure: 0.0, env_rotate_deg: 0.0 };
//! let image = renderer.render(Mode::Envmap, &view)?;
//! assert_eq!(image.pixels.len(), 128 * 128);
//! # Ok::<(), mirrorbake_gpu::GpuError>(())
//! ```

pub mod bake;
pub mod bench;
pub mod bvh;
pub mod context;
pub mod error;
pub mod headless;
pub mod hybrid;
pub mod renderer;
pub mod shaders;
pub mod uniforms;
#[cfg(feature = "viewer")]
pub mod viewer;

pub use bench::{bench, bench_with, framing_camera, BenchRow};
pub use context::{adapter_info, GpuContext};
pub use error::GpuError;
pub use hybrid::TraceCounts;
pub use renderer::{DrawTarget, GpuRenderer, SceneStats, GPU_MODES};
#[cfg(feature = "viewer")]
pub use viewer::{run_viewer, ViewerOptions};
