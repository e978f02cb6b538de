//! The built-in teapot's bake, against its geometry (the paper's figure: self-reflection at the
//! lid and the spout). Where one part of the teapot faces another, self-reflection must be in the
//! table: the spout and the body facing each other, the inside of the handle, the lid under its
//! knob. Where a vertex's hemisphere sees no other part of the mesh, it must not be: every sample
//! there has k = 1.
//!
//! Parts are found from the mesh itself: the body (rim, body, lid, bottom), the handle and the
//! spout are separate connected surfaces (crates/mirrorbake-assets/src/builtin/teapot.rs). Each
//! claim "sample s of vertex v self-reflects on part P" is checked by tracing that sample's
//! first reflected ray against every triangle, without the BVH, so a BVH or bake bug cannot
//! confirm itself.

use mirrorbake_bake::bvh::LeafSkip;
use mirrorbake_bake::first_hit::FirstRays;
use mirrorbake_bake::{bake, BakeOptions, Bvh, Tracer};
use mirrorbake_core::dirs::SampleLayout;
use mirrorbake_core::frame::{reflect, Frame};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::{interpolate, Mesh};
use mirrorbake_core::table::{BakeParams, Table, DEFAULT_OFFSET_SCALE, TRAPPED};
use std::sync::OnceLock;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Body,
    Handle,
    Spout,
}

struct Teapot {
    mesh: Mesh,
    table: Table,
    /// Part of each vertex and of each triangle.
    vertex_part: Vec<Part>,
    triangle_part: Vec<Part>,
}

fn teapot() -> &'static Teapot {
    static T: OnceLock<Teapot> = OnceLock::new();
    T.get_or_init(|| {
        let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
        let table = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap().table;
        let vertex_part = parts(&mesh);
        let triangle_part = mesh.triangles().iter().map(|t| vertex_part[t[0] as usize]).collect();
        Teapot { mesh, table, vertex_part, triangle_part }
    })
}

/// Connected components of the triangle graph (union-find over shared vertices), named by
/// where they sit: the largest is the body, the one reaching furthest toward +X the spout, the
/// one reaching furthest toward −X the handle.
fn parts(mesh: &Mesh) -> Vec<Part> {
    let n = mesh.vertex_count();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for t in mesh.triangles() {
        let a = find(&mut parent, t[0] as usize);
        for &j in &t[1..] {
            let b = find(&mut parent, j as usize);
            parent[b] = a;
        }
    }
    let roots: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
    let mut comps: Vec<(usize, usize, f32, f32)> = Vec::new(); // root, size, min x, max x
    for (i, &r) in roots.iter().enumerate() {
        let x = mesh.positions()[i].x;
        match comps.iter_mut().find(|c| c.0 == r) {
            Some(c) => {
                c.1 += 1;
                c.2 = c.2.min(x);
                c.3 = c.3.max(x);
            }
            None => comps.push((r, 1, x, x)),
        }
    }
    assert_eq!(comps.len(), 3, "the teapot should be body, handle and spout: {comps:?}");
    let body = comps.iter().max_by_key(|c| c.1).unwrap().0;
    let spout = comps.iter().max_by(|a, b| a.3.total_cmp(&b.3)).unwrap().0;
    let handle = comps.iter().min_by(|a, b| a.2.total_cmp(&b.2)).unwrap().0;
    assert!(body != spout && body != handle && spout != handle, "{comps:?}");
    roots.iter().map(|&r| if r == body { Part::Body } else if r == spout { Part::Spout } else { Part::Handle }).collect()
}

/// Closest hit of a ray against every triangle (Möller–Trumbore, no BVH): (triangle, t).
fn brute_force_hit(mesh: &Mesh, o: Vec3, d: Vec3) -> Option<(usize, f32)> {
    let p = mesh.positions();
    let mut best: Option<(usize, f32)> = None;
    for (i, t) in mesh.triangles().iter().enumerate() {
        let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
        let (e1, e2) = (b - a, c - a);
        let q = d.cross(e2);
        let det = e1.dot(q);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / det;
        let s = o - a;
        let u = s.dot(q) * inv;
        let r = s.cross(e1);
        let v = d.dot(r) * inv;
        if u < -1e-6 || v < -1e-6 || u + v > 1.0 + 1e-6 {
            continue;
        }
        let dist = e2.dot(r) * inv;
        if dist > 0.0 && !matches!(best, Some((_, bt)) if bt <= dist) {
            best = Some((i, dist));
        }
    }
    best
}

