// mask_probe.wgsl: runs mask_may_hit (direction_masks.wgsl) on a list of (leaf, side, vertex
// ids, r) queries, so tests can pin the WGSL flag to DirectionMasks::may_hit sample for sample.
//
// Bindings (group 2, the probe layout):
//   0  queries  storage read array<MaskQuery>
//   1  results  storage read_write array<u32> (1: may hit, traced; 0: environment mapping)

struct MaskQuery {
    r: vec3<f32>,
    leaf: u32,
    ids: vec3<u32>,
    side: u32,
}

@group(2) @binding(0) var<storage, read> mask_queries: array<MaskQuery>;
@group(2) @binding(1) var<storage, read_write> mask_results: array<u32>;

@compute @workgroup_size(64)
fn cs_mask_probe(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&mask_queries)) {
        return;
    }
    let q = mask_queries[i];
    let p0 = vertex_positions[q.ids.x].xyz;
    let p1 = vertex_positions[q.ids.y].xyz;
    let p2 = vertex_positions[q.ids.z].xyz;
    mask_results[i] = select(0u, 1u, mask_may_hit(q.leaf, q.side, p0, p1, p2, q.r));
}
