// hybrid.wgsl: `hybrid` (beyond the paper; mirrorbake-render's modes/hybrid.rs): the tables
// only flag where self-reflection can happen. A fragment is ray traced (trace.wgsl) when its
// triangle is seen from the back, when its mirror direction dips below the triangle itself, or
// when any corner sample of the view direction's cell in any of its three vertex tables has
// k ≠ 1 (may_self_reflect_dilated, dilation 0); everything else is exact environment mapping.

// BakedMesh::may_self_reflect_dilated(vertex, wo, 0): any of the cell's 4 corners has k ≠ 1.
fn may_self_reflect(vertex: u32, wo_world: vec3<f32>) -> bool {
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

@fragment
fn fs_hybrid(in: MeshVarying) -> @location(0) vec4<f32> {
    let d = fragment_dir(in.clip_position);
    let p0 = vertex_positions[in.ids.x].xyz;
    let p1 = vertex_positions[in.ids.y].xyz;
    let p2 = vertex_positions[in.ids.z].xyz;
    let p = p0 * in.bary.x + p1 * in.bary.y + p2 * in.bary.z;
    // Mesh::face_normal by the winding; back faces as the CPU decides them (d · ng > 0)
    var ng = normalize_or(cross(p1 - p0, p2 - p0), vec3<f32>(0.0));
    let back_facing = dot(d, ng) > 0.0;
    var n = normalize_or(in.normal_world, ng);
    if (back_facing) {
        ng = -ng;
        n = -n;
    }
    let r = normalize(reflect_dir(d, n));
    var flagged = back_facing || dot(r, ng) < 0.0;
    for (var j = 0u; j < 3u && !flagged; j = j + 1u) {
        flagged = may_self_reflect(in.ids[j], -d);
    }
    if (flagged) {
        return encode_output(follow_radiance(offset_origin(p, ng, r), r));
    }
    return encode_output(env_radiance(r));
}