/// The first reflected ray of sample `s` at vertex `v`, as the bake traces it.
fn first_ray(mesh: &Mesh, layout: SampleLayout, v: usize, s: u32) -> (Vec3, Vec3) {
    let (p, n) = (mesh.positions()[v], mesh.normals()[v]);
    let wo = Frame::from_normal(n).to_world(layout.direction(s));
    (p + DEFAULT_OFFSET_SCALE * mesh.extent() * n, reflect(-wo, n))
}

/// For the vertices of one region: checks the table against brute force on every sample (k = 1
/// exactly where the first reflected ray leaves the object) and returns the share of vertices
/// with a sample that self-reflects on what `target(triangle, hit point)` accepts.
fn region_self_reflects_on(t: &Teapot, name: &str, vertices: &[usize], target: impl Fn(usize, Vec3) -> bool) -> f64 {
    assert!(vertices.len() >= 5, "region {name}: only {} vertices selected", vertices.len());
    let layout = t.table.header.params.layout;
    let mut with_target = 0;
    for &v in vertices {
        let k = t.table.k_of(v);
        let mut hits_target = false;
        for s in 0..layout.count() as u32 {
            let (o, d) = first_ray(&t.mesh, layout, v, s);
            let hit = brute_force_hit(&t.mesh, o, d);
            // The table's k = 1 means "the first reflected ray leaves the object": brute force
            // must agree on every sample.
            assert_eq!(k[s as usize] == 1, hit.is_none(), "region {name}, vertex {v}, sample {s}: table k = {}, brute-force hit {hit:?}", k[s as usize]);
            hits_target |= hit.is_some_and(|(tri, dist)| target(tri, o + dist * d));
        }
        with_target += usize::from(hits_target);
    }
    let share = with_target as f64 / vertices.len() as f64;
    println!("{name}: {with_target} of {} vertices self-reflect there ({:.0} %)", vertices.len(), 100.0 * share);
    share
}

/// Vertices of `part` that pass `keep(position, normal)`, thinned to about `count`.
fn select(t: &Teapot, part: Part, count: usize, keep: impl Fn(Vec3, Vec3) -> bool) -> Vec<usize> {
    let all: Vec<usize> = (0..t.mesh.vertex_count()).filter(|&v| t.vertex_part[v] == part && keep(t.mesh.positions()[v], t.mesh.normals()[v])).collect();
    let step = (all.len() / count).max(1);
    all.into_iter().step_by(step).collect()
}

/// The body's axis (x, z): the centre of its bounding box in x and z.
fn axis(t: &Teapot) -> (f32, f32) {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for v in 0..t.mesh.vertex_count() {
        if t.vertex_part[v] == Part::Body {
            lo = lo.min(t.mesh.positions()[v]);
            hi = hi.max(t.mesh.positions()[v]);
        }
    }
    ((lo.x + hi.x) / 2.0, (lo.z + hi.z) / 2.0)
}

