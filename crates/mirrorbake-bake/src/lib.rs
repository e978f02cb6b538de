//! # mirrorbake-bake
//!
//! The precomputation of Nakatani et al. 2006 (paper 2.1): a BVH over the mesh and, for every
//! vertex, where each of its sample rays leaves the object after bouncing on it.
//!
//! ```
//! use mirrorbake_bake::{bake, BakeOptions};
//! use mirrorbake_core::{glam::Vec3, mesh::Mesh, table::BakeParams};
//! // A single triangle never reflects on itself: every sample has k = 1.
//! let mesh = Mesh::new("tri", vec![Vec3::ZERO, Vec3::X, Vec3::Y], None, vec![[0, 1, 2]]).unwrap();
//! let out = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap();
//! assert!(out.table.k.iter().all(|&k| k == 1));
//! println!("{}", out.report);
//! ```

pub mod bake;
pub mod bvh;
pub mod first_hit;
pub mod later;
pub mod report;
pub mod trace;
pub mod visibility;

pub use bake::{bake, bake_shard, check_memory, check_params, dense_header, BakeError, BakeOptions, BakeOutput, ProgressFn, ShardOutput};
pub use bvh::{Bvh, Hit};
pub use mirrorbake_core::table::{merge, MergeError, Shard};
pub use report::BakeReport;
pub use trace::{PathEnd, SurfacePoint, Tracer};
