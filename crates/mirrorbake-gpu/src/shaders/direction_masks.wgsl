// direction_masks.wgsl: hybrid's conservative flag (mirrorbake_core::visibility, line for line:
// triangle_frame, cell_of_local, DirectionMasks::may_hit). Per triangle and side a 256-bit mask
// of the directions (cells of the hemi-octahedral 16 × 16 grid in the triangle's own frame) in
// which a mirror ray leaving it may hit the object again; docs/hybrid.md says why it cannot miss.
//
// Bindings (group 1, with the table's):
//   4  mask_index  storage read array<u32>: pool entry per BVH-leaf triangle and side
//                  (2 · leaf + side); a single word when the scene has no masks
//   5  mask_words  storage read array<u32>: 8 words per pooled mask; entry 0 empty, 1 full

@group(1) @binding(4) var<storage, read> mask_index: array<u32>;
@group(1) @binding(5) var<storage, read> mask_words: array<u32>;

const MASK_GRID: u32 = 16u;
const MASK_EMPTY: u32 = 0u;
const MASK_FULL: u32 = 1u;

fn has_direction_masks() -> bool {
    return arrayLength(&mask_index) >= 2u;
}

// glam's normalize_or_zero: v · (1 / |v|), or 0 when that is not finite.
fn mask_normalize_or_zero(v: vec3<f32>) -> vec3<f32> {
    let rcp = 1.0 / length(v);
    if (rcp > 0.0 && rcp <= 3.4e38) {
        return v * rcp;
    }
    return vec3<f32>(0.0);
}

// visibility::cell_of_local: the cell of a direction in the triangle's frame (z ≥ 0), or
// 0xffffffff below the horizon.
fn mask_cell_of_local(d: vec3<f32>) -> u32 {
    if (!(d.z >= 0.0)) {
        return 0xffffffffu;
    }
    let s = abs(d.x) + abs(d.y) + d.z;
    if (!(s > 0.0)) {
        return 0xffffffffu;
    }
    let u = d.x / s;
    let v = d.y / s;
    let half_grid = f32(MASK_GRID) * 0.5;
    let i = min(u32(max((u + v + 1.0) * half_grid, 0.0)), MASK_GRID - 1u);
    let j = min(u32(max((v - u + 1.0) * half_grid, 0.0)), MASK_GRID - 1u);
    return j * MASK_GRID + i;
}

// DirectionMasks::may_hit for the triangle with vertices p0, p1, p2 (the mesh's winding) at BVH
// leaf `leaf`, the ray leaving `side` (0 front, 1 back) along r (world, unit).
fn mask_may_hit(leaf: u32, side: u32, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, r: vec3<f32>) -> bool {
    let e = mask_index[2u * leaf + side];
    if (e == MASK_FULL) {
        return true;
    }
    // triangle_frame
    let n = mask_normalize_or_zero(cross(p1 - p0, p2 - p0));
    var x = mask_normalize_or_zero(p1 - p0);
    if (all(n == vec3<f32>(0.0)) || all(x == vec3<f32>(0.0))) {
        return true;
    }
    var z = n;
    if (side == 1u) {
        z = -n;
    }
    x = mask_normalize_or_zero(x - z * dot(x, z));
    if (all(x == vec3<f32>(0.0))) {
        return true;
    }
    if (e == MASK_EMPTY) {
        // Still below the horizon is traced: the mask covers the hemisphere only
        return !(dot(r, z) >= 0.0);
    }
    let y = cross(z, x);
    let c = mask_cell_of_local(vec3<f32>(dot(r, x), dot(r, y), dot(r, z)));
    if (c == 0xffffffffu) {
        return true;
    }
    return ((mask_words[e * 8u + c / 32u] >> (c % 32u)) & 1u) != 0u;
}
