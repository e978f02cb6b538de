//! The `#[repr(C)]` structs shared with the shaders, field for field with their WGSL twins
//! (`shaders/common.wgsl`, `accumulate.wgsl`, `lookup_probe.wgsl`), and the vertex layout of the
//! de-indexed mesh.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};
use mirrorbake_core::camera::CameraRays;

/// Per-pass constants (WGSL `FrameUniforms`, group 0 binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniforms {
    /// World → clip, with this pass's sub-pixel shift folded in.
    pub view_proj: [[f32; 4]; 4],
    pub camera_origin: [f32; 4],
    pub camera_forward: [f32; 4],
    pub camera_right: [f32; 4],
    pub camera_up: [f32; 4],
    /// x: tan(fov_y / 2), y: aspect W / H, z: W, w: H (SPEC "Camera").
    pub screen: [f32; 4],
    /// x, y: this pass's sub-pixel offset in [0, 1)²; z: output scale (1 for linear output,
    /// 2^exposure for display); w: 1 to clamp and sRGB-encode the output (non-sRGB surfaces).
    pub sample: [f32; 4],
    /// x: cos, y: sin of the environment's rotation about +Y; z, w: unused.
    pub env: [f32; 4],
    /// x: S, y: azimuths, z: rings of the sample layout; w: vertex count.
    pub table: [u32; 4],
    /// x: `table-vertex` interpolation (0 [`VertexInterp::Radiance`], 1 [`VertexInterp::Direction`]).
    pub options: [u32; 4],
    /// The object's material (`mirrorbake_core::material`): xyz the conductor's η per RGB, w 1
    /// for a conductor, 0 for the mirror.
    pub metal_eta: [f32; 4],
    /// xyz the conductor's k per RGB.
    pub metal_k: [f32; 4],
}

impl FrameUniforms {
    /// Sets the material the shaders' `reflectance` evaluates.
    pub fn set_material(&mut self, material: &mirrorbake_core::material::Material) {
        (self.metal_eta, self.metal_k) = match *material {
            mirrorbake_core::material::Material::Mirror => ([0.0; 4], [0.0; 4]),
            mirrorbake_core::material::Material::Conductor { eta, k } => ([eta.x, eta.y, eta.z, 1.0], [k.x, k.y, k.z, 0.0]),
        };
    }
}

/// How `table-vertex` interpolates across a triangle; the same choice as mirrorbake-render's
/// `VertexInterp`, with the same default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VertexInterp {
    /// Gouraud: the per-vertex radiance Σ_g W_g L(d_g), blended barycentrically.
    Radiance,
    /// Where the three vertices each formed one group of the same k: k = 1 reads the pixel's
    /// exact reflection, trapped is black, k ≥ 2 reads the blended exit direction; Gouraud
    /// elsewhere.
    #[default]
    Direction,
}

/// How a pass writes its colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputEncoding {
    /// Linear radiance is multiplied by this (1 headless, 2^exposure on screen).
    pub scale: f32,
    /// Clamp to [0, 1] and apply the sRGB transfer function in the shader (for non-sRGB targets).
    pub encode_srgb: bool,
}

impl OutputEncoding {
    pub const LINEAR: OutputEncoding = OutputEncoding { scale: 1.0, encode_srgb: false };
}

/// World → view: right-handed, the camera at the origin looking down −Z with +Y up
/// (`rays.right`, `rays.up`, `−rays.forward` as the axes).
pub fn view_matrix(rays: &CameraRays) -> Mat4 {
    let (r, u, f, o) = (rays.right, rays.up, rays.forward, rays.origin);
    Mat4::from_cols(
        Vec4::new(r.x, u.x, -f.x, 0.0),
        Vec4::new(r.y, u.y, -f.y, 0.0),
        Vec4::new(r.z, u.z, -f.z, 0.0),
        Vec4::new(-r.dot(o), -u.dot(o), f.dot(o), 1.0),
    )
}

/// View → clip: right-handed perspective with wgpu's depth range [0, 1] (near → 0, far → 1);
/// x_ndc = x / (z tan(fov/2) aspect), y_ndc = y / (z tan(fov/2)) at distance z.
pub fn perspective_matrix(tan_half: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let fy = 1.0 / tan_half;
    Mat4::from_cols(
        Vec4::new(fy / aspect, 0.0, 0.0, 0.0),
        Vec4::new(0.0, fy, 0.0, 0.0),
        Vec4::new(0.0, 0.0, far / (near - far), -1.0),
        Vec4::new(0.0, 0.0, near * far / (near - far), 0.0),
    )
}

/// Near and far planes enclosing a bounding sphere seen from `origin` along `forward`.
pub fn depth_range(rays: &CameraRays, centre: Vec3, radius: f32) -> (f32, f32) {
    let radius = radius.max(1e-6);
    let dist = (centre - rays.origin).length();
    let far = (dist + radius) * 1.01;
    let near = ((dist - radius) * 0.99).max(far * 1e-5);
    (near, far)
}