#[test]
fn self_reflection_is_baked_where_parts_face_each_other() {
    let t = teapot();
    let part = |tri: usize| t.triangle_part[tri];
    let (ax, az) = axis(t);
    let radial = |p: Vec3| ((p.x - ax).powi(2) + (p.z - az).powi(2)).sqrt();

    // The body beside the spout's root, facing it (+X), at the spout's height.
    let body = select(t, Part::Body, 30, |p, n| n.x > 0.6 && p.y > -0.25 && p.y < 0.2 && p.z.abs() < 0.12);
    let body_sees_spout = region_self_reflects_on(t, "body facing the spout", &body, |tri, _| part(tri) == Part::Spout);
    // The spout's underside and back, facing the body (−X).
    let spout = select(t, Part::Spout, 30, |_, n| n.x < -0.5);
    let spout_sees_body = region_self_reflects_on(t, "spout facing the body", &spout, |tri, _| part(tri) == Part::Body);
    // The inside of the handle: its normals face +X, toward the body.
    let handle = select(t, Part::Handle, 30, |_, n| n.x > 0.5);
    let handle_sees_body = region_self_reflects_on(t, "inside of the handle", &handle, |tri, _| part(tri) == Part::Body);
    // The lid around the knob's base: high, near the axis but off it, facing up; the knob is the
    // part of the lid above the vertex, near the axis.
    let lid = select(t, Part::Body, 30, |p, n| p.y > 0.3 && n.y > 0.7 && radial(p) > 0.05 && radial(p) < 0.3);
    let lid_sees_knob = region_self_reflects_on(t, "lid around the knob", &lid, |tri, q| part(tri) == Part::Body && radial(q) < 0.12 && q.y > 0.3);
    // Measured: 100 % in the first three regions, 70 % on the lid (the outer vertices of the
    // ring see the knob only at grazing angles the 16 rings do not sample). Every vertex of the
    // first three regions faces the other part over a wide solid angle, so all of them must.
    assert_eq!(body_sees_spout, 1.0, "some body vertices facing the spout never reflect it");
    assert_eq!(spout_sees_body, 1.0, "some spout vertices facing the body never reflect it");
    assert_eq!(handle_sees_body, 1.0, "some vertices inside the handle never reflect the body");
    assert!(lid_sees_knob >= 0.5, "only {:.0} % of the lid vertices around the knob reflect it", 100.0 * lid_sees_knob);
}

#[test]
fn a_vertex_that_sees_no_other_part_has_only_k_1() {
    let t = teapot();
    // The body's most −Z vertex: the plane through it facing −Z supports the whole teapot.
    let v = (0..t.mesh.vertex_count()).min_by(|&a, &b| t.mesh.positions()[a].z.total_cmp(&t.mesh.positions()[b].z)).unwrap();
    let (p, n) = (t.mesh.positions()[v], t.mesh.normals()[v]);
    println!("vertex {v} at {p}, normal {n}");
    // Verify the premise with the BVH on a dense direction set (8,193 directions, 32 × the bake's).
    let bvh = Bvh::build(&t.mesh);
    let dense = SampleLayout::LatLong { azimuths: 128, rings: 64 };
    let hits = (0..dense.count() as u32)
        .filter(|&s| {
            let (o, d) = first_ray(&t.mesh, dense, v, s);
            bvh.intersect(o, d, f32::INFINITY).is_some()
        })
        .count();
    assert_eq!(hits, 0, "vertex {v}'s hemisphere sees the teapot in {hits} of {} directions: pick another vertex", dense.count());
    let k = t.table.k_of(v);
    assert!(k.iter().all(|&k| k == 1), "vertex {v}: {k:?}");
}

#[test]
fn teapot_self_reflecting_share_is_reported() {
    let t = teapot();
    let hist = t.table.k_histogram();
    let total = t.table.k.len() as f64;
    let k2 = hist[2..].iter().sum::<u64>() as f64 / total;
    let trapped = hist[0] as f64 / total;
    println!("k >= 2: {:.3} %, trapped {:.3} %, histogram {hist:?}", 100.0 * k2, 100.0 * trapped);
    // Trapped samples by ring (0 = the zenith, 16 = the horizon): about even across rings, as if
    // whole vertices were trapped: presumably the parts of the spout and handle tubes that lie
    // inside the closed body (not verified here).
    let SampleLayout::LatLong { azimuths, .. } = t.table.header.params.layout;
    let rings = t.table.header.params.layout.count() / azimuths as usize;
    let s_count = t.table.sample_count();
    let mut by_ring = vec![0u64; rings + 1];
    for (i, &k) in t.table.k.iter().enumerate() {
        if k == TRAPPED {
            let s = i % s_count;
            by_ring[if s == 0 { 0 } else { 1 + (s - 1) / azimuths as usize }] += 1;
        }
    }
    println!("trapped by ring: {by_ring:?}");
    // The teapot is mostly convex: most samples leave at once; ~14.6 % self-reflecting (the
    // spout, handle, lid and rim) was measured. A bake that lost its self-reflection (0 %) or
    // hit itself everywhere (offset too small) falls outside.
    assert!(k2 > 0.05 && k2 < 0.30, "k >= 2 share {k2}");
    assert!(hist[1] as f64 / total > 0.6, "k = 1 share {}", hist[1] as f64 / total);
}

