// common.wgsl: mirrorbake-core's conventions (SPEC "Conventions"), once for every module:
// environment direction → (u, v), its rotation, the camera ray, reflect, the tangent frame.
//
// Bindings (group 0, every module but accumulate.wgsl):
//   0  frame        uniform FrameUniforms (uniforms.rs)
//   1  env_texture  texture_2d<f32>: equirectangular linear RGB with mips; only level 0 is read
//   2  env_sampler  linear, repeat in u, clamp in v: the CPU's bilinear with texel centres at
//                   ((i + 0.5) / W, (j + 0.5) / H)

const PI: f32 = 3.14159265358979;
const TAU: f32 = 6.28318530717959;
const HALF_PI: f32 = 1.57079632679490;
// k of a sample still on the object after K reflections (TRAPPED in mirrorbake-core)
const TRAPPED_K: u32 = 0u;

struct FrameUniforms {
    view_proj: mat4x4<f32>,
    camera_origin: vec4<f32>,
    camera_forward: vec4<f32>,
    camera_right: vec4<f32>,
    camera_up: vec4<f32>,
    // x: tan(fov_y / 2), y: aspect, z: width, w: height
    screen: vec4<f32>,
    // x, y: sub-pixel offset; z: output scale; w: 1 = clamp and sRGB-encode
    sample: vec4<f32>,
    // x: cos, y: sin of the environment rotation about +Y
    env: vec4<f32>,
    // x: S, y: azimuths, z: rings, w: vertex count
    table: vec4<u32>,
    // x: table-vertex interpolation (0 radiance, 1 direction)
    options: vec4<u32>,
    // The object's material: xyz η per RGB, w 1 for a conductor (0: the mirror)
    metal_eta: vec4<f32>,
    // xyz k per RGB
    metal_k: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var env_texture: texture_2d<f32>;
@group(0) @binding(2) var env_sampler: sampler;

// glam's normalize_or: v / |v|, or `fallback` when |v| is zero or not finite.
fn normalize_or(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let rcp = 1.0 / sqrt(dot(v, v));
    if (rcp > 0.0 && rcp < 3.0e38) {
        return v * rcp;
    }
    return fallback;
}

// atan(t) for t in [0, 1], Cephes atanf: |error| < 2e-7 rad. Native WGSL atan/acos may be off by
// thousands of ulps (Vulkan only bounds them loosely), enough to move the lookup's bilinear
// weights by 1e-3; these keep the GPU within 1e-6 of the CPU's libm.
fn atan_unit(t: f32) -> f32 {
    var x = t;
    var y = 0.0;
    if (x > 0.41421356237) {
        y = 0.78539816339;
        x = (x - 1.0) / (x + 1.0);
    }
    let z = x * x;
    return y + (((8.05374449538e-2 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z - 3.33329491539e-1) * z * x + x;
}

// atan2(y, x) in (−π, π], atan2(0, 0) = 0.
fn atan2_precise(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let hi = max(ax, ay);
    if (hi == 0.0) {
        return 0.0;
    }
    var r = atan_unit(min(ax, ay) / hi);
    if (ay > ax) {
        r = HALF_PI - r;
    }
    if (x < 0.0) {
        r = PI - r;
    }
    if (y < 0.0) {
        r = -r;
    }
    return r;
}

// acos(x) for x in [−1, 1], through atan2 (accurate near ±1, where acos is steep).
fn acos_precise(x: f32) -> f32 {
    return atan2_precise(sqrt(max((1.0 - x) * (1.0 + x), 0.0)), x);
}

// Mirror reflection r = d − 2 (d·n) n; d travels along the ray.
fn reflect_dir(d: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return d - 2.0 * dot(d, n) * n;
}

// mirrorbake_core::material::fresnel_conductor (SPEC "Metals"), in f32: the full unpolarised
// conductor Fresnel reflectance of one channel at cos θ = c.
fn fresnel_conductor(c_in: f32, n: f32, k: f32) -> f32 {
    let c = clamp(c_in, 0.0, 1.0);
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let t = n * n - k * k - s2;
    let a2b2 = sqrt(t * t + 4.0 * n * n * k * k);
    let a = sqrt(max((a2b2 + t) * 0.5, 0.0));
    let rs = (a2b2 + c2 - 2.0 * a * c) / (a2b2 + c2 + 2.0 * a * c);
    let ac_s2 = 2.0 * a * c * s2;
    let rp = rs * (a2b2 * c2 + s2 * s2 - ac_s2) / (a2b2 * c2 + s2 * s2 + ac_s2);
    let f = 0.5 * (rs + rp);
    // 0 / 0 only at grazing incidence on a degenerate index: the limit is 1
    return select(1.0, f, f == f && abs(f) <= 1.0e30);
}

// Material::reflectance: the object's RGB reflectance at cos θ = |d · n| (1 for the mirror).
fn reflectance(cos_theta: f32) -> vec3<f32> {
    if (frame.metal_eta.w == 0.0) {
        return vec3<f32>(1.0);
    }
    let e = frame.metal_eta.xyz;
    let k = frame.metal_k.xyz;
    return vec3<f32>(fresnel_conductor(cos_theta, e.x, k.x), fresnel_conductor(cos_theta, e.y, k.y), fresnel_conductor(cos_theta, e.z, k.z));
}

// Shading::later_reflectance: the table modes' reflections after the first of a k-bounce
// sample, F0^(k − 1) (docs/metals.md).
fn later_reflectance(k: u32) -> vec3<f32> {
    if (frame.metal_eta.w == 0.0 || k <= 1u || k == TRAPPED_K) {
        return vec3<f32>(1.0);
    }
    return pow(reflectance(1.0), vec3<f32>(f32(k - 1u)));
}

// Direction toward the environment → (u, v): u = fract(atan2(x, −z) / 2π), v = acos(y) / π.
fn dir_to_uv(d: vec3<f32>) -> vec2<f32> {
    var u = atan2_precise(d.x, -d.z) / TAU;
    if (u < 0.0) {
        u = u + 1.0;
    }
    if (u >= 1.0) {
        u = 0.0;
    }
    let v = acos_precise(clamp(d.y, -1.0, 1.0)) / PI;
    return vec2<f32>(u, v);
}

// Radiance arriving from direction d (need not be unit): rotate into the map's frame
// (the inverse rotation about +Y, as EnvMap::to_map), then bilinear at mip 0.
fn env_radiance(d: vec3<f32>) -> vec3<f32> {
    let c = frame.env.x;
    let s = frame.env.y;
    let m = normalize_or(vec3<f32>(c * d.x - s * d.z, d.y, s * d.x + c * d.z), vec3<f32>(0.0, 1.0, 0.0));
    return textureSampleLevel(env_texture, env_sampler, dir_to_uv(m), 0.0).rgb;
}

// The camera ray through continuous pixel position (px, py), pixel (0, 0) top-left
// (CameraRays::direction).
fn camera_dir(px: f32, py: f32) -> vec3<f32> {
    let sx = (2.0 * px / frame.screen.z - 1.0) * frame.screen.x * frame.screen.y;
    let sy = (1.0 - 2.0 * py / frame.screen.w) * frame.screen.x;
    return normalize(frame.camera_forward.xyz + sx * frame.camera_right.xyz + sy * frame.camera_up.xyz);
}

// The ray of a fragment: its pixel (frag_coord.xy = x + 0.5) at this pass's sub-pixel offset.
fn fragment_dir(frag_coord: vec4<f32>) -> vec3<f32> {
    return camera_dir(floor(frag_coord.x) + frame.sample.x, floor(frag_coord.y) + frame.sample.y);
}

// A right-handed orthonormal frame t × b = n (Frame::from_normal, Duff et al. 2017).
struct TangentFrame {
    t: vec3<f32>,
    b: vec3<f32>,
    n: vec3<f32>,
}

fn frame_from_normal(n_in: vec3<f32>) -> TangentFrame {
    let n = normalize_or(n_in, vec3<f32>(0.0, 0.0, 1.0));
    // copysign(1, n.z): the sign bit, so that −0 gives −1 as on the CPU
    let sign = select(1.0, -1.0, (bitcast<u32>(n.z) & 0x80000000u) != 0u);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    var f: TangentFrame;
    f.t = vec3<f32>(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    f.b = vec3<f32>(b, sign + n.y * n.y * a, -n.y);
    f.n = n;
    return f;
}

fn to_local(f: TangentFrame, v_world: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(v_world, f.t), dot(v_world, f.b), dot(v_world, f.n));
}

fn srgb_encode(c: f32) -> f32 {
    if (c <= 0.0031308) {
        return 12.92 * c;
    }
    return 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}

// Linear radiance → the target's colour: scaled, and encoded when the target is not sRGB.
fn encode_output(radiance: vec3<f32>) -> vec4<f32> {
    var c = radiance * frame.sample.z;
    if (frame.sample.w > 0.5) {
        let k = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
        c = vec3<f32>(srgb_encode(k.x), srgb_encode(k.y), srgb_encode(k.z));
    }
    return vec4<f32>(c, 1.0);
}
