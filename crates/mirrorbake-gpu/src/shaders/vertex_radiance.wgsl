// vertex_radiance.wgsl: `table-vertex`, step 1: the paper's lookup once per vertex per frame,
// wo toward the camera and k = 1 the exact reflection about the vertex normal
// (BakedMesh::lookup; mirrorbake-render's TableVertex::prepare).
//
// Bindings (group 2):
//   0  vertex_shading  storage read_write array<vec4<f32>>, two per vertex:
//                      [2v]     radiance Σ_g W_g L(d_g) in xyz; w: bitcast k of the single group,
//                               or MULTI_GROUP when the lookup formed several
//                      [2v + 1] the single group's d_g in xyz

const MULTI_GROUP: u32 = 0xffffu;

@group(2) @binding(0) var<storage, read_write> vertex_shading: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_vertex_radiance(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if (v >= frame.table.w) {
        return;
    }
    let p = vertex_positions[v].xyz;
    let n = normalize_or(vertex_normals[v].xyz, vec3<f32>(0.0, 0.0, 1.0));
    let wo = normalize_or(frame.camera_origin.xyz - p, n);
    var l = table_lookup(v, wo, reflect_dir(-wo, n));
    var code = MULTI_GROUP;
    if (l.len == 1u) {
        code = l.k[0];
    }
    vertex_shading[2u * v] = vec4<f32>(lookup_radiance(l), bitcast<f32>(code));
    vertex_shading[2u * v + 1u] = vec4<f32>(l.dir[0], 0.0);
}
