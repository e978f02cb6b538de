// mesh.wgsl: the vertex stage every mesh mode shares. The mesh is de-indexed (three unique
// vertices per triangle), each vertex carrying its triangle's three vertex ids and its BVH leaf
// slot; the corner
// (vertex_index mod 3) gives the barycentric one-hot that the rasterizer interpolates.

struct MeshInput {
    @builtin(vertex_index) vertex_index: u32,
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) ids: vec3<u32>,
    @location(3) leaf: u32,
}

struct MeshVarying {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) normal_world: vec3<f32>,
    @location(1) bary: vec3<f32>,
    @location(2) @interpolate(flat) ids: vec3<u32>,
    // the triangle's place in the BVH's leaf order (bvh.rs; `hybrid` hands it to its trace pass)
    @location(3) @interpolate(flat) leaf: u32,
}

fn corner_one_hot(vertex_index: u32) -> vec3<f32> {
    let corner = vertex_index % 3u;
    return vec3<f32>(select(0.0, 1.0, corner == 0u), select(0.0, 1.0, corner == 1u), select(0.0, 1.0, corner == 2u));
}

@vertex
fn vs_mesh(in: MeshInput) -> MeshVarying {
    var out: MeshVarying;
    out.clip_position = frame.view_proj * vec4<f32>(in.position, 1.0);
    out.normal_world = in.normal;
    out.bary = corner_one_hot(in.vertex_index);
    out.ids = in.ids;
    out.leaf = in.leaf;
    return out;
}

// The shading normal: interpolated, renormalised, and turned toward the viewer on back faces
// (two-sided mirror).
fn shading_normal(normal_world: vec3<f32>, front_facing: bool) -> vec3<f32> {
    let n = normalize_or(normal_world, vec3<f32>(0.0, 1.0, 0.0));
    return select(-n, n, front_facing);
}
