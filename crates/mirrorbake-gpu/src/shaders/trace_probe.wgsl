// trace_probe.wgsl: runs trace.wgsl on a list of rays and writes the closest hit and the
// mirror path's end, so tests can pin the WGSL traversal to mirrorbake-bake's Bvh and Tracer.
//
// Bindings (group 2, the probe layout):
//   0  queries  storage read array<TraceQuery>
//   1  results  storage read_write array<TraceResult>

struct TraceQuery {
    origin: vec3<f32>,
    pad0: u32,
    dir: vec3<f32>,
    pad1: u32,
}

struct TraceResult {
    // the closest hit: leaf-order triangle (NO_HIT for a miss), distance, barycentrics of v1, v2
    leaf: u32,
    t: f32,
    b1: f32,
    b2: f32,
    // follow_path from the same ray: exit direction and k (TRAPPED_K if trapped)
    exit_dir: vec3<f32>,
    k: u32,
}

@group(2) @binding(0) var<storage, read> trace_queries: array<TraceQuery>;
@group(2) @binding(1) var<storage, read_write> trace_results: array<TraceResult>;

@compute @workgroup_size(64)
fn cs_trace_probe(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&trace_queries)) {
        return;
    }
    let q = trace_queries[i];
    let h = trace_closest(q.origin, q.dir);
    let end = follow_path(q.origin, q.dir);
    var r: TraceResult;
    r.leaf = h.tri;
    r.t = h.t;
    r.b1 = h.b1;
    r.b2 = h.b2;
    r.exit_dir = end.dir;
    r.k = end.k;
    trace_results[i] = r;
}
