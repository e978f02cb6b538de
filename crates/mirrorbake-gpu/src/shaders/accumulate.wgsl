// accumulate.wgsl: the box filter over sub-pixel passes: sum += weight · pass (or = on the
// first pass), into a storage buffer read back row-major with no row padding.
//
// Bindings (group 0):
//   0  accum       uniform AccumUniforms (uniforms.rs)
//   1  pass_image  texture_2d<f32> (Rgba32Float, not filtered)
//   2  sum         storage read_write array<vec4<f32>>, width × height

struct AccumUniforms {
    width: u32,
    height: u32,
    weight: f32,
    clear: u32,
}

@group(0) @binding(0) var<uniform> accum: AccumUniforms;
@group(0) @binding(1) var pass_image: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> sum: array<vec4<f32>>;

@compute @workgroup_size(8, 8)
fn cs_accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= accum.width || id.y >= accum.height) {
        return;
    }
    let i = id.y * accum.width + id.x;
    let c = accum.weight * textureLoad(pass_image, vec2<i32>(id.xy), 0);
    if (accum.clear != 0u) {
        sum[i] = c;
    } else {
        sum[i] = sum[i] + c;
    }
}
