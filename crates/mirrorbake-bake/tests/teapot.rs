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

use mirrorbake_bake::{bake, BakeOptions, Bvh};
use mirrorbake_core::dirs::SampleLayout;
use mirrorbake_core::frame::{reflect, Frame};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Table, DEFAULT_OFFSET_SCALE};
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
        if dist > 0.0 && best.map_or(true, |(_, bt)| dist < bt) {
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

/// Per region: how many of its vertices have a sample whose first reflection lands on `target`
/// with the table saying k ≥ 2 there, and whether the table agrees with brute force on every
/// sample of those vertices.
fn region_self_reflects_on(t: &Teapot, name: &str, vertices: &[usize], target: Part) -> f64 {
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
            hits_target |= hit.is_some_and(|(tri, _)| t.triangle_part[tri] == target);
        }
        with_target += usize::from(hits_target);
    }
    let share = with_target as f64 / vertices.len() as f64;
    println!("{name}: {with_target} of {} vertices self-reflect on the {target:?} ({:.0} %)", vertices.len(), 100.0 * share);
    share
}

/// Every `step`-th vertex of `part` that passes `keep(position, normal)`.
fn select(t: &Teapot, part: Part, step: usize, keep: impl Fn(Vec3, Vec3) -> bool) -> Vec<usize> {
    (0..t.mesh.vertex_count())
        .filter(|&v| t.vertex_part[v] == part && keep(t.mesh.positions()[v], t.mesh.normals()[v]))
        .step_by(step)
        .collect()
}

#[test]
fn geometry_probe() {
    let t = teapot();
    for part in [Part::Body, Part::Handle, Part::Spout] {
        let vs: Vec<usize> = (0..t.mesh.vertex_count()).filter(|&v| t.vertex_part[v] == part).collect();
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for &v in &vs {
            lo = lo.min(t.mesh.positions()[v]);
            hi = hi.max(t.mesh.positions()[v]);
        }
        println!("{part:?}: {} vertices, {lo} .. {hi}", vs.len());
    }
}
