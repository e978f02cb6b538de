// envmap.wgsl: Blinn–Newell environment mapping, per fragment: reflect the pixel's camera ray
// about the interpolated, renormalised normal. No bindings beyond common.wgsl's.

@fragment
fn fs_envmap(in: MeshVarying, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let d = fragment_dir(in.clip_position);
    let n = shading_normal(in.normal_world, front_facing);
    return encode_output(reflectance(abs(dot(d, n))) * env_radiance(reflect_dir(d, n)));
}