/// The 8-wide AVX2 walk (`bvh/wide.rs`) against the 4-wide one on every first ray of the
/// bake and on rays from all around the mesh: the same triangle, distance and barycentrics bit
/// for bit, also where two triangles are hit at exactly the same distance (both walks name the
/// lower index, `RayData::nearer_triangle`), so the tables do not depend on the CPU's width.
#[test]
fn the_8_wide_walk_finds_the_4_wide_walks_hits() {
    // The teapot, and the corner, whose flat walls and symmetric rays meet many shared edges
    // exactly (there the two walks used to name different triangles, and the tables differed)
    for name in ["teapot", "corner"] {
        let mesh = mirrorbake_assets::load_mesh(name).unwrap();
        let wide = Bvh::build_with(&mesh, true);
        if !wide.is_wide() {
            eprintln!("SKIP the_8_wide_walk_finds_the_4_wide_walks_hits: this CPU has no AVX2");
            return;
        }
        let narrow = Bvh::build_with(&mesh, false);
        assert!(!narrow.is_wide());
        let params = BakeParams::paper();
        let offset = params.offset_scale * mesh.extent();
        let dirs: Vec<Vec3> = (0..params.layout.count() as u32).map(|i| params.layout.direction(i)).collect();
        let mut hits = 0usize;
        let mut check = |o: Vec3, d: Vec3| {
            let (a, b) = (narrow.intersect(o, d, f32::INFINITY), wide.intersect(o, d, f32::INFINITY));
            assert_eq!(a.map(|h| (h.triangle, h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits())), b.map(|h| (h.triangle, h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits())), "{name}: ray {d} from {o}");
            hits += usize::from(a.is_some());
        };
        for v in (0..mesh.vertex_count()).step_by(if name == "teapot" { 3 } else { 1 }) {
            let (p, n) = (mesh.positions()[v], mesh.normals()[v]);
            let frame = Frame::from_normal(n);
            for w in &dirs {
                check(p + offset * n, reflect(-frame.to_world(*w), n));
            }
        }
        // From outside, toward the mesh
        for i in 0..20_000 {
            let (o, d) = ray_from_outside(&mesh, i);
            check(o, d);
        }
        assert!(hits > 10_000, "{name}: {hits} hits");
    }
}

/// A hit's triangle and barycentrics, which the walks read from the leaf lane they hit, name
/// the point where the ray meets the surface: b1, b2 and 1 − b1 − b2 within the triangle and
/// v0 + b1 (v1 − v0) + b2 (v2 − v0) at origin + t · dir, for both trees, on rays from all
/// around the teapot. A hit named by the wrong leaf, lane or barycentric order lands elsewhere.
#[test]
fn hits_name_the_triangle_and_barycentrics_where_the_ray_meets_the_surface() {
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let (lo, hi) = mesh.bounds();
    let (centre, extent) = (0.5 * (lo + hi), (hi - lo).length());
    for wide in [false, true] {
        let bvh = Bvh::build_with(&mesh, wide);
        let mut hits = 0;
        for i in 0..20_000 {
            let (t, d) = spread_direction(i);
            // Aimed past the centre by up to a third of the extent, so rays graze and miss too
            let aim = centre + 0.33 * extent * Vec3::new((2.1 * t).sin(), (1.7 * t).cos(), (2.9 * t).sin());
            let o = aim - 2.0 * extent * d;
            let Some(h) = bvh.intersect(o, d, f32::INFINITY) else { continue };
            hits += 1;
            let [i0, i1, i2] = mesh.triangles()[h.triangle as usize].map(|i| mesh.positions()[i as usize]);
            let b0 = 1.0 - h.b1 - h.b2;
            assert!([b0, h.b1, h.b2].iter().all(|&b| b >= -1e-5), "ray {i}: barycentrics {b0}, {}, {} outside triangle {}", h.b1, h.b2, h.triangle);
            let on_surface = i0 + h.b1 * (i1 - i0) + h.b2 * (i2 - i0);
            let on_ray = o + h.t * d;
            assert!((on_surface - on_ray).length() < 1e-5 * extent, "ray {i} (wide: {wide}): {on_surface} on triangle {} but {on_ray} on the ray", h.triangle);
        }
        assert!(hits > 5_000, "only {hits} of 20,000 rays hit the teapot");
    }
}

