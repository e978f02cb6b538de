// table_vertex.wgsl: `table-vertex`, step 2: Gouraud shading of the per-vertex radiance that
// vertex_radiance.wgsl computed, interpolated (perspective-correct) across each triangle;
// back faces get envmap, as on the CPU.
//
// Bindings (group 2):
//   0  vertex_radiance  storage read array<vec4<f32>>

@group(2) @binding(0) var<storage, read> vertex_radiance: array<vec4<f32>>;

struct GouraudVarying {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) radiance: vec3<f32>,
    @location(1) normal_world: vec3<f32>,
}

@vertex
fn vs_gouraud(in: MeshInput) -> GouraudVarying {
    var out: GouraudVarying;
    out.clip_position = frame.view_proj * vec4<f32>(in.position, 1.0);
    let corner = in.vertex_index % 3u;
    out.radiance = vertex_radiance[in.ids[corner]].xyz;
    out.normal_world = in.normal;
    return out;
}

@fragment
fn fs_gouraud(in: GouraudVarying, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    if (!front_facing) {
        // The tables hold the front hemisphere only: the back of a surface gets envmap (as the CPU)
        let d = fragment_dir(in.clip_position);
        return encode_output(env_radiance(reflect_dir(d, shading_normal(in.normal_world, false))));
    }
    return encode_output(in.radiance);
}
