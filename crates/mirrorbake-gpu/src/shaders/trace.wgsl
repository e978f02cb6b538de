// trace.wgsl: mirror paths against the mesh itself (mirrorbake-bake's Tracer::follow): an
// ordered closest-hit traversal of a binary BVH (bvh.rs) whose nodes hold both children's
// boxes, with the Möller–Trumbore test of mirrorbake-bake's bvh.rs (barycentric tolerance −1e-6,
// so rays through a shared edge hit).
// Needs frame.options.y = K and frame.env.z = the secondary-ray origin offset (world units).
//
// Bindings (group 3):
//   0  bvh_words  storage array<vec4<u32>>: 4 per inner node (bvh.rs GpuBvhNode), per child
//                 its box (lo, hi) with lo.w the inner node's index or LEAF | its one triangle;
//                 node 0 is the root
//   1  bvh_tris   storage array<vec4<f32>>: 6 per triangle in leaf order: v0, v1, v2, n0, n1, n2

// The integers are stored as u32 (not bit-cast through f32: small ones are denormals, which a
// driver may flush).
@group(3) @binding(0) var<storage, read> bvh_words: array<vec4<u32>>;

// bvh.rs TRAVERSAL_STACK: bvh.rs hands over no tree with more levels of inner nodes than this
const TRAVERSAL_STACK: u32 = 96u;
// bvh.rs LEAF: a child that is one triangle (in leaf order)
const LEAF: u32 = 0x80000000u;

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

// Where the ray enters a box over t in [0, t_max]: the entry distance, or −1 for a miss.
fn box_entry(lo: vec3<f32>, hi: vec3<f32>, o: vec3<f32>, inv_d: vec3<f32>, t_max: f32) -> f32 {
    let a = (lo - o) * inv_d;
    let b = (hi - o) * inv_d;
    let tmin = min(a, b);
    let tmax = max(a, b);
    let t0 = max(max(tmin.x, tmin.y), max(tmin.z, 0.0));
    let t1 = min(min(tmax.x, tmax.y), min(tmax.z, t_max));
    return select(-1.0, t0, t0 <= t1);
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
    // At an inner node both children's boxes are tested, the walk goes into the nearer child
    // and pushes the farther with its entry distance; a leaf is one triangle test. Pops skip
    // what lies past the closest hit so far (the CPU walk's order, bvh.rs closest). One loop
    // for both kinds, so that invocations run in lockstep meet the triangle test once a step.
    var stack_node: array<u32, TRAVERSAL_STACK>;
    var stack_t: array<f32, TRAVERSAL_STACK>;
    var sp = 0u;
    var node = 0u;
    loop {
        var next = NO_HIT;
        if ((node & LEAF) != 0u) {
            let i = node & ~LEAF;
            let m = triangle_hit(i, o, d);
            if (m.det != 0.0 && m.b1 >= BARY_TOLERANCE && m.b2 >= BARY_TOLERANCE && 1.0 - m.b1 - m.b2 >= BARY_TOLERANCE && m.t > 0.0 && m.t < hit.t) {
                hit.tri = i;
                hit.t = m.t;
                hit.b1 = m.b1;
                hit.b2 = m.b2;
            }
        } else {
            let a_lo = bvh_words[4u * node];
            let a_hi = bvh_words[4u * node + 1u];
            let b_lo = bvh_words[4u * node + 2u];
            let b_hi = bvh_words[4u * node + 3u];
            let ta = box_entry(bitcast<vec3<f32>>(a_lo.xyz), bitcast<vec3<f32>>(a_hi.xyz), o, inv_d, hit.t);
            let tb = box_entry(bitcast<vec3<f32>>(b_lo.xyz), bitcast<vec3<f32>>(b_hi.xyz), o, inv_d, hit.t);
            if (ta >= 0.0 && tb >= 0.0) {
                let a_first = ta <= tb;
                next = select(b_lo.w, a_lo.w, a_first);
                stack_node[sp] = select(a_lo.w, b_lo.w, a_first);
                stack_t[sp] = max(ta, tb);
                sp = sp + 1u;
            } else if (ta >= 0.0) {
                next = a_lo.w;
            } else if (tb >= 0.0) {
                next = b_lo.w;
            }
        }
        // Otherwise the nearest pushed node not past the closest hit, if any
        while (next == NO_HIT && sp > 0u) {
            sp = sp - 1u;
            if (stack_t[sp] <= hit.t) {
                next = stack_node[sp];
            }
        }
        if (next == NO_HIT) {
            break;
        }
        node = next;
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
