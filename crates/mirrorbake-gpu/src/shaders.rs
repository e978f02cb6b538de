//! The WGSL modules, assembled from `shaders/*.wgsl` at compile time. WGSL has no include, so
//! each module is the concatenation of the files it needs: `common.wgsl` (the conventions,
//! group 0), `table_lookup.wgsl` (the lookup, group 1), `mesh.wgsl` (the shared vertex stage),
//! `trace.wgsl` (the BVH and mirror paths, group 3, `hybrid` only) and one file per mode or pass.

/// A named WGSL module.
#[derive(Clone, Copy, Debug)]
pub struct ShaderSource {
    pub name: &'static str,
    pub wgsl: &'static str,
}

/// Fullscreen environment along the camera rays (pixels that miss the object).
pub const BACKGROUND: ShaderSource =
    ShaderSource { name: "background", wgsl: concat!(include_str!("shaders/common.wgsl"), include_str!("shaders/background.wgsl")) };

/// `envmap`: `vs_mesh` + `fs_envmap`.
pub const ENVMAP: ShaderSource = ShaderSource {
    name: "envmap",
    wgsl: concat!(include_str!("shaders/common.wgsl"), include_str!("shaders/mesh.wgsl"), include_str!("shaders/envmap.wgsl")),
};

/// `table-vertex`, the per-vertex lookup: `cs_vertex_radiance`.
pub const VERTEX_RADIANCE: ShaderSource = ShaderSource {
    name: "vertex_radiance",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/table_lookup.wgsl"),
        include_str!("shaders/vertex_radiance.wgsl")
    ),
};

/// `table-vertex`, shading from the per-vertex lookups: `vs_mesh` + `fs_table_vertex`.
pub const TABLE_VERTEX: ShaderSource = ShaderSource {
    name: "table_vertex",
    wgsl: concat!(include_str!("shaders/common.wgsl"), include_str!("shaders/mesh.wgsl"), include_str!("shaders/table_vertex.wgsl")),
};

/// `table-pixel`: `vs_mesh` + `fs_table_pixel`.
pub const TABLE_PIXEL: ShaderSource = ShaderSource {
    name: "table_pixel",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/table_lookup.wgsl"),
        include_str!("shaders/mesh.wgsl"),
        include_str!("shaders/table_pixel.wgsl")
    ),
};

/// `hybrid`'s raster pass: `vs_mesh` + `fs_hybrid`, envmap where the tables rule out
/// self-reflection and the surface point into the visibility target elsewhere.
pub const HYBRID: ShaderSource = ShaderSource {
    name: "hybrid",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/table_lookup.wgsl"),
        include_str!("shaders/direction_masks.wgsl"),
        include_str!("shaders/mesh.wgsl"),
        include_str!("shaders/hybrid.wgsl")
    ),
};

/// `bake --gpu`: `cs_bake`, the bake's sample rays and mirror paths (the BVH walk of
/// `trace.wgsl`, group 3) over a batch of vertices.
pub const BAKE: ShaderSource = ShaderSource {
    name: "bake",
    wgsl: concat!(include_str!("shaders/common.wgsl"), include_str!("shaders/trace.wgsl"), include_str!("shaders/bake.wgsl")),
};

/// `hybrid`'s compute passes: `cs_hybrid_queue`, `cs_hybrid_args`, `cs_hybrid_trace` (the BVH
/// walk of `trace.wgsl`, group 3, over the flagged pixels only).
pub const HYBRID_TRACE: ShaderSource = ShaderSource {
    name: "hybrid_trace",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/trace.wgsl"),
        include_str!("shaders/hybrid_targets.wgsl"),
        include_str!("shaders/hybrid_trace.wgsl")
    ),
};

/// `hybrid`'s composite pass: `vs_background` + `fs_hybrid_composite`.
pub const HYBRID_COMPOSITE: ShaderSource = ShaderSource {
    name: "hybrid_composite",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/background.wgsl"),
        include_str!("shaders/hybrid_composite.wgsl")
    ),
};

/// The box filter over sub-pixel passes: `cs_accumulate`.
pub const ACCUMULATE: ShaderSource = ShaderSource { name: "accumulate", wgsl: include_str!("shaders/accumulate.wgsl") };

/// The lookup on explicit queries, for tests: `cs_probe`.
pub const LOOKUP_PROBE: ShaderSource = ShaderSource {
    name: "lookup_probe",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/table_lookup.wgsl"),
        include_str!("shaders/lookup_probe.wgsl")
    ),
};

/// The BVH traversal and mirror paths on explicit rays, for tests: `cs_trace_probe`.
pub const TRACE_PROBE: ShaderSource = ShaderSource {
    name: "trace_probe",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/trace.wgsl"),
        include_str!("shaders/trace_probe.wgsl")
    ),
};

/// The test hook for hybrid's conservative flag (`mask_probe.wgsl`).
pub const MASK_PROBE: ShaderSource = ShaderSource {
    name: "mask_probe",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/table_lookup.wgsl"),
        include_str!("shaders/direction_masks.wgsl"),
        include_str!("shaders/mask_probe.wgsl")
    ),
};

/// Every module, for validation.
pub const ALL: [ShaderSource; 13] =
    [BACKGROUND, ENVMAP, VERTEX_RADIANCE, TABLE_VERTEX, TABLE_PIXEL, HYBRID, HYBRID_TRACE, HYBRID_COMPOSITE, ACCUMULATE, LOOKUP_PROBE, TRACE_PROBE, MASK_PROBE, BAKE];

impl ShaderSource {
    pub fn create_module(&self, device: &wgpu::Device) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some(self.name), source: wgpu::ShaderSource::Wgsl(self.wgsl.into()) })
    }
}
