//! A scene: the mesh with its BVH, its table when there is one, and the environment. Rendering
//! a [`View`] in a [`Mode`] gives an image, a coverage mask and statistics.

use crate::film::{render_film, PixelShader};
use crate::modes::{self, Shading};
use mirrorbake_bake::{Bvh, Tracer};
use mirrorbake_core::camera::CameraError;
use mirrorbake_core::env::EnvMap;
use mirrorbake_core::image::RgbImage;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::table::{BakedMesh, Table, TableError};
use mirrorbake_core::view::View;
use mirrorbake_core::visibility::DirectionMasks;
use std::sync::Arc;
use std::time::Instant;

/// Why a render could not run.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("mode {0} needs a baked table, and this scene has none")]
    NoTable(Mode),
    #[error("{name}: the table was baked with K = {table}, but the render asks for K = {view}: bake again with --max-bounces {view}")]
    BounceMismatch { name: String, table: u8, view: u8 },
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("spp must be at least 1 and at most 65536 (got {0})")]
    Spp(u32),
    #[error("max bounces must be at least 1")]
    ZeroBounces,
    #[error("mode {0} needs exit directions, but this is a flag-only table (it can only drive hybrid): bake with --preset paper or compact")]
    FlagOnly(Mode),
    #[error("the chained-table experiment renders the mirror only (material {0})")]
    ChainMaterial(mirrorbake_core::material::Material),
}

/// Per-render counts: how much work each mode did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RenderStats {
    pub mode: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub render_ms: f64,
    /// Camera samples that hit the object.
    pub object_samples: u64,
    /// Secondary rays traced (raytrace, hybrid).
    pub secondary_rays: u64,
    /// Object samples that were ray traced (hybrid: the flagged share; raytrace: all).
    pub traced_samples: u64,
    /// Hybrid with [`Scene::audit_misses`]: untraced samples whose traced path has k ≥ 2 (or is
    /// trapped): what the flag missed. `None` when not audited.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub missed_samples: Option<u64>,
}

impl RenderStats {
    /// Share of the object's samples that were ray traced.
    pub fn traced_share(&self) -> f64 {
        self.traced_samples as f64 / self.object_samples.max(1) as f64
    }
}

pub struct RenderOutput {
    pub image: RgbImage,
    /// Per-pixel fraction of samples whose camera ray hit the object.
    pub mask: Vec<f32>,
    pub stats: RenderStats,
}

/// How `table-vertex` interpolates across a triangle (the paper leaves it open).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VertexInterp {
    /// Gouraud: the per-vertex radiance Σ_g W_g L(d_g), blended barycentrically.
    Radiance,
    /// The per-vertex exit direction, interpolated and looked up per pixel where the three
    /// vertices agree on one bounce count; Gouraud radiance elsewhere. The default: measured
    /// 2.3–7.5 dB closer to `raytrace` than `Radiance` (teapot × studio 19.1 vs 16.7 dB, teapot
    /// spout × city 22.9 vs 20.6, bunny × city 22.9 vs 15.3; 512², 16 spp).
    #[default]
    Direction,
}

/// What the table-flag hybrid is handed for masks it does not read.
static EMPTY_MASKS: DirectionMasks = DirectionMasks {
    index: Vec::new(),
    words: Vec::new(),
};

/// Progress callback: (rows done, rows in all).
pub type RowProgress = Arc<dyn Fn(u32, u32) + Send + Sync>;

