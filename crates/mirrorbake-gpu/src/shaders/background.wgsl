// background.wgsl: pixels that miss the object show the environment along the camera ray.
// A fullscreen triangle; no bindings beyond common.wgsl's.

@vertex
fn vs_background(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4<f32> {
    let x = f32(i32(vertex_index & 1u) * 4 - 1);
    let y = f32(i32(vertex_index >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 1.0, 1.0);
}

@fragment
fn fs_background(@builtin(position) frag_coord: vec4<f32>) -> @location(0) vec4<f32> {
    return encode_output(env_radiance(fragment_dir(frag_coord)));
}
