//! # mirrorbake-assets
//!
//! mirrorbake's inputs and outputs (SPEC "Conventions" and "Data"):
//! - meshes: [`load_mesh`] reads OBJ, PLY (ASCII/binary), STL (ASCII/binary) and glTF/GLB into a
//!   validated [`Mesh`](mirrorbake_core::mesh::Mesh), or returns a built-in ([`BUILTIN_MESHES`]:
//!   the paper's 12,801-vertex Utah teapot, a sphere, parallel mirrors, a corner reflector);
//! - environment maps: [`load_env`] reads EXR, Radiance HDR and sRGB PNG/JPEG equirectangular maps,
//!   or decodes an embedded one ([`BUILTIN_ENVS`], default [`DEFAULT_ENV`]);
//! - baked objects: [`baked_glb`] writes a mesh with its table as one GLB (the
//!   `MIRRORBAKE_self_reflection` glTF extension, `docs/gltf-extension.md`) and reads it back;
//! - scene files: [`scene_file::SceneFile`] reads a `--scene` JSON or TOML file and resolves
//!   the [`View`](mirrorbake_core::view::View) it describes, checked;
//! - images: [`read_image`], [`read_mask`], [`write_image`] (PNG tone-mapped, EXR linear), all
//!   writes atomic.
//!
//! Every failure is an [`AssetError`] whose message begins with the file it is about.
//!
//! ```
//! let teapot = mirrorbake_assets::load_mesh("teapot").unwrap();
//! println!("teapot: {} vertices", teapot.vertex_count());
//! assert_eq!(teapot.vertex_count(), 12_802); // 12,801 unique positions + one split at the handle
//! ```

pub mod baked_glb;
pub mod builtin;
pub mod env_image;
pub mod error;
pub mod image_io;
pub mod mesh;
pub mod scene_file;

pub use builtin::{builtin_mesh, BUILTIN_MESHES};
pub use env_image::{builtin_env, load_env, BUILTIN_ENVS, DEFAULT_ENV};
pub use error::AssetError;
pub use image_io::{read_image, read_mask, write_image, write_mask_png, write_png_rgb8};
pub use mesh::{load_mesh, MESH_EXTENSIONS};
