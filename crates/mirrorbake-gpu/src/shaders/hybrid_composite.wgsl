// hybrid_composite.wgsl: `hybrid`'s last pass, a fullscreen triangle (background.wgsl's vertex
// stage) over the frame: the traced pixels take the trace pass's colour, the others keep what
// the raster pass drew.
//
// Bindings (group 2; hybrid.rs `HybridTargets::composite_bind_group`):
//   0  composite_visibility  texture_2d<u32>: hybrid_targets.wgsl's hybrid_visibility
//   1  composite_traced      storage read array<vec4<f32>>: hybrid_targets.wgsl's hybrid_traced

@group(2) @binding(0) var composite_visibility: texture_2d<u32>;
@group(2) @binding(1) var<storage, read> composite_traced: array<vec4<f32>>;

@fragment
fn fs_hybrid_composite(@builtin(position) frag_coord: vec4<f32>) -> @location(0) vec4<f32> {
    let xy = vec2<u32>(frag_coord.xy);
    if (textureLoad(composite_visibility, xy, 0).x == 0u) {
        discard;
    }
    return composite_traced[xy.y * textureDimensions(composite_visibility).x + xy.x];
}
