//! The largest inputs mirrorbake accepts (`docs/hostile-input.md`, "Limits"): checked before
//! any allocation sized by a file's header, so a header that lies ("2^40 vertices" in 200
//! bytes, "10^6 × 10^6 pixels") is a clear error, not an abort or gigabytes of memory.
//! Process-wide, set once by the CLI's `--max-image-pixels`, `--max-mesh-vertices`,
//! `--max-mesh-triangles` and `--max-table-samples`; each check names the flag that raises it.

use std::sync::atomic::{AtomicU64, Ordering};

/// The limits, all counts (not bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Pixels of an image (environment map, mask, compared image): width × height.
    pub max_image_pixels: u64,
    /// Vertices of a mesh.
    pub max_mesh_vertices: u64,
    /// Triangles of a mesh.
    pub max_mesh_triangles: u64,
    /// Samples of a table: vertices × samples per vertex (3 bytes each in memory).
    pub max_table_samples: u64,
}

impl Limits {
    /// 16384 × 8192 pixels (a 16k environment map, 1.5 GiB as f32 RGB); 2^25 vertices and
    /// 2^26 triangles; 2^29 table samples (2 M vertices at the paper's 257, 1.5 GiB).
    pub const DEFAULT: Limits = Limits { max_image_pixels: 1 << 27, max_mesh_vertices: 1 << 25, max_mesh_triangles: 1 << 26, max_table_samples: 1 << 29 };
}

impl Default for Limits {
    fn default() -> Limits {
        Limits::DEFAULT
    }
}

static IMAGE_PIXELS: AtomicU64 = AtomicU64::new(Limits::DEFAULT.max_image_pixels);
static MESH_VERTICES: AtomicU64 = AtomicU64::new(Limits::DEFAULT.max_mesh_vertices);
static MESH_TRIANGLES: AtomicU64 = AtomicU64::new(Limits::DEFAULT.max_mesh_triangles);
static TABLE_SAMPLES: AtomicU64 = AtomicU64::new(Limits::DEFAULT.max_table_samples);

/// Sets the process-wide limits.
pub fn set(limits: Limits) {
    IMAGE_PIXELS.store(limits.max_image_pixels, Ordering::Relaxed);
    MESH_VERTICES.store(limits.max_mesh_vertices, Ordering::Relaxed);
    MESH_TRIANGLES.store(limits.max_mesh_triangles, Ordering::Relaxed);
    TABLE_SAMPLES.store(limits.max_table_samples, Ordering::Relaxed);
}

/// The process-wide limits ([`Limits::DEFAULT`] unless [`set`]).
pub fn get() -> Limits {
    Limits {
        max_image_pixels: IMAGE_PIXELS.load(Ordering::Relaxed),
        max_mesh_vertices: MESH_VERTICES.load(Ordering::Relaxed),
        max_mesh_triangles: MESH_TRIANGLES.load(Ordering::Relaxed),
        max_table_samples: TABLE_SAMPLES.load(Ordering::Relaxed),
    }
}

/// `Err` with a message naming the flag when `width × height` exceeds the image limit.
///
/// # Errors
/// The message, e.g. "1000000 × 1000000 pixels exceed the limit of 134217728 (--max-image-pixels)".
pub fn check_image(width: u64, height: u64) -> Result<(), String> {
    let max = get().max_image_pixels;
    match width.checked_mul(height) {
        Some(n) if n <= max => Ok(()),
        _ => Err(format!("{width} × {height} pixels exceed the limit of {max} (--max-image-pixels raises it)")),
    }
}

/// `Err` naming the flag when a mesh has more vertices or triangles than the limits.
///
/// # Errors
/// The message.
pub fn check_mesh(vertices: u64, triangles: u64) -> Result<(), String> {
    let l = get();
    if vertices > l.max_mesh_vertices {
        return Err(format!("{vertices} vertices exceed the limit of {} (--max-mesh-vertices raises it)", l.max_mesh_vertices));
    }
    if triangles > l.max_mesh_triangles {
        return Err(format!("{triangles} triangles exceed the limit of {} (--max-mesh-triangles raises it)", l.max_mesh_triangles));
    }
    Ok(())
}

/// `Err` naming the flag when a table has more samples than the limit.
///
/// # Errors
/// The message.
pub fn check_table(samples: u64) -> Result<(), String> {
    let max = get().max_table_samples;
    if samples > max {
        return Err(format!("{samples} samples exceed the limit of {max} (--max-table-samples raises it)"));
    }
    Ok(())
}
