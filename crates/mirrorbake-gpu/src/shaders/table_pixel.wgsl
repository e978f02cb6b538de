// table_pixel.wgsl: `table-pixel` (our extension): per fragment, the lookup at the fragment's own
// view direction against each of its triangle's three vertex tables, blended barycentrically;
// k = 1 uses the fragment's own reflection about its interpolated normal. Back faces get envmap.

@fragment
fn fs_table_pixel(in: MeshVarying, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let d = fragment_dir(in.clip_position);
    let wo = -d;
    let n = shading_normal(in.normal_world, front_facing);
    let k1 = reflect_dir(d, n);
    // The first reflection's Fresnel term at the fragment; the later ones F0^(k − 1)
    let first = reflectance(abs(dot(d, n)));
    if (!front_facing) {
        // The tables hold the front hemisphere only: the back of a surface gets envmap (as the CPU)
        return encode_output(first * env_radiance(k1));
    }
    // Σ_v b_v Σ_g W_g L(d_g) (BakedMesh::blend_radiance): every k = 1 group points along k1,
    // so their weights are summed and the environment read once, as envmap does
    var sum = vec3<f32>(0.0);
    var k1_weight = 0.0;
    for (var j = 0u; j < 3u; j = j + 1u) {
        if (!may_ever_self_reflect(in.ids[j])) {
            k1_weight = k1_weight + in.bary[j];
            continue;
        }
        var l = table_lookup(in.ids[j], wo, k1);
        for (var g = 0u; g < l.len; g = g + 1u) {
            let w = in.bary[j] * l.weight[g];
            if (l.k[g] == 1u) {
                k1_weight = k1_weight + w;
            } else if (l.k[g] != TRAPPED_K) {
                sum = sum + w * later_reflectance(l.k[g]) * env_radiance(l.dir[g]);
            }
        }
    }
    if (k1_weight > 0.0) {
        sum = sum + k1_weight * env_radiance(k1);
    }
    return encode_output(first * sum);
}
