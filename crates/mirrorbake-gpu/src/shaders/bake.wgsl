// bake.wgsl: the bake (mirrorbake-bake's bake_tile) in a compute pass, one invocation per
// (vertex, sample) of a batch of vertices: the sample's direction wo in the vertex's frame
// (frame_from_normal), its first ray r = reflect(−wo, n) from the vertex offset along its
// normal, and the mirror path from there (trace.wgsl's follow_path). The CPU quantises the exit
// directions (mirrorbake_core's ExitQuantizer, bit for bit the CPU bake's).
// Needs frame.options.y = K and frame.env.z = the origin offset (world units), as trace.wgsl.
//
// Bindings (group 1):
//   0  bake_vertices  storage array<vec4<f32>>: 2 per mesh vertex: position, unit normal
//   1  bake_samples   storage array<vec4<f32>>: the S sample directions wo, local (SampleLayout)
//   2  bake_out       storage read_write array<BakeSample>: one per sample of the batch
//   3  bake_batch     uniform BakeBatch

struct BakeBatch {
    first_vertex: u32,
    vertices: u32,
    samples: u32,
    // invocations per row of the dispatch (workgroups in x × 64): batches wider than the
    // device's workgroups-per-dimension limit run in several rows
    row: u32,
}

struct BakeSample {
    // where the path leaves the object (unit); meaningless for k = TRAPPED_K
    exit_dir: vec3<f32>,
    // reflections on the object, or TRAPPED_K
    k: u32,
}

@group(1) @binding(0) var<storage, read> bake_vertices: array<vec4<f32>>;
@group(1) @binding(1) var<storage, read> bake_samples: array<vec4<f32>>;
@group(1) @binding(2) var<storage, read_write> bake_out: array<BakeSample>;
@group(1) @binding(3) var<uniform> bake_batch: BakeBatch;

@compute @workgroup_size(64)
fn cs_bake(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.y * bake_batch.row + id.x;
    if (i >= bake_batch.vertices * bake_batch.samples) {
        return;
    }
    let v = bake_batch.first_vertex + i / bake_batch.samples;
    let p = bake_vertices[2u * v].xyz;
    let n = bake_vertices[2u * v + 1u].xyz;
    let f = frame_from_normal(n);
    let wo_local = bake_samples[i % bake_batch.samples].xyz;
    // Frame::to_world, term for term
    let wo = f.t * wo_local.x + f.b * wo_local.y + f.n * wo_local.z;
    let r = reflect_dir(-wo, n);
    let end = follow_path(p + frame.env.z * n, r);
    bake_out[i] = BakeSample(end.dir, end.k);
}