/// A surface point is made from the BVH's copy of each triangle's corners (`Corners`), not
/// from the mesh: it must be the mesh's point, shading normal and face normal at the hit, bit
/// for bit, facing the ray. A copy with a corner, a triangle or a normal out of place, or an
/// order of operations of its own, gives other bits.
#[test]
fn a_surface_point_is_the_meshs_point_and_normals_at_the_hit() {
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let bvh = Bvh::build(&mesh);
    let tracer = Tracer::new(&mesh, &bvh);
    let mut hits = 0;
    for i in 0..5_000 {
        let (o, d) = ray_from_outside(&mesh, i);
        let Some(sp) = tracer.hit_point(o, d) else { continue };
        hits += 1;
        let (t, h) = (sp.hit.triangle as usize, sp.hit);
        let p = interpolate(mesh.triangles()[t].map(|v| mesh.positions()[v as usize]), h.b1, h.b2);
        let (mut n, mut ng) = (mesh.shading_normal(t, h.b1, h.b2), mesh.face_normal(t));
        if d.dot(ng) > 0.0 {
            (n, ng) = (-n, -ng);
        }
        assert_eq!((sp.p, sp.n, sp.ng), (p, n, ng), "ray {i}, triangle {t}");
    }
    assert!(hits > 1_000, "only {hits} of 5,000 rays hit the teapot");
}

/// The binary tree is built in parallel (obvhs's `parallel` feature: PLOC, reinsertion's
/// candidate search and sorts); it must come out the same on any number of threads, or the
/// GPU's BVH, which walks it as is, would depend on the machine. 518,400 triangles: PLOC works
/// in parallel from 500,000.
#[test]
fn the_binary_tree_is_the_same_on_any_number_of_threads() {
    let mesh = &mirrorbake_assets::load_mesh("teapot:90").unwrap();
    let triangles = mirrorbake_bake::bvh::mesh_triangles(mesh);
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let tree = pool.install(|| mirrorbake_bake::bvh::binary_tree(&triangles));
        let nodes: Vec<([u32; 6], u32, u32)> = tree
            .nodes
            .iter()
            .map(|n| {
                let (lo, hi) = (n.aabb.min, n.aabb.max);
                ([lo.x, lo.y, lo.z, hi.x, hi.y, hi.z].map(f32::to_bits), n.first_index, n.prim_count)
            })
            .collect();
        (nodes, tree.primitive_indices.clone())
    };
    let one = on(1);
    assert_eq!(one.1.len(), triangles.len());
    assert!(one.1.len() > 500_000);
    for threads in [2, 3] {
        assert!(on(threads) == one, "the tree built on {threads} threads differs from the one built on 1");
    }
}

