// hybrid_targets.wgsl: the per-image resources `hybrid`'s trace and composite passes share
// (hybrid.rs `HybridTargets`).
//
// Bindings (group 2):
//   0  hybrid_visibility  texture_2d<u32>: what fs_hybrid wrote per pixel: flagged, x = BVH
//                         leaf + 1 and yzw = barycentrics of the triangle's v0, v1, v2 as bits;
//                         on the object but not flagged, (0, 1, 0, 0); elsewhere 0
//   1  hybrid_traced      storage array<vec4<f32>>: the traced pixels' output colour, y·width + x
//   2  hybrid_queue       storage array<u32>: the flagged pixels (y·width + x), in no set order
//   3  hybrid_counts      storage HybridCounts: the queue length, the secondary rays and the
//                         pixels the object covers
//   4  hybrid_dispatch    storage DispatchArgs: the trace pass's indirect dispatch size (bound
//                         only for cs_hybrid_args: a dispatch may not read its own indirect
//                         buffer as storage)

struct HybridCounts {
    pixels: atomic<u32>,
    rays: atomic<u32>,
    covered: atomic<u32>,
    pad: u32,
}

struct DispatchArgs {
    x: u32,
    y: u32,
    z: u32,
}

@group(2) @binding(0) var hybrid_visibility: texture_2d<u32>;
@group(2) @binding(1) var<storage, read_write> hybrid_traced: array<vec4<f32>>;
@group(2) @binding(2) var<storage, read_write> hybrid_queue: array<u32>;
@group(2) @binding(3) var<storage, read_write> hybrid_counts: HybridCounts;
@group(2) @binding(4) var<storage, read_write> hybrid_dispatch: DispatchArgs;

const HYBRID_WORKGROUP: u32 = 64u;
