//! The built-in meshes: the teapot against its properties and against `../shared`'s teapot.obj,
//! the closed-form scenes against their documented geometry.

use mirrorbake_assets::{builtin_mesh, load_mesh, BUILTIN_MESHES};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use std::collections::HashMap;
use std::path::PathBuf;

fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

fn teapot() -> Mesh {
    builtin_mesh("teapot").unwrap()
}

fn bounds(p: &[Vec3]) -> (Vec3, Vec3) {
    p.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)))
}

/// Undirected edges used by exactly one triangle.
fn boundary_edge_count(mesh: &Mesh) -> usize {
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in mesh.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    edges.values().filter(|&&n| n == 1).count()
}

/// Nearest-point queries on a point set through a uniform hash grid.
struct PointGrid {
    cell: f32,
    cells: HashMap<[i32; 3], Vec<Vec3>>,
}

impl PointGrid {
    fn new(points: &[Vec3], cell: f32) -> PointGrid {
        let mut cells: HashMap<[i32; 3], Vec<Vec3>> = HashMap::new();
        for p in points {
            cells.entry(Self::key(*p, cell)).or_default().push(*p);
        }
        PointGrid { cell, cells }
    }
    fn key(p: Vec3, cell: f32) -> [i32; 3] {
        (p / cell).floor().as_ivec3().to_array()
    }
    /// Distance to the nearest point within one cell's reach (∞ if none).
    fn nearest(&self, p: Vec3) -> f32 {
        let k = Self::key(p, self.cell);
        let mut best = f32::INFINITY;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for q in list {
                            best = best.min(q.distance(p));
                        }
                    }
                }
            }
        }
        best
    }
}

#[test]
fn teapot_has_the_papers_vertex_count() {
    let mesh = teapot();
    // 12,801 unique positions (the paper) + the handle/body contact vertex split in two
    assert_eq!(mesh.vertex_count(), 12_802);
    assert_eq!(mesh.triangle_count(), 25_440);
    let mut unique: Vec<[u32; 3]> = mesh.positions().iter().map(|p| p.to_array().map(f32::to_bits)).collect();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), 12_801);
}

#[test]
fn teapot_is_centred_with_extent_two() {
    let mesh = teapot();
    let (lo, hi) = bounds(mesh.positions());
    let centre = (lo + hi) * 0.5;
    assert!(centre.length() < 1e-5, "centre {centre}");
    let extent = hi - lo;
    assert!((extent.max_element() - 2.0).abs() < 1e-5, "extent {extent}");
    // The largest extent is along X (spout tip to handle), Y is up
    assert!((extent.x - 2.0).abs() < 1e-5 && extent.y < extent.x && extent.z < extent.x, "extent {extent}");
}

#[test]
fn teapot_spout_points_toward_plus_x() {
    let mesh = teapot();
    let tip = mesh.positions().iter().copied().max_by(|a, b| a.x.total_cmp(&b.x)).unwrap();
    // The spout's tip is the rightmost point, above the middle; the handle is on the −X side
    assert!(tip.y > 0.0 && tip.x > 0.99, "tip {tip}");
    let left = mesh.positions().iter().copied().min_by(|a, b| a.x.total_cmp(&b.x)).unwrap();
    assert!(left.x < -0.99 && left.z.abs() < 0.2, "handle extreme {left}");
}

#[test]
fn teapot_normals_point_outward() {
    let mesh = teapot();
    let (p, n) = (mesh.positions(), mesh.normals());
    let centroid = p.iter().copied().sum::<Vec3>() / p.len() as f32;
    let outward: f32 = p.iter().zip(n).map(|(p, n)| n.dot(*p - centroid)).sum();
    assert!(outward > 0.0, "sum n·(p − c) = {outward}");
    // Winding agrees with the normals: each triangle's geometric normal faces its vertex normals
    let agree = mesh
        .triangles()
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| p[i as usize]);
            let ng = (b - a).cross(c - a);
            ng.dot(n[t[0] as usize] + n[t[1] as usize] + n[t[2] as usize]) > 0.0
        })
        .count();
    // except the 80 rim triangles along the lid-to-rim seam: the surface folds back 180° there
    // (lid going down, rim going up), so the welded seam normals are an average of opposites
    assert!(agree + 80 >= mesh.triangle_count(), "{agree} of {} triangles agree", mesh.triangle_count());
    // The pole vertices (lid knob top, bottom centre) get sane vertical normals
    let top = (0..p.len()).max_by(|&a, &b| p[a].y.total_cmp(&p[b].y)).unwrap();
    let bottom = (0..p.len()).min_by(|&a, &b| p[a].y.total_cmp(&p[b].y)).unwrap();
    assert!(n[top].dot(Vec3::Y) > 0.999, "top pole normal {}", n[top]);
    assert!(n[bottom].dot(Vec3::NEG_Y) > 0.99, "bottom pole normal {}", n[bottom]);
}