/// The any-hit query (`occluded`: the 8-wide walk ended at its first hit where the CPU has AVX2,
/// the 4-wide one in the second BVH) says a ray hits exactly when the closest-hit query finds a
/// hit, for the first rays of the bake (also with the bake's skip list, as the ray after the K-th
/// reflection asks it when K = 1), rays leaving their hit points (the later rays) and rays from
/// outside; and over a shortened t_max, which must exclude the closest hit.
#[test]
fn the_any_hit_query_agrees_with_the_closest_hit_query() {
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let params = BakeParams::paper();
    let offset = params.offset_scale * mesh.extent();
    let dirs: Vec<Vec3> = (0..params.layout.count() as u32).map(|i| params.layout.direction(i)).collect();
    for bvh in [Bvh::build_with(&mesh, true), Bvh::build_with(&mesh, false)] {
        let (mut hits, mut misses) = (0usize, 0usize);
        let mut check = |o: Vec3, d: Vec3| {
            let hit = bvh.intersect(o, d, f32::INFINITY);
            assert_eq!(bvh.occluded(o, d, f32::INFINITY), hit.is_some(), "ray {d} from {o}, wide: {}", bvh.is_wide());
            match hit {
                Some(h) => {
                    hits += 1;
                    let shorter = 0.5 * h.t;
                    assert_eq!(bvh.occluded(o, d, shorter), bvh.intersect(o, d, shorter).is_some(), "ray {d} from {o} over t < {shorter}");
                }
                None => misses += 1,
            }
            hit
        };
        for v in (0..mesh.vertex_count()).step_by(7) {
            let (p, n) = (mesh.positions()[v], mesh.normals()[v]);
            let frame = Frame::from_normal(n);
            let o = p + offset * n;
            let mut skip = LeafSkip::default();
            bvh.leaves_below(o, n, p.dot(n) + 0.5 * offset, &mut skip);
            for w in dirs.iter().step_by(2) {
                let d = reflect(-frame.to_world(*w), n);
                let skipping = bvh.intersect_skipping(o, d, f32::INFINITY, &skip).is_some();
                assert_eq!(bvh.occluded_skipping(o, d, f32::INFINITY, &skip), skipping, "ray {d} from {o}, skipping {} leaves", skip.len());
                let Some(h) = check(o, d) else { continue };
                // On from the hit point, mirrored about the face, offset to the side it leaves
                let ng = mesh.face_normal(h.triangle as usize);
                let r = reflect(d, ng).normalize();
                let q = o + h.t * d + offset * if r.dot(ng) >= 0.0 { ng } else { -ng };
                check(q, r);
            }
        }
        for i in 0..5_000 {
            let (o, d) = ray_from_outside(&mesh, i);
            check(o, d);
        }
        // Both answers must have been exercised
        assert!(hits > 10_000 && misses > 10_000, "{hits} hits, {misses} misses");
    }
}

/// The i-th of a fixed spread of unit directions over the sphere, with the parameter t it was
/// made from (for tests that derive more from it).
fn spread_direction(i: usize) -> (f32, Vec3) {
    let t = i as f32 * 0.618_034;
    (t, Vec3::new(t.sin() * (1.3 * t).cos(), (0.7 * t).cos(), t.cos() * (1.1 * t).sin()).normalize())
}

/// A ray from well outside `mesh` toward its centre, along the i-th spread direction.
fn ray_from_outside(mesh: &Mesh, i: usize) -> (Vec3, Vec3) {
    let (lo, hi) = mesh.bounds();
    let d = spread_direction(i).1;
    (0.5 * (lo + hi) - 2.0 * (hi - lo).length() * d, d)
}

#[test]
fn a_big_trees_escape_cuts_hold_twice_the_boxes() {
    // Past 8 MB of tree (teapot:56's is about 12.3 MB, 200 k triangles) a vertex's cut may
    // hold 64 boxes, below it 32 (the teapot's is about 1.6 MB)
    for (name, boxes) in [("teapot", 32), ("teapot:56", 64)] {
        let bvh = Bvh::build_with(&mirrorbake_assets::load_mesh(name).unwrap(), true);
        if bvh.is_wide() {
            assert_eq!(bvh.cut_boxes(), boxes, "{name}: {} bytes of tree", bvh.walk_bytes());
        }
    }
}

