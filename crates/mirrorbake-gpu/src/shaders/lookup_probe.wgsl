// lookup_probe.wgsl: runs table_lookup on a list of (vertex, wo, k1) queries and writes the
// groups it formed, so tests can pin the WGSL lookup to BakedMesh::lookup_with_k1.
//
// Bindings (group 2):
//   0  queries  storage read array<ProbeQuery>
//   1  results  storage read_write array<ProbeResult>

struct ProbeQuery {
    wo_world: vec3<f32>,
    vertex: u32,
    k1_dir_world: vec3<f32>,
    pad: u32,
}

struct ProbeResult {
    weight: vec4<f32>,
    k: vec4<u32>,
    dir: array<vec4<f32>, 4>,
    radiance: vec4<f32>,
    len: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(2) @binding(0) var<storage, read> queries: array<ProbeQuery>;
@group(2) @binding(1) var<storage, read_write> results: array<ProbeResult>;

@compute @workgroup_size(64)
fn cs_probe(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&queries)) {
        return;
    }
    let q = queries[i];
    var l = table_lookup(q.vertex, q.wo_world, q.k1_dir_world);
    var r: ProbeResult;
    r.weight = l.weight;
    r.k = l.k;
    for (var g = 0u; g < 4u; g = g + 1u) {
        r.dir[g] = vec4<f32>(l.dir[g], 0.0);
    }
    r.radiance = vec4<f32>(lookup_radiance(l), 1.0);
    r.len = l.len;
    r.pad0 = 0u;
    r.pad1 = 0u;
    r.pad2 = 0u;
    results[i] = r;
}
