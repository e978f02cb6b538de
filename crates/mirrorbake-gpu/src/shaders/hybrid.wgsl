// hybrid.wgsl: `hybrid`'s raster pass (beyond the paper; mirrorbake-render's modes/hybrid.rs):
// a flag says where self-reflection can happen. With direction masks (the default, conservative
// by construction: direction_masks.wgsl) a fragment is flagged where its triangle side's mask
// has the cell of its mirror direction, or that direction dips below the triangle. Without them
// (round one's table flag) it is flagged when its triangle is seen from the back, when its mirror
// direction dips below the triangle itself, or when any corner sample of the view direction's
// cell in any of its three vertex tables has k ≠ 1 (BakedMesh::may_self_reflect). Unflagged fragments are exact environment
// mapping (and mark the visibility target "covered"); flagged ones write their surface point
// (BVH leaf + 1, barycentrics) to it, and hybrid_trace.wgsl ray traces them in compute passes.

// BakedMesh::may_self_reflect_dilated(vertex, wo, 0): any of the cell's 4 corners has k ≠ 1.
fn may_self_reflect(vertex: u32, wo_world: vec3<f32>) -> bool {
    if (!may_ever_self_reflect(vertex)) {
        return false;
    }
    let f = frame_from_normal(vertex_normals[vertex].xyz);
    let cell = sample_cell(to_local(f, wo_world));
    let base = vertex * frame.table.x;
    for (var i = 0u; i < 4u; i = i + 1u) {
        if ((table_samples[base + cell.index[i]] >> 16u) != 1u) {
            return true;
        }
    }
    return false;
}

struct HybridOutput {
    @location(0) color: vec4<f32>,
    // x: BVH leaf + 1 (0 = not flagged), yzw: the barycentrics as bits
    @location(1) visibility: vec4<u32>,
}

// The fragment's reflection and whether the tables flag it (`trace_all`: raytrace flags all).
fn hybrid_fragment(in: MeshVarying, trace_all: bool) -> HybridOutput {
    let d = fragment_dir(in.clip_position);
    let p0 = vertex_positions[in.ids.x].xyz;
    let p1 = vertex_positions[in.ids.y].xyz;
    let p2 = vertex_positions[in.ids.z].xyz;
    // Mesh::face_normal by the winding; back faces as the CPU decides them (d · ng > 0)
    var ng = normalize_or(cross(p1 - p0, p2 - p0), vec3<f32>(0.0));
    let back_facing = dot(d, ng) > 0.0;
    var n = normalize_or(in.normal_world, ng);
    if (back_facing) {
        ng = -ng;
        n = -n;
    }
    let r = normalize(reflect_dir(d, n));
    var flagged = trace_all;
    if (!flagged && has_direction_masks()) {
        flagged = mask_may_hit(in.leaf, select(0u, 1u, back_facing), p0, p1, p2, r);
    } else if (!flagged) {
        flagged = back_facing || dot(r, ng) < 0.0;
        for (var j = 0u; j < 3u && !flagged; j = j + 1u) {
            flagged = may_self_reflect(in.ids[j], -d);
        }
    }
    var out: HybridOutput;
    if (flagged) {
        // Overwritten by the composite pass with the traced radiance
        out.color = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        out.visibility = vec4<u32>(in.leaf + 1u, bitcast<vec3<u32>>(in.bary));
    } else {
        out.color = encode_output(reflectance(abs(dot(d, n))) * env_radiance(r));
        out.visibility = vec4<u32>(0u, 1u, 0u, 0u);
    }
    return out;
}

@fragment
fn fs_hybrid(in: MeshVarying) -> HybridOutput {
    return hybrid_fragment(in, false);
}

// `raytrace`: the same passes with every fragment flagged.
@fragment
fn fs_raytrace(in: MeshVarying) -> HybridOutput {
    return hybrid_fragment(in, true);
}