#[test]
fn teapot_is_welded() {
    let mesh = teapot();
    // Open boundaries left: the spout's two ends and the handle's two ends (they pierce the body)
    // and nothing else, 40 edges each (2 patches × 20): an unsnapped lid-to-rim seam would add 160
    let boundary = boundary_edge_count(&mesh);
    assert_eq!(boundary, 4 * 40, "boundary edges");
}

#[test]
fn teapot_welds_at_any_resolution() {
    for n in [2usize, 5, 12] {
        let mesh = mirrorbake_assets::builtin::teapot::teapot_with_segments(n);
        assert_eq!(mesh.triangle_count(), 64 * n * n - 8 * n, "n = {n}");
        assert_eq!(boundary_edge_count(&mesh), 8 * n, "n = {n}");
        let (lo, hi) = bounds(mesh.positions());
        assert!(((hi - lo).max_element() - 2.0).abs() < 1e-5 && ((lo + hi) * 0.5).length() < 1e-5);
    }
}

#[test]
fn teapot_matches_shared_obj() {
    let path = shared_dir().join("assets/mesh/teapot.obj");
    if !path.exists() {
        eprintln!("skipped: {} is absent", path.display());
        return;
    }
    let shared = load_mesh(path.to_str().unwrap()).unwrap();
    let mesh = teapot();
    let (lo_a, hi_a) = bounds(mesh.positions());
    let (lo_b, hi_b) = bounds(shared.positions());
    assert!((lo_a - lo_b).abs().max_element() < 1e-3 && (hi_a - hi_b).abs().max_element() < 1e-3, "bounds {lo_a} {hi_a} vs {lo_b} {hi_b}");
    let count_ratio = mesh.vertex_count() as f32 / shared.vertex_count() as f32;
    assert!((count_ratio - 1.0).abs() < 0.01, "{} vs {} vertices", mesh.vertex_count(), shared.vertex_count());
    // Every built-in vertex lies on the shared surface (at one of its vertices)
    let grid = PointGrid::new(shared.positions(), 0.02);
    let worst = mesh.positions().iter().map(|p| grid.nearest(*p)).fold(0.0f32, f32::max);
    eprintln!("teapot: max distance to the shared teapot.obj vertices = {worst:e}");
    assert!(worst < 1e-3, "max distance {worst}");
    // ... and the other way round, with matching normals
    let grid = PointGrid::new(mesh.positions(), 0.02);
    let worst_back = shared.positions().iter().map(|p| grid.nearest(*p)).fold(0.0f32, f32::max);
    assert!(worst_back < 1e-3, "max distance back {worst_back}");
    let mut by_pos: HashMap<[u32; 3], Vec<Vec3>> = HashMap::new();
    for (p, n) in shared.positions().iter().zip(shared.normals()) {
        by_pos.entry(p.to_array().map(|c| (c * 1e4).round() as i32 as u32)).or_default().push(*n);
    }
    let mut worst_normal: f32 = 1.0;
    for (p, n) in mesh.positions().iter().zip(mesh.normals()) {
        if let Some(ns) = by_pos.get(&p.to_array().map(|c| (c * 1e4).round() as i32 as u32)) {
            worst_normal = worst_normal.min(ns.iter().map(|m| m.dot(*n)).fold(-1.0, f32::max));
        }
    }
    eprintln!("teapot: min normal agreement with the shared teapot.obj = {worst_normal}");
    assert!(worst_normal > 0.99, "normal agreement {worst_normal}");
}

