// vertex_radiance.wgsl: `table-vertex`, step 1: the paper's lookup once per vertex per frame,
// wo toward the camera and k = 1 the exact reflection about the vertex normal
// (BakedMesh::lookup).
//
// Bindings (group 2):
//   0  vertex_radiance  storage read_write array<vec4<f32>>: one radiance per vertex

@group(2) @binding(0) var<storage, read_write> vertex_radiance: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_vertex_radiance(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if (v >= frame.table.w) {
        return;
    }
    let p = vertex_positions[v].xyz;
    let n = normalize_or(vertex_normals[v].xyz, vec3<f32>(0.0, 0.0, 1.0));
    let wo = normalize_or(frame.camera_origin.xyz - p, n);
    let l = table_lookup(v, wo, reflect_dir(-wo, n));
    vertex_radiance[v] = vec4<f32>(lookup_radiance(l), 1.0);
}
