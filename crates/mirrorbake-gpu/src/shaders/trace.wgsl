// trace.wgsl: mirror paths against the mesh itself (mirrorbake-bake's Tracer::follow): a
// stackless closest-hit traversal (miss links) of a binary BVH (bvh.rs) with the Möller–Trumbore test of
// mirrorbake-bake's bvh.rs (barycentric tolerance −1e-6, so rays through a shared edge hit).
// Needs frame.options.y = K and frame.env.z = the secondary-ray origin offset (world units).
//
// Bindings (group 3):
//   0  bvh_words  storage array<vec4<u32>>: 3 per node (bvh.rs GpuBvhNode): box, first index,
//                 primitive count, miss link;
//                 count 0 = inner node with children first and first + 1; node 0 is the root
//   1  bvh_tris   storage array<vec4<f32>>: 6 per triangle in leaf order: v0, v1, v2, n0, n1, n2

// The integers are stored as u32 (not bit-cast through f32: small ones are denormals, which a
// driver may flush).
struct BvhNode {
    lo: vec3<f32>,
    first: u32,
    hi: vec3<f32>,
    count: u32,
    // next node once this subtree is done or missed; 0xffffffff ends the walk
    miss: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(3) @binding(0) var<storage, read> bvh_words: array<vec4<u32>>;

fn bvh_node(i: u32) -> BvhNode {
    let a = bvh_words[3u * i];
    let b = bvh_words[3u * i + 1u];
    let c = bvh_words[3u * i + 2u];
    var n: BvhNode;
    n.lo = bitcast<vec3<f32>>(a.xyz);
    n.first = a.w;
    n.hi = bitcast<vec3<f32>>(b.xyz);
    n.count = b.w;
    n.miss = c.x;
    return n;
}
@group(3) @binding(1) var<storage, read> bvh_tris: array<vec4<f32>>;

const NO_HIT: u32 = 0xffffffffu;
const BARY_TOLERANCE: f32 = -1e-6;
const T_INFINITY: f32 = 1.0e30;

struct TraceHit {
    tri: u32,
    t: f32,
    b1: f32,
    b2: f32,
}

// The Möller–Trumbore solution for the ray and leaf-order triangle i, whether or not it lies
// inside: distance t, barycentrics b1, b2 of v1, v2, and det (0 for a ray in its plane).
struct TriangleHit {
    t: f32,
    b1: f32,
    b2: f32,
    det: f32,
}

fn triangle_hit(i: u32, o: vec3<f32>, d: vec3<f32>) -> TriangleHit {
    let v0 = bvh_tris[6u * i].xyz;
    let v1 = bvh_tris[6u * i + 1u].xyz;
    let v2 = bvh_tris[6u * i + 2u].xyz;
    // obvhs's RtTriangle layout: e1 = v0 − v1, e2 = v2 − v0, ng = e1 × e2
    let e1 = v0 - v1;
    let e2 = v2 - v0;
    let ng = cross(e1, e2);
    let c = v0 - o;
    let r = cross(d, c);
    var m: TriangleHit;
    m.det = dot(ng, d);
    let inv_det = 1.0 / m.det;
    m.b1 = dot(r, e2) * inv_det;
    m.b2 = dot(r, e1) * inv_det;
    m.t = dot(ng, c) * inv_det;
    return m;
}

// Whether the ray meets the node's box over t in [0, t_max].
fn box_hit(node: u32, o: vec3<f32>, inv_d: vec3<f32>, t_max: f32) -> bool {
    let n = bvh_node(node);
    let lo = (n.lo - o) * inv_d;
    let hi = (n.hi - o) * inv_d;
    let tmin = min(lo, hi);
    let tmax = max(lo, hi);
    let t0 = max(max(tmin.x, tmin.y), max(tmin.z, 0.0));
    let t1 = min(min(tmax.x, tmax.y), min(tmax.z, t_max));
    return t0 <= t1;
}

// Closest hit along o + t·d, t in (0, ∞).
fn trace_closest(o: vec3<f32>, d: vec3<f32>) -> TraceHit {
    var hit: TraceHit;
    hit.tri = NO_HIT;
    hit.t = T_INFINITY;
    hit.b1 = 0.0;
    hit.b2 = 0.0;
    // 1 / d with components clamped away from zero (as obvhs: |1/d| ≤ 1/ε)
    let eps = 1.1920929e-7;
    let sd = select(vec3<f32>(eps), vec3<f32>(-eps), d < vec3<f32>(0.0));
    let inv_d = 1.0 / select(d, sd, abs(d) < vec3<f32>(eps));
    // Stackless walk over the miss links (bvh.rs): into the left child on a box hit, else
    // (and after a leaf) along the miss link
    var node = 0u;
    loop {
        if (node == NO_HIT) {
            break;
        }
        let nd = bvh_node(node);
        let first = nd.first;
        let count = nd.count;
        let miss = nd.miss;
        if (!box_hit(node, o, inv_d, hit.t)) {
            node = miss;
            continue;
        }
        if (count == 0u) {
            node = first;
            continue;
        }
        node = miss;
        for (var i = first; i < first + count; i = i + 1u) {
            let m = triangle_hit(i, o, d);
            if (m.det != 0.0 && m.b1 >= BARY_TOLERANCE && m.b2 >= BARY_TOLERANCE && 1.0 - m.b1 - m.b2 >= BARY_TOLERANCE && m.t > 0.0 && m.t < hit.t) {
                hit.tri = i;
                hit.t = m.t;
                hit.b1 = m.b1;
                hit.b2 = m.b2;
            }
        }
    }
    return hit;
}

// Tracer::offset_origin: p offset along ng toward the side dir leaves from.
fn offset_origin(p: vec3<f32>, ng: vec3<f32>, dir: vec3<f32>) -> vec3<f32> {
    let side = select(-1.0, 1.0, dot(dir, ng) >= 0.0);
    return p + (side * frame.env.z) * ng;
}

// How a mirror path ended (mirrorbake-bake's PathEnd): k reflections, then out along dir;
// k = TRAPPED_K when it still hit the object after K reflections.
struct PathEnd {
    dir: vec3<f32>,
    k: u32,
    // rays traced
    rays: u32,
    // the material's reflectance over the reflections after the first, each at its own angle
    throughput: vec3<f32>,
}

// Tracer::follow after the first reflection (origin already offset): reflect about the
// interpolated shading normal at every hit until the ray leaves or still hits after K
// reflections.
fn follow_path(origin_in: vec3<f32>, dir_in: vec3<f32>) -> PathEnd {
    var o = origin_in;
    var d = dir_in;
    var k = 1u;
    let max_bounces = frame.options.y;
    var end: PathEnd;
    end.rays = 0u;
    end.throughput = vec3<f32>(1.0);
    loop {
        let h = trace_closest(o, d);
        end.rays = end.rays + 1u;
        if (h.tri == NO_HIT) {
            end.dir = d;
            end.k = k;
            return end;
        }
        if (k >= max_bounces) {
            end.dir = d;
            end.k = TRAPPED_K;
            return end;
        }
        let base = 6u * h.tri;
        let v0 = bvh_tris[base].xyz;
        let v1 = bvh_tris[base + 1u].xyz;
        let v2 = bvh_tris[base + 2u].xyz;
        let b0 = 1.0 - h.b1 - h.b2;
        let p = v0 * b0 + v1 * h.b1 + v2 * h.b2;
        var ng = normalize_or(cross(v1 - v0, v2 - v0), vec3<f32>(0.0));
        var n = normalize_or(bvh_tris[base + 3u].xyz * b0 + bvh_tris[base + 4u].xyz * h.b1 + bvh_tris[base + 5u].xyz * h.b2, ng);
        // Two-sided: the side the ray arrives from is the front
        if (dot(d, ng) > 0.0) {
            ng = -ng;
            n = -n;
        }
        end.throughput = end.throughput * reflectance(abs(dot(d, n)));
        let r = normalize(reflect_dir(d, n));
        o = offset_origin(p, ng, r);
        d = r;
        k = k + 1u;
    }
    return end;
}
