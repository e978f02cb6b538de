//! The WGSL modules, assembled from `shaders/*.wgsl` at compile time. WGSL has no include, so
//! each module is the concatenation of the files it needs: `common.wgsl` (the conventions,
//! group 0), `table_lookup.wgsl` (the lookup, group 1), `mesh.wgsl` (the shared vertex stage),
//! `trace.wgsl` (the BVH and mirror paths, group 3, `hybrid` only) and one file per mode.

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

/// `hybrid`: `vs_mesh` + `fs_hybrid`, ray tracing (`trace.wgsl`, group 3) where the tables flag
/// self-reflection.
pub const HYBRID: ShaderSource = ShaderSource {
    name: "hybrid",
    wgsl: concat!(
        include_str!("shaders/common.wgsl"),
        include_str!("shaders/table_lookup.wgsl"),
        include_str!("shaders/mesh.wgsl"),
        include_str!("shaders/trace.wgsl"),
        include_str!("shaders/hybrid.wgsl")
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

/// Every module, for validation.
pub const ALL: [ShaderSource; 8] = [BACKGROUND, ENVMAP, VERTEX_RADIANCE, TABLE_VERTEX, TABLE_PIXEL, HYBRID, ACCUMULATE, LOOKUP_PROBE];

impl ShaderSource {
    pub fn create_module(&self, device: &wgpu::Device) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some(self.name), source: wgpu::ShaderSource::Wgsl(self.wgsl.into()) })
    }
}
