// table_pixel.wgsl: `table-pixel` (our extension): per fragment, the lookup at the fragment's own
// view direction against each of its triangle's three vertex tables, blended barycentrically;
// k = 1 uses the fragment's own reflection about its interpolated normal. Back faces get envmap.

@fragment
fn fs_table_pixel(in: MeshVarying, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let d = fragment_dir(in.clip_position);
    let wo = -d;
    let n = shading_normal(in.normal_world, front_facing);
    let k1 = reflect_dir(d, n);
    if (!front_facing) {
        // The tables hold the front hemisphere only: the back of a surface gets envmap (as the CPU)
        return encode_output(env_radiance(k1));
    }
    var sum = vec3<f32>(0.0);
    for (var j = 0u; j < 3u; j = j + 1u) {
        sum = sum + in.bary[j] * lookup_radiance(table_lookup(in.ids[j], wo, k1));
    }
    return encode_output(sum);
}