impl FrameUniforms {
    /// The uniforms for image `width` × `height` through `rays`, sampling continuous pixel
    /// positions `(x + offset.0, y + offset.1)`.
    ///
    /// The projection reproduces `CameraRays::direction` exactly: right-handed view along
    /// `forward` with `up`, vertical fov, and wgpu's framebuffer y pointing down like the image's.
    /// The rasterizer samples pixel centres (x + 0.5), so the clip space is shifted by
    /// (0.5 − offset) pixels to make it sample (x + offset) instead.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        rays: &CameraRays,
        fov_y_deg: f32,
        width: u32,
        height: u32,
        offset: (f32, f32),
        depth: (f32, f32),
        env_rotation_rad: f32,
        table: [u32; 4],
        output: OutputEncoding,
        vertex_interp: VertexInterp,
    ) -> FrameUniforms {
        let (w, h) = (width as f32, height as f32);
        let tan_half = (fov_y_deg.to_radians() * 0.5).tan();
        let aspect = w / h;
        let view = view_matrix(rays);
        let proj = perspective_matrix(tan_half, aspect, depth.0, depth.1);
        // Shift the NDC so that the rasterized centre samples the jittered position
        let shift = Mat4::from_translation(Vec3::new(2.0 * (0.5 - offset.0) / w, -2.0 * (0.5 - offset.1) / h, 0.0));
        let v4 = |v: Vec3| [v.x, v.y, v.z, 0.0];
        FrameUniforms {
            view_proj: (shift * proj * view).to_cols_array_2d(),
            camera_origin: v4(rays.origin),
            camera_forward: v4(rays.forward),
            camera_right: v4(rays.right),
            camera_up: v4(rays.up),
            screen: [tan_half, aspect, w, h],
            sample: [offset.0, offset.1, output.scale, if output.encode_srgb { 1.0 } else { 0.0 }],
            env: [env_rotation_rad.cos(), env_rotation_rad.sin(), 0.0, 0.0],
            table,
            options: [(vertex_interp == VertexInterp::Direction) as u32, 0, 0, 0],
            metal_eta: [0.0; 4],
            metal_k: [0.0; 4],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mirrorbake_core::camera::Camera;

    #[test]
    fn projection_puts_points_on_the_pixels_the_camera_rays_go_through() {
        let camera = Camera { origin: Vec3::new(1.0, 2.0, 4.0), target: Vec3::new(0.1, 0.2, 0.0), up: Vec3::Y, fov_y_deg: 50.0 };
        let (w, h) = (160u32, 90u32);
        let rays = camera.try_build(w, h).unwrap();
        for offset in [(0.5, 0.5), (0.25, 0.75)] {
            let u = FrameUniforms::new(&rays, camera.fov_y_deg, w, h, offset, (0.1, 100.0), 0.0, [0; 4], OutputEncoding::LINEAR, VertexInterp::default());
            let m = Mat4::from_cols_array_2d(&u.view_proj);
            for (px, py) in [(10.25f32, 20.5f32), (80.0, 45.0), (150.5, 3.25)] {
                // A point along the ray through (px, py) must land where the rasterizer samples
                // that position: framebuffer x = px − offset + 0.5
                let p = rays.origin + 3.0 * rays.direction(px, py);
                let c = m * p.extend(1.0);
                let (nx, ny, nz) = (c.x / c.w, c.y / c.w, c.z / c.w);
                let fx = (nx + 1.0) * 0.5 * w as f32;
                let fy = (1.0 - ny) * 0.5 * h as f32;
                assert!((fx - (px - offset.0 + 0.5)).abs() < 2e-3, "{fx} vs {px}");
                assert!((fy - (py - offset.1 + 0.5)).abs() < 2e-3, "{fy} vs {py}");
                assert!((0.0..=1.0).contains(&nz));
            }
        }
    }
}

/// Constants of the accumulation pass (WGSL `AccumUniforms` in `accumulate.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct AccumUniforms {
    pub width: u32,
    pub height: u32,
    /// 1 / spp: the box filter's weight.
    pub weight: f32,
    /// 1 on the first pass: overwrite instead of adding.
    pub clear: u32,
}

/// One vertex of the de-indexed mesh: three unique vertices per triangle, each carrying the
/// triangle's three vertex ids so a fragment can look up all three tables (`table-pixel`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub ids: [u32; 3],
    /// The triangle's index in the BVH's leaf order (`GpuBvh::tris`), for `hybrid`'s trace pass.
    pub leaf: u32,
}

impl MeshVertex {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 4] = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32x3, 3 => Uint32];

    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as wgpu::BufferAddress,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &Self::ATTRIBUTES,
        }
    }
}

/// A lookup request for the probe pass (WGSL `ProbeQuery` in `lookup_probe.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ProbeQuery {
    pub wo_world: [f32; 3],
    pub vertex: u32,
    pub k1_dir_world: [f32; 3],
    pub _pad: u32,
}

/// What the probe pass returns for one query (WGSL `ProbeResult`): the groups as the shader
/// formed them, in order, and the radiance they give.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ProbeResult {
    pub weight: [f32; 4],
    pub k: [u32; 4],
    pub dir_world: [[f32; 4]; 4],
    pub radiance: [f32; 4],
    pub len: u32,
    pub _pad: [u32; 3],
}

/// A query for the mask probe (WGSL `MaskQuery` in `mask_probe.wgsl`): the mirror direction,
/// the triangle's BVH leaf, its vertex ids and the side the ray leaves.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaskQuery {
    pub r: [f32; 3],
    pub leaf: u32,
    pub ids: [u32; 3],
    pub side: u32,
}

/// A ray for the trace probe (WGSL `TraceQuery` in `trace_probe.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TraceQuery {
    pub origin: [f32; 3],
    pub _pad0: u32,
    pub dir: [f32; 3],
    pub _pad1: u32,
}

/// What the trace probe returns for one ray (WGSL `TraceResult`): the closest hit (`triangle`
/// is the mesh's triangle index, `u32::MAX` for a miss) and where the mirror path from the same
/// ray leaves (`k` = 0, TRAPPED, when it does not).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TraceResult {
    pub triangle: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
    pub exit_dir: [f32; 3],
    pub k: u32,
}
