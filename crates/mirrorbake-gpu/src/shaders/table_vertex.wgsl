// table_vertex.wgsl: `table-vertex`, step 2: shading from the per-vertex lookups that
// vertex_radiance.wgsl wrote, as mirrorbake-render's TableVertex::shade:
// - VertexInterp::Radiance (frame.options.x = 0): Gouraud, the three vertex radiances blended
//   with the fragment's (perspective-correct) barycentrics;
// - VertexInterp::Direction (frame.options.x = 1): where the three vertices each formed one
//   group of the same k, k = 1 reads the fragment's exact reflection, trapped is black, k ≥ 2
//   reads the blended exit direction; Gouraud elsewhere.
// Back faces get envmap (the tables hold the front hemisphere only).
//
// Bindings (group 2):
//   0  vertex_shading  storage read array<vec4<f32>> (see vertex_radiance.wgsl)

const MULTI_GROUP: u32 = 0xffffu;

@group(2) @binding(0) var<storage, read> vertex_shading: array<vec4<f32>>;

@fragment
fn fs_table_vertex(in: MeshVarying, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let d = fragment_dir(in.clip_position);
    let n = shading_normal(in.normal_world, front_facing);
    let r = reflect_dir(d, n);
    // The first reflection's Fresnel term at the fragment; the later ones are in the per-vertex
    // radiance (F0^(k − 1))
    let first = reflectance(abs(dot(d, n)));
    if (!front_facing) {
        return encode_output(first * env_radiance(r));
    }
    var radiance = vec3<f32>(0.0);
    var dir = vec3<f32>(0.0);
    let k0 = bitcast<u32>(vertex_shading[2u * in.ids[0]].w);
    var same = k0 != MULTI_GROUP;
    for (var j = 0u; j < 3u; j = j + 1u) {
        let a = vertex_shading[2u * in.ids[j]];
        radiance = radiance + in.bary[j] * a.xyz;
        dir = dir + in.bary[j] * vertex_shading[2u * in.ids[j] + 1u].xyz;
        same = same && bitcast<u32>(a.w) == k0;
    }
    if (frame.options.x == 1u && same) {
        if (k0 == 1u) {
            return encode_output(first * env_radiance(r));
        }
        if (k0 == TRAPPED_K) {
            return encode_output(vec3<f32>(0.0));
        }
        return encode_output(first * later_reflectance(k0) * env_radiance(normalize_or(dir, r)));
    }
    return encode_output(first * radiance);
}
