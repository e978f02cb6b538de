//! `GpuError`: every way the GPU renderer can fail, as a message naming what was asked for and
//! what the device offered. No path that depends on the machine (adapter, limits, device loss,
//! windows) panics or unwraps.

use mirrorbake_core::{camera::CameraError, mode::Mode};

/// Why the GPU renderer could not do what was asked.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found for backends {backends} ({hint})")]
    NoAdapter { backends: String, hint: String },
    #[error("WGPU_ADAPTER_NAME={wanted} matches no adapter; available: {available}")]
    AdapterNotFound { wanted: String, available: String },
    #[error("could not open a device on adapter '{adapter}': {reason}")]
    RequestDevice { adapter: String, reason: String },
    #[error("table of {bytes} bytes exceeds this device's max_storage_buffer_binding_size of {limit} bytes (adapter '{adapter}')")]
    TableTooLarge { bytes: u64, limit: u64, adapter: String },
    #[error("{what} of {bytes} bytes exceeds this device's max_storage_buffer_binding_size of {limit} bytes (adapter '{adapter}'): bake on the CPU, or in shards (--vertices)")]
    MeshTooLarge { what: String, bytes: u64, limit: u64, adapter: String },
    #[error("table does not belong to mesh '{mesh}': {reason}")]
    TableMismatch { mesh: String, reason: String },
    #[error("direction masks do not fit this mesh: {0}")]
    Masks(String),
    #[error("mode {mode} needs a baked table{hint}, but the renderer was created without one", mode = .0, hint = no_table_hint(*.0))]
    NoTable(Mode),
    #[error("mode {0} needs exit directions, but this is a flag-only table (it can only drive hybrid): bake with --preset paper or compact")]
    FlagOnly(Mode),
    #[error("mode {0} is not implemented on the GPU (use the CPU renderer)")]
    UnsupportedMode(Mode),
    #[error("environment map {width}×{height} exceeds this device's max_texture_dimension_2d of {limit}")]
    EnvTooLarge { width: usize, height: usize, limit: u32 },
    #[error("image {width}×{height} exceeds this device's limits ({reason})")]
    ImageTooLarge { width: u32, height: u32, reason: String },
    #[error("the table was baked with K = {table}, but the render asks for K = {view}: bake again with --max-bounces {view}")]
    BounceMismatch { table: u8, view: u8 },
    #[error("spp must be at least 1 and at most 65536 (got {0})")]
    Spp(u32),
    #[error("bad camera: {0}")]
    Camera(#[from] CameraError),
    #[error("the GPU device was lost: {0}")]
    DeviceLost(String),
    #[error("GPU validation error: {0}")]
    Validation(String),
    #[error("waiting for the GPU failed: {0}")]
    Poll(String),
    #[error("reading the image back from the GPU failed: {0}")]
    Readback(String),
    #[error("could not create the window or its surface: {0}")]
    Window(String),
    #[error("surface error: {0}")]
    Surface(String),
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    #[error("bad viewer option: {0}")]
    BadOption(String),
    #[error(transparent)]
    Bake(#[from] mirrorbake_bake::BakeError),
}

/// What else serves a mode that needs a table: hybrid runs on direction masks alone.
fn no_table_hint(mode: Mode) -> &'static str {
    if mode == Mode::Hybrid {
        " or direction masks (GpuRenderer::set_direction_masks)"
    } else {
        ""
    }
}
