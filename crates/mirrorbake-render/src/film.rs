//! The pixel loop: stratified camera samples per pixel (box filter), primary visibility through
//! the BVH, and the mode's shader for samples that hit the object. Rows in parallel with rayon;
//! every pixel depends only on its own samples, so images are identical at any thread count.

use crate::modes::{Shading, SurfaceHit};
use crate::scene::RowProgress;
use mirrorbake_core::camera::CameraRays;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::image::RgbImage;
use mirrorbake_core::view::View;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Work counters a shader adds to.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counts {
    pub object_samples: u64,
    pub secondary_rays: u64,
    pub traced_samples: u64,
    /// Hybrid audits: untraced samples that would have reflected on the object.
    pub missed_samples: u64,
}

impl std::ops::AddAssign for Counts {
    fn add_assign(&mut self, o: Counts) {
        self.object_samples += o.object_samples;
        self.secondary_rays += o.secondary_rays;
        self.traced_samples += o.traced_samples;
        self.missed_samples += o.missed_samples;
    }
}

/// A mode's per-sample shading of a camera ray that hit the object.
pub trait PixelShader: Sync {
    fn shade(&self, hit: &SurfaceHit, counts: &mut Counts) -> Vec3;
}

pub fn render_film(
    shading: &Shading,
    shader: &dyn PixelShader,
    rays: &CameraRays,
    view: &View,
    threads: Option<usize>,
    progress: Option<&RowProgress>,
) -> (RgbImage, Vec<f32>, Counts) {
    let (w, h) = (view.width, view.height);
    let offsets = View::pixel_offsets(view.spp);
    let inv_spp = 1.0 / offsets.len() as f32;
    let rows_done = AtomicU32::new(0);
    let render_row = |y: u32| -> (Vec<Vec3>, Vec<f32>, Counts) {
        let mut counts = Counts::default();
        let mut row = Vec::with_capacity(w as usize);
        let mut mask = Vec::with_capacity(w as usize);
        for x in 0..w {
            let mut sum = Vec3::ZERO;
            let mut covered = 0u32;
            for &(ox, oy) in &offsets {
                let d = rays.direction(x as f32 + ox, y as f32 + oy);
                match shading.primary_hit(rays.origin, d) {
                    Some(hit) => {
                        covered += 1;
                        counts.object_samples += 1;
                        sum += shader.shade(&hit, &mut counts);
                    }
                    None => sum += shading.env.radiance(d),
                }
            }
            row.push(sum * inv_spp);
            mask.push(covered as f32 * inv_spp);
        }
        let done = rows_done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(p) = progress {
            p(done, h);
        }
        (row, mask, counts)
    };
    let rows: Vec<(Vec<Vec3>, Vec<f32>, Counts)> = match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map(|pool| pool.install(|| (0..h).into_par_iter().map(render_row).collect()))
            .unwrap_or_else(|_| (0..h).map(render_row).collect()),
        None => (0..h).into_par_iter().map(render_row).collect(),
    };
    let mut image = RgbImage::new(w, h);
    let mut mask = Vec::with_capacity((w * h) as usize);
    let mut counts = Counts::default();
    image.pixels.clear();
    for (row, m, c) in rows {
        image.pixels.extend(row);
        mask.extend(m);
        counts += c;
    }
    (image, mask, counts)
}