#[test]
fn sphere_normals_are_radial() {
    let mesh = builtin_mesh("sphere").unwrap();
    assert!((2_000..=5_000).contains(&mesh.vertex_count()), "{} vertices", mesh.vertex_count());
    for (p, n) in mesh.positions().iter().zip(mesh.normals()) {
        assert!((p.length() - 1.0).abs() < 1e-6, "radius {}", p.length());
        assert!((*n - p.normalize()).length() < 1e-6);
    }
    // Outward winding
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| mesh.positions()[i as usize]);
        assert!((b - a).cross(c - a).dot(a + b + c) > 0.0);
    }
    assert_eq!(boundary_edge_count(&mesh), 0);
}

#[test]
fn mirrors_are_two_facing_squares() {
    let mesh = builtin_mesh("mirrors").unwrap();
    let (p, n) = (mesh.positions(), mesh.normals());
    assert_eq!(mesh.triangle_count(), 16);
    for (p, n) in p.iter().zip(n) {
        assert!(p.x.abs() <= 5.0 && p.z.abs() <= 5.0);
        match p.y {
            0.0 => assert_eq!(*n, Vec3::Y),
            1.0 => assert_eq!(*n, Vec3::NEG_Y),
            y => panic!("vertex at y = {y}"),
        }
    }
    let (lo, hi) = bounds(p);
    assert_eq!((lo, hi), (Vec3::new(-5.0, 0.0, -5.0), Vec3::new(5.0, 1.0, 5.0)));
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| p[i as usize]);
        assert!((b - a).cross(c - a).normalize().dot(n[t[0] as usize]) > 0.999, "winding");
    }
}

#[test]
fn corner_is_three_perpendicular_squares() {
    let mesh = builtin_mesh("corner").unwrap();
    let (p, n) = (mesh.positions(), mesh.normals());
    assert_eq!(mesh.triangle_count(), 96);
    let mut area = [0.0f32; 3];
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| p[i as usize]);
        let ng = (b - a).cross(c - a);
        let normal = n[t[0] as usize];
        let axis = normal.to_array().iter().position(|&c| c == 1.0).expect("normal is an axis");
        assert!(t.iter().all(|&i| p[i as usize][axis] == 0.0 && n[i as usize] == normal));
        assert!(ng.normalize().dot(normal) > 0.999, "winding");
        area[axis] += ng.length() / 2.0;
    }
    assert_eq!(area, [16.0; 3]);
    assert!(p.iter().all(|p| p.min_element() >= 0.0 && p.max_element() <= 4.0));
}

#[test]
fn every_builtin_name_loads() {
    for name in BUILTIN_MESHES {
        let mesh = load_mesh(name).unwrap();
        assert_eq!(mesh.source(), *name);
    }
    assert!(builtin_mesh("kettle").is_none());
    let e = load_mesh("kettle").unwrap_err().to_string();
    assert!(e.contains("kettle") && e.contains("teapot"), "{e}");
}

#[test]
fn teapot_segments_builds_bigger_teapots_of_the_same_surface() {
    // 64 n² − 8 n triangles (the pole triangles dropped); n = 20 is the built-in teapot itself
    for n in [4usize, 10, 33] {
        let m = load_mesh(&format!("teapot:{n}")).unwrap();
        assert_eq!(m.triangle_count(), 64 * n * n - 8 * n, "teapot:{n}");
        assert_eq!(m.source(), format!("teapot:{n}"));
        // The same surface: the bounding box of the paper's teapot (largest extent 2, centred)
        let (lo, hi) = m.positions().iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        assert!(((hi - lo).max_element() - 2.0).abs() < 1e-3 && ((hi + lo) * 0.5).abs().max_element() < 1e-3, "teapot:{n}: {lo} .. {hi}");
    }
    let paper = load_mesh("teapot:20").unwrap();
    assert_eq!(paper.fingerprint(), load_mesh("teapot").unwrap().fingerprint());
    for bad in ["teapot:1", "teapot:401", "teapot:abc", "teapot:"] {
        let e = load_mesh(bad).unwrap_err().to_string();
        assert!(e.contains(bad) && e.contains("2..=400"), "{bad}: {e}");
    }
}