pub struct Scene {
    mesh: Mesh,
    bvh: Bvh,
    baked: Option<BakedMesh>,
    env: EnvMap,
    pub vertex_interp: VertexInterp,
    /// Hybrid's direction masks, computed from the mesh on the first hybrid render (or given,
    /// from an exported GLB: [`Scene::set_direction_masks`]).
    masks: std::sync::OnceLock<DirectionMasks>,
    /// Hybrid: also trace every sample the flag leaves untraced and count those that would
    /// have reflected on the object ([`RenderStats::missed_samples`]); the image is unchanged.
    pub audit_misses: bool,
    /// Hybrid's flag: the conservative masks (the default), or round one's table flag.
    pub hybrid_flag: modes::hybrid::HybridFlag,
    /// The object's material (SPEC.md, "Metals"): the mirror by default.
    pub material: mirrorbake_core::material::Material,
    /// How `table-pixel` weighs a metal's later reflections (`table-vertex` uses F0^(k − 1)).
    pub later_bounces: modes::LaterBounces,
    pub progress: Option<RowProgress>,
    /// Worker threads; `None` uses all cores.
    pub threads: Option<usize>,
    /// Names the table in messages (its path, usually).
    table_name: String,
    /// Experimental: per-sample first-hit triangles. When set, `table-pixel` chains tables
    /// ([`modes::table_chain`]) instead of interpolating exit directions.
    pub first_hits: Option<Vec<u32>>,
}

impl Scene {
    /// # Errors
    /// [`RenderError::Table`] when `table` was baked from another mesh.
    pub fn new(mesh: Mesh, table: Option<Table>, env: EnvMap) -> Result<Scene, RenderError> {
        Scene::with_table_name(mesh, table, env, "table")
    }

