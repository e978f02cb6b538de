//! # mirrorbake-core
//!
//! The conventions every mirrorbake renderer follows (`../shared/SPEC.md`, "Conventions") and
//! the self-reflection tables of Nakatani et al. 2006: sample and exit-direction grids, per-vertex
//! frames, the environment-map and camera conventions, the table file format and its lookup.
//! Nothing here traces rays or touches files other than tables (and [`output`], the crash-safe
//! writer every command writes through); it is the shared vocabulary of
//! the bake, the CPU and GPU renderers.
//!
//! ```
//! use mirrorbake_core::{dirs::SampleLayout, frame::Frame, glam::Vec3};
//! // The 4 nearest sample rays of a view direction, in the frame of a vertex with normal +Y.
//! let frame = Frame::from_normal(Vec3::Y);
//! let wo_local = frame.to_local(Vec3::new(0.3, 0.9, 0.1).normalize());
//! let corners = SampleLayout::PAPER.cell(wo_local);
//! let total: f32 = corners.iter().map(|(_, w)| w).sum();
//! assert!((total - 1.0).abs() < 1e-5);
//! ```

pub mod camera;
pub mod dirs;
pub mod env;
pub mod frame;
pub mod image;
pub mod limits;
pub mod material;
pub mod mesh;
pub mod mode;
pub mod output;
pub mod scalar;
pub mod table;
pub mod view;
pub mod visibility;

pub use glam;