#[test]
fn a_first_ray_the_escape_cut_lets_go_hits_nothing_and_the_walk_from_the_cut_finds_the_same_hit() {
    // The cut must only let go rays the walk finds no hit for (then the bake writes the k = 1
    // the walk would have), at the bake's offset and at one too small for the cut's margin
    // (where the leaves around the vertex stay in the cut as near leaves), and it must let go
    // most of the rays that do leave at once, or it is no use. The rays it
    // does not let go walk from its boxes: they must find the walk from the root's hit. The
    // cuts of a big tree (64 boxes) are tried on the teapot's tree too: they must let go more
    let params = BakeParams::paper();
    let dirs: Vec<Vec3> = (0..params.layout.count() as u32).map(|i| params.layout.direction(i)).collect();
    let mut shares = vec![];
    for (name, offset_scale, boxes) in [("teapot", DEFAULT_OFFSET_SCALE, 32), ("teapot", DEFAULT_OFFSET_SCALE, 64), ("teapot:6", DEFAULT_OFFSET_SCALE, 32), ("corner", DEFAULT_OFFSET_SCALE, 32), ("teapot", 1e-7, 32)] {
        let mesh = mirrorbake_assets::load_mesh(name).unwrap();
        let bvh = Bvh::build_with(&mesh, true);
        if !bvh.is_wide() {
            eprintln!("no AVX2 here: the escape cut is not used");
            return;
        }
        assert_eq!(bvh.cut_boxes(), 32, "{name}: a small tree's cuts hold 32 boxes");
        let bvh = bvh.with_cut_boxes(boxes);
        let tracer = Tracer::with_offset_scale(&mesh, &bvh, offset_scale);
        let mut first = FirstRays::default();
        let (mut let_go, mut leave, mut started) = (0usize, 0usize, 0usize);
        for v in 0..mesh.vertex_count() {
            first.prepare(&tracer, &dirs, v);
            for (s, &d) in first.dirs.iter().enumerate() {
                let hit = bvh.intersect(first.origin, d, f32::INFINITY);
                leave += usize::from(hit.is_none());
                // The walk from the cut's boxes (and past the leaves below the plane) finds the
                // walk from the root's hit: the same triangle (at a shared edge, the lower
                // index, whichever the walk reaches first) at the same distance bit for bit
                let from_cut = bvh.intersect_skipping(first.origin, d, f32::INFINITY, &first.skip);
                assert_eq!(from_cut.map(|h| (h.triangle, h.t.to_bits())), hit.map(|h| (h.triangle, h.t.to_bits())), "{name}: vertex {v} sample {s}");
                started += usize::from(!first.escapes(s) && first.skip.starts_from_cut());
                if first.escapes(s) {
                    let_go += 1;
                    assert!(hit.is_none(), "{name}: vertex {v} sample {s} was let go but hits triangle {}", hit.unwrap().triangle);
                }
            }
        }
        let share = let_go as f64 / leave as f64;
        shares.push(share);
        eprintln!("{name}, offset scale {offset_scale}, cuts of {boxes}: the cut let go {let_go} of the {leave} first rays that hit nothing ({:.1} %)", 100.0 * share);
        if offset_scale == DEFAULT_OFFSET_SCALE {
            assert!(share > 0.5, "{name}: the cut let go only {:.1} % of the rays that leave at once", 100.0 * share);
            assert!(started > 1_000, "{name}: only {started} rays walked from a cut");
        }
        eprintln!("{name}: {started} first rays walked from a cut");
    }
    assert!(shares[1] > shares[0], "cuts of 64 boxes let go {:.3} of the teapot's escaping rays, cuts of 32 {:.3}", shares[1], shares[0]);
}

