// hybrid_trace.wgsl: `hybrid`'s compute passes after the raster pass (hybrid.wgsl):
//   cs_hybrid_queue  gathers the flagged pixels into a queue, so that the trace pass runs
//                    full workgroups of flagged pixels only, and counts the covered pixels;
//   cs_hybrid_args   sizes the trace pass's indirect dispatch;
//   cs_hybrid_trace  rebuilds each queued pixel's first reflection from its surface point
//                    exactly as the CPU does (the camera ray against the rasterised triangle,
//                    then modes/mod.rs SurfaceHit, Tracer::offset_origin) and follows the
//                    mirror path through the BVH (trace.wgsl).
// Each pixel's result depends on its own ray only, so the queue's order does not change the image.

// Covered pixels of one workgroup, added to the global count once
var<workgroup> workgroup_covered: atomic<u32>;

@compute @workgroup_size(8, 8)
fn cs_hybrid_queue(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) local: u32) {
    if (local == 0u) {
        atomicStore(&workgroup_covered, 0u);
    }
    workgroupBarrier();
    let size = textureDimensions(hybrid_visibility);
    if (id.x < size.x && id.y < size.y) {
        let vis = textureLoad(hybrid_visibility, id.xy, 0);
        if (vis.x != 0u) {
            let slot = atomicAdd(&hybrid_counts.pixels, 1u);
            hybrid_queue[slot] = id.y * size.x + id.x;
        }
        if (vis.x != 0u || vis.y != 0u) {
            atomicAdd(&workgroup_covered, 1u);
        }
    }
    workgroupBarrier();
    if (local == 0u) {
        atomicAdd(&hybrid_counts.covered, atomicLoad(&workgroup_covered));
    }
}

@compute @workgroup_size(1)
fn cs_hybrid_args() {
    let n = atomicLoad(&hybrid_counts.pixels);
    hybrid_dispatch.x = (n + HYBRID_WORKGROUP - 1u) / HYBRID_WORKGROUP;
    hybrid_dispatch.y = 1u;
    hybrid_dispatch.z = 1u;
}

@compute @workgroup_size(64)
fn cs_hybrid_trace(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= atomicLoad(&hybrid_counts.pixels)) {
        return;
    }
    let pixel = hybrid_queue[id.x];
    let width = textureDimensions(hybrid_visibility).x;
    let xy = vec2<u32>(pixel % width, pixel / width);
    let vis = textureLoad(hybrid_visibility, xy, 0);
    let leaf = vis.x - 1u;
    let d = camera_dir(f32(xy.x) + frame.sample.x, f32(xy.y) + frame.sample.y);
    // The surface point where the camera ray meets the rasterised triangle, solved as the CPU's
    // ray cast solves it: the rasteriser's interpolated barycentrics are ~1e-6 off, and paths
    // through the spout and lid part after a few bounces from that alone (14 dB on teapot ×
    // studio). Edge-on, in the triangle's plane, the rasteriser's own barycentrics stand.
    var bary = bitcast<vec3<f32>>(vis.yzw);
    let m = triangle_hit(leaf, frame.camera_origin.xyz, d);
    if (m.det != 0.0) {
        bary = vec3<f32>(1.0 - m.b1 - m.b2, m.b1, m.b2);
    }
    let base = 6u * leaf;
    let v0 = bvh_tris[base].xyz;
    let v1 = bvh_tris[base + 1u].xyz;
    let v2 = bvh_tris[base + 2u].xyz;
    let p = v0 * bary.x + v1 * bary.y + v2 * bary.z;
    var ng = normalize_or(cross(v1 - v0, v2 - v0), vec3<f32>(0.0));
    var n = normalize_or(bvh_tris[base + 3u].xyz * bary.x + bvh_tris[base + 4u].xyz * bary.y + bvh_tris[base + 5u].xyz * bary.z, ng);
    // Two-sided, as fs_hybrid: the side the camera sees is the front
    if (dot(d, ng) > 0.0) {
        ng = -ng;
        n = -n;
    }
    let r = normalize(reflect_dir(d, n));
    let end = follow_path(offset_origin(p, ng, r), r);
    atomicAdd(&hybrid_counts.rays, end.rays);
    var radiance = vec3<f32>(0.0);
    if (end.k != TRAPPED_K) {
        radiance = reflectance(abs(dot(d, n))) * end.throughput * env_radiance(end.dir);
    }
    hybrid_traced[pixel] = encode_output(radiance);
}