    /// As [`Scene::new`]; `table_name` names the table in a mismatch error.
    pub fn with_table_name(
        mesh: Mesh,
        table: Option<Table>,
        env: EnvMap,
        table_name: &str,
    ) -> Result<Scene, RenderError> {
        let bvh = Bvh::build(&mesh);
        let masks = std::sync::OnceLock::new();
        if let Some(m) = table.as_ref().and_then(|t| t.masks.clone()) {
            masks.set(m).ok();
        }
        let baked = table
            .map(|t| BakedMesh::new(mesh.clone(), t, table_name))
            .transpose()?;
        Ok(Scene {
            mesh,
            bvh,
            baked,
            env,
            vertex_interp: VertexInterp::default(),
            masks,
            audit_misses: false,
            hybrid_flag: Default::default(),
            material: Default::default(),
            later_bounces: Default::default(),
            progress: None,
            threads: None,
            table_name: table_name.to_string(),
            first_hits: None,
        })
    }

    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }
    pub fn baked(&self) -> Option<&BakedMesh> {
        self.baked.as_ref()
    }
    pub fn env(&self) -> &EnvMap {
        &self.env
    }
    pub fn set_env(&mut self, env: EnvMap) {
        self.env = env;
    }

    /// Records the first-hit triangle of every table sample, switching `table-pixel` to chained
    /// tables (the experiment of [`modes::table_chain`]).
    pub fn enable_chained_tables(&mut self) {
        if let Some(b) = &self.baked {
            self.first_hits = Some(mirrorbake_bake::first_hit::first_hits(
                &self.tracer(),
                &b.table.header.params,
            ));
        }
    }
    /// Hybrid's direction masks (`mirrorbake_core::visibility`): the table's, or computed on
    /// first use.
    pub fn has_direction_masks(&self) -> bool {
        self.masks.get().is_some()
    }

    pub fn direction_masks(&self) -> &DirectionMasks {
        self.masks.get_or_init(|| {
            mirrorbake_bake::visibility::direction_masks(&self.mesh, &self.bvh, self.offset_scale())
        })
    }

    /// Uses `masks` (read from a file) instead of computing them.
    ///
    /// # Errors
    /// A message when they do not fit this mesh or are already set.
    pub fn set_direction_masks(&mut self, masks: DirectionMasks) -> Result<(), String> {
        masks.validate(self.mesh.triangles().len())?;
        self.masks
            .set(masks)
            .map_err(|_| "the direction masks are already set".to_string())
    }

    fn offset_scale(&self) -> f32 {
        self.baked
            .as_ref()
            .map(|b| b.table.header.params.offset_scale)
            .unwrap_or(mirrorbake_core::table::DEFAULT_OFFSET_SCALE)
    }

    pub fn tracer(&self) -> Tracer<'_> {
        Tracer::with_offset_scale(&self.mesh, &self.bvh, self.offset_scale())
    }

    /// Renders `view` in `mode`.
    ///
    /// # Errors
    /// A [`RenderError`] for a bad camera or image size, a table mode without a table, or a table
    /// baked for another K.
    pub fn render(&self, mode: Mode, view: &View) -> Result<RenderOutput, RenderError> {
        self.render_with(mode, view, self.material)
    }

    /// As [`Scene::render`] with `material` instead of [`Scene::material`] (a shared scene,
    /// rendered with several materials at once).
    ///
    /// # Errors
    /// As [`Scene::render`].
    pub fn render_with(&self, mode: Mode, view: &View, material: mirrorbake_core::material::Material) -> Result<RenderOutput, RenderError> {
        let start = Instant::now();
        let rays = view.camera.try_build(view.width, view.height)?;
        if view.spp == 0 || view.spp > 65_536 {
            return Err(RenderError::Spp(view.spp));
        }
        if view.max_bounces == 0 {
            return Err(RenderError::ZeroBounces);
        }
        // hybrid with the conservative flag reads no table
        let table_flag =
            mode == Mode::Hybrid && self.hybrid_flag != modes::hybrid::HybridFlag::Conservative;
        let baked = if (mode.needs_table() && mode != Mode::Hybrid) || table_flag {
            let b = self.baked.as_ref().ok_or(RenderError::NoTable(mode))?;
            if b.table.is_flag_only() && !table_flag {
                return Err(RenderError::FlagOnly(mode));
            }
            if b.table.header.params.max_bounces != view.max_bounces {
                return Err(RenderError::BounceMismatch {
                    name: self.table_name.clone(),
                    table: b.table.header.params.max_bounces,
                    view: view.max_bounces,
                });
            }
            Some(b)
        } else {
            None
        };
        let env = self.env.clone().with_rotation_deg(view.env_rotate_deg);
        let shading = Shading {
            tracer: self.tracer(),
            env: &env,
            baked,
            max_bounces: view.max_bounces,
            material,
            later: &self.later_bounces,
        };
        let shader: Box<dyn PixelShader + '_> = match mode {
            Mode::Envmap => Box::new(modes::envmap::Envmap { s: &shading }),
            Mode::Raytrace => Box::new(modes::raytrace::Raytrace { s: &shading }),
            Mode::TablePixel => match &self.first_hits {
                Some(_) if !material.is_mirror() => return Err(RenderError::ChainMaterial(material)),
                Some(first_hit) => Box::new(modes::table_chain::TableChain {
                    s: &shading,
                    first_hit,
                }),
                None => Box::new(modes::table_pixel::TablePixel { s: &shading }),
            },
            Mode::TableVertex => Box::new(modes::table_vertex::TableVertex::prepare(
                &shading,
                rays.origin,
                self.vertex_interp,
            )),
            Mode::Hybrid => Box::new(modes::hybrid::Hybrid {
                s: &shading,
                masks: if table_flag {
                    &EMPTY_MASKS
                } else {
                    self.direction_masks()
                },
                flag: self.hybrid_flag,
                audit: self.audit_misses,
            }),
        };
        let (image, mask, counts) = render_film(
            &shading,
            shader.as_ref(),
            &rays,
            view,
            self.threads,
            self.progress.as_ref(),
        );
        let stats = RenderStats {
            mode: mode.name().to_string(),
            width: view.width,
            height: view.height,
            spp: view.spp,
            render_ms: start.elapsed().as_secs_f64() * 1e3,
            object_samples: counts.object_samples,
            secondary_rays: counts.secondary_rays,
            traced_samples: counts.traced_samples,
            missed_samples: self.audit_misses.then_some(counts.missed_samples),
        };
        Ok(RenderOutput { image, mask, stats })
    }
}