#[test]
fn rays_walked_together_find_what_each_finds_alone() {
    // Bvh::trace_many interleaves up to four walks (the bake's later rays and the first rays a
    // cut does not let go); each must find what its own walk finds: the same triangle at the
    // same distance bit for bit, or for an any-hit query whether it hits, and nothing for a
    // ray that is not live. Mixed in groups: first rays from different vertices (their own
    // cuts and leaf skips), later rays from hit points, any-hit queries. On the 4-wide tree
    // (no AVX2, or MIRRORBAKE_BVH_WIDTH=4) the same calls are made one after another
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let params = BakeParams::paper();
    let dirs: Vec<Vec3> = (0..params.layout.count() as u32).map(|i| params.layout.direction(i)).collect();
    let none = LeafSkip::default();
    for bvh in [Bvh::build_with(&mesh, true), Bvh::build_with(&mesh, false)] {
        let tracer = Tracer::with_offset_scale(&mesh, &bvh, params.offset_scale);
        let mut firsts: Vec<FirstRays> = (0..4).map(|_| FirstRays::default()).collect();
        let (mut groups, mut hits, mut any_hits) = (0usize, 0usize, 0usize);
        for v in (0..mesh.vertex_count() - 4 * 97).step_by(23) {
            for (i, first) in firsts.iter_mut().enumerate() {
                first.prepare(&tracer, &dirs, v + 97 * i);
            }
            for s in (0..dirs.len()).step_by(5) {
                let mut rays: [(Vec3, Vec3, &LeafSkip, bool); 4] = std::array::from_fn(|i| {
                    let f = &firsts[i];
                    (f.origin, f.dirs[(s + 61 * i) % dirs.len()], &f.skip, false)
                });
                // Lane 1 a later ray from its first ray's hit; lane 2 an any-hit query; lane 3
                // not live every other group
                if let Some(h) = bvh.intersect_skipping(rays[1].0, rays[1].1, f32::INFINITY, rays[1].2) {
                    let ng = mesh.face_normal(h.triangle as usize);
                    let r = reflect(rays[1].1, ng).normalize();
                    let q = rays[1].0 + h.t * rays[1].1 + tracer.offset * if r.dot(ng) >= 0.0 { ng } else { -ng };
                    rays[1] = (q, r, &none, false);
                }
                rays[2].3 = true;
                let live = [true, true, true, s % 2 == 0];
                let together = bvh.trace_many(&rays, live);
                for (i, &(o, d, skip, any)) in rays.iter().enumerate() {
                    let at = format!("wide {}, vertex {}, sample {s}, lane {i}", bvh.is_wide(), v + 97 * i);
                    if !live[i] {
                        assert!(together[i].is_none(), "{at}: not live, yet a hit");
                    } else if any {
                        assert_eq!(together[i].is_some(), bvh.occluded_skipping(o, d, f32::INFINITY, skip), "{at}: any hit");
                        any_hits += usize::from(together[i].is_some());
                    } else {
                        let alone = bvh.intersect_skipping(o, d, f32::INFINITY, skip);
                        assert_eq!(together[i].map(|h| (h.triangle, h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits())), alone.map(|h| (h.triangle, h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits())), "{at}");
                        hits += usize::from(alone.is_some());
                    }
                }
                groups += 1;
            }
        }
        assert!(hits > 2_000 && any_hits > 500, "both answers must be exercised: {hits} closest hits, {any_hits} any hits in {groups} groups");
    }
}

#[test]
fn paths_followed_together_end_as_each_ends_alone() {
    // Tracer::follow_many runs paths bounce by bounce, their walks interleaved, dropping each
    // path as it ends: paths of different lengths side by side (escaping, bouncing, trapped)
    // must end as each does alone, with the same rays counted, at K = 1, 2 and 8
    let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
    let params = BakeParams::paper();
    let dirs: Vec<Vec3> = (0..params.layout.count() as u32).map(|i| params.layout.direction(i)).collect();
    for bvh in [Bvh::build_with(&mesh, true), Bvh::build_with(&mesh, false)] {
        let tracer = Tracer::with_offset_scale(&mesh, &bvh, params.offset_scale);
        let mut first = FirstRays::default();
        for max_bounces in [1u8, 2, 8] {
            let (mut mixed, mut trapped) = (0usize, 0usize);
            for v in (0..mesh.vertex_count()).step_by(11) {
                first.prepare(&tracer, &dirs, v);
                for s in 0..64 {
                    let paths: [(Vec3, Vec3, &LeafSkip); 4] = std::array::from_fn(|i| (first.origin, first.dirs[s + 64 * i], &first.skip));
                    let mut rays_together = 0;
                    let together = tracer.follow_many(paths, max_bounces, &mut rays_together);
                    let mut rays_alone = 0;
                    let alone = paths.map(|(o, d, skip)| tracer.follow_skipping(o, d, max_bounces, &mut rays_alone, skip));
                    assert_eq!(together, alone, "wide {}, K = {max_bounces}, vertex {v}, samples {s} + 64 i", bvh.is_wide());
                    assert_eq!(rays_together, rays_alone, "wide {}, K = {max_bounces}, vertex {v}, samples {s} + 64 i: rays", bvh.is_wide());
                    let ks: Vec<u8> = together.iter().map(|e| match e {
                        mirrorbake_bake::PathEnd::Exit { k, .. } => *k,
                        mirrorbake_bake::PathEnd::Trapped => TRAPPED,
                    }).collect();
                    mixed += usize::from(ks.iter().any(|&k| k != ks[0]));
                    trapped += ks.iter().filter(|&&k| k == TRAPPED).count();
                }
            }
            assert!(mixed > 500, "K = {max_bounces}: paths of different lengths together only {mixed} times");
            if max_bounces == 8 {
                assert!(trapped > 500, "K = 8: only {trapped} trapped paths");
            }
        }
    }
}
