//! Mesh files: a cube written by hand (or by a minimal writer here) in every format, loaded back;
//! glTF node transforms; and every kind of bad input, whose error must name the file.

use mirrorbake_assets::load_mesh;
use mirrorbake_core::glam::{Mat3, Mat4, Quat, Vec3};
use mirrorbake_core::mesh::Mesh;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The unit cube [0, 1]³: 8 corners (corner i = (i & 1, i >> 1 & 1, i >> 2 & 1)) and 6 quads,
/// each counter-clockwise seen from outside, with its outward normal.
fn cube() -> (Vec<Vec3>, Vec<([u32; 4], Vec3)>) {
    let corners: Vec<Vec3> = (0..8).map(|i| Vec3::new((i & 1) as f32, (i >> 1 & 1) as f32, (i >> 2 & 1) as f32)).collect();
    let mut quads = Vec::new();
    for axis in 0..3 {
        for side in 0..2u32 {
            let bit = 1u32 << axis;
            let (u, v) = (1u32 << ((axis + 1) % 3), 1u32 << ((axis + 2) % 3));
            let base = side * bit;
            let mut quad = [base, base + u, base + u + v, base + v];
            let mut normal = Vec3::ZERO;
            normal[axis] = if side == 1 { 1.0 } else { -1.0 };
            let [a, b, c, _] = quad.map(|i| corners[i as usize]);
            if (b - a).cross(c - a).dot(normal) < 0.0 {
                quad.reverse();
            }
            quads.push((quad, normal));
        }
    }
    (corners, quads)
}

fn cube_triangles() -> Vec<([u32; 3], Vec3)> {
    cube().1.into_iter().flat_map(|(q, n)| [([q[0], q[1], q[2]], n), ([q[0], q[2], q[3]], n)]).collect()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn load(path: &Path) -> Mesh {
    load_mesh(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"))
}

fn load_err(path: &Path) -> String {
    let e = load_mesh(path.to_str().unwrap()).expect_err("must fail").to_string();
    eprintln!("{e}");
    let name = path.file_name().unwrap().to_str().unwrap();
    assert!(e.contains(name), "error does not name {name}: {e}");
    e
}

/// Every vertex normal points away from the cube's centre, and every triangle is wound outward.
fn assert_outward(mesh: &Mesh) {
    let centre = Vec3::splat(0.5);
    for (p, n) in mesh.positions().iter().zip(mesh.normals()) {
        assert!(n.dot(*p - centre) > 0.0, "normal {n} at {p}");
    }
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| mesh.positions()[i as usize]);
        assert!((b - a).cross(c - a).dot((a + b + c) / 3.0 - centre) > 0.0, "winding of {t:?}");
    }
}

/// A smooth cube normal: corners get the normalised sum of their three faces' normals.
fn assert_smooth_corner_normals(mesh: &Mesh) {
    for (p, n) in mesh.positions().iter().zip(mesh.normals()) {
        let expected = (*p - Vec3::splat(0.5)).normalize();
        assert!((*n - expected).length() < 1e-5, "normal {n} at {p}, expected {expected}");
    }
}

fn obj_text(with_normals: bool) -> String {
    let (corners, quads) = cube();
    let mut s = String::from("# cube\nmtllib missing.mtl\no first\n");
    for p in &corners {
        writeln!(s, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for (_, n) in &quads {
        writeln!(s, "vn {} {} {}", n.x, n.y, n.z).unwrap();
    }
    for (f, (q, _)) in quads.iter().enumerate() {
        if f == 3 {
            s.push_str("o second\n");
        }
        if with_normals {
            writeln!(s, "f {}", q.iter().map(|i| format!("{}//{}", i + 1, f + 1)).collect::<Vec<_>>().join(" ")).unwrap();
        } else {
            writeln!(s, "f {}", q.iter().map(|i| (i + 1).to_string()).collect::<Vec<_>>().join(" ")).unwrap();
        }
    }
    s
}

#[test]
fn obj_round_trip_uses_vn_normals_and_merges_objects() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = load(&write(dir.path(), "cube.obj", obj_text(true).as_bytes()));
    // single_index: each (position, normal) pair is one vertex: 6 faces × 4 corners
    assert_eq!(mesh.vertex_count(), 24);
    assert_eq!(mesh.triangle_count(), 12);
    assert_outward(&mesh);
    // Face normals from `vn`, not smoothed
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| mesh.positions()[i as usize]);
        let ng = (b - a).cross(c - a).normalize();
        for &i in t {
            assert!((mesh.normals()[i as usize] - ng).length() < 1e-6);
        }
    }
}

#[test]
fn obj_without_normals_gets_smooth_ones() {
    let dir = tempfile::tempdir().unwrap();
    // Upper-case extension is accepted too
    let mesh = load(&write(dir.path(), "CUBE.OBJ", obj_text(false).as_bytes()));
    assert_eq!(mesh.triangle_count(), 12);
    assert!(mesh.vertex_count() <= 16, "{} vertices", mesh.vertex_count());
    assert_outward(&mesh);
}

fn ply_header(format: &str, vertices: usize, faces: usize, normals: bool) -> String {
    let mut s = format!("ply\nformat {format} 1.0\ncomment cube\nelement vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n");
    if normals {
        s.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    write!(s, "element face {faces}\nproperty list uchar int vertex_indices\nend_header\n").unwrap();
    s
}

fn ply_ascii(quads_as_polygons: bool) -> String {
    let (corners, quads) = cube();
    let mut s = ply_header("ascii", 8, if quads_as_polygons { 6 } else { 12 }, false);
    for p in &corners {
        writeln!(s, "{} {} {}", p.x, p.y, p.z).unwrap();
    }
    if quads_as_polygons {
        for (q, _) in &quads {
            writeln!(s, "4 {} {} {} {}", q[0], q[1], q[2], q[3]).unwrap();
        }
    } else {
        for (t, _) in cube_triangles() {
            writeln!(s, "3 {} {} {}", t[0], t[1], t[2]).unwrap();
        }
    }
    s
}

#[test]
fn ply_ascii_round_trip_fan_triangulates_polygons() {
    let dir = tempfile::tempdir().unwrap();
    for polygons in [true, false] {
        let mesh = load(&write(dir.path(), "cube.ply", ply_ascii(polygons).as_bytes()));
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (8, 12));
        assert_eq!(mesh.positions(), cube().0.as_slice());
        assert_outward(&mesh);
        assert_smooth_corner_normals(&mesh);
    }
}

#[test]
fn ply_binary_round_trip_keeps_file_normals() {
    // Per-vertex normals that are deliberately not the smooth ones: all +Y
    let (corners, _) = cube();
    let tris = cube_triangles();
    for (format, le) in [("binary_little_endian", true), ("binary_big_endian", false)] {
        let mut bytes = ply_header(format, 8, tris.len(), true).into_bytes();
        let f = |bytes: &mut Vec<u8>, v: f32| bytes.extend(if le { v.to_le_bytes() } else { v.to_be_bytes() });
        for p in &corners {
            for c in [p.x, p.y, p.z, 0.0, 1.0, 0.0] {
                f(&mut bytes, c);
            }
        }
        for (t, _) in &tris {
            bytes.push(3);
            for &i in t {
                bytes.extend(if le { (i as i32).to_le_bytes() } else { (i as i32).to_be_bytes() });
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let mesh = load(&write(dir.path(), "cube_bin.ply", &bytes));
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (8, 12));
        assert_eq!(mesh.positions(), corners.as_slice());
        assert!(mesh.normals().iter().all(|n| *n == Vec3::Y), "{format}: file normals not kept");
    }
}

fn stl_ascii() -> String {
    let (corners, _) = cube();
    let mut s = String::from("solid cube\n");
    for (t, n) in cube_triangles() {
        writeln!(s, "  facet normal {} {} {}\n    outer loop", n.x, n.y, n.z).unwrap();
        for i in t {
            let p = corners[i as usize];
            writeln!(s, "      vertex {} {} {}", p.x, p.y, p.z).unwrap();
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid cube\n");
    s
}

fn stl_binary(triangles: &[([Vec3; 3], Vec3)]) -> Vec<u8> {
    let mut bytes = vec![0u8; 80];
    bytes.extend((triangles.len() as u32).to_le_bytes());
    for (t, n) in triangles {
        for v in std::iter::once(n).chain(t.iter()) {
            for c in v.to_array() {
                bytes.extend(c.to_le_bytes());
            }
        }
        bytes.extend(0u16.to_le_bytes());
    }
    bytes
}

fn cube_stl_triangles() -> Vec<([Vec3; 3], Vec3)> {
    let (corners, _) = cube();
    cube_triangles().into_iter().map(|(t, n)| (t.map(|i| corners[i as usize]), n)).collect()
}

#[test]
fn stl_ascii_and_binary_are_welded_with_smooth_normals() {
    let dir = tempfile::tempdir().unwrap();
    let ascii = load(&write(dir.path(), "cube_ascii.stl", stl_ascii().as_bytes()));
    let binary = load(&write(dir.path(), "cube_binary.Stl", &stl_binary(&cube_stl_triangles())));
    for mesh in [ascii, binary] {
        // 36 corners welded to the cube's 8
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (8, 12));
        assert_outward(&mesh);
        assert_smooth_corner_normals(&mesh);
    }
}

#[test]
fn stl_facet_normal_decides_the_winding() {
    let mut tris = cube_stl_triangles();
    for (t, _) in tris.iter_mut().step_by(2) {
        t.swap(1, 2); // inward winding, but the facet normal still points out
    }
    let dir = tempfile::tempdir().unwrap();
    let mesh = load(&write(dir.path(), "flipped.stl", &stl_binary(&tris)));
    assert_outward(&mesh);
}

/// A minimal glTF writer: one buffer (`<stem>.bin`) holding one triangle's positions, normals and
/// u16 indices; `nodes` is the JSON of the nodes array, each node may use mesh 0.
fn write_gltf(dir: &Path, name: &str, nodes: &str, index: u16) -> PathBuf {
    let positions = [Vec3::X, Vec3::Y, Vec3::Z];
    let normal = Vec3::ONE.normalize();
    let mut bin = Vec::new();
    for v in positions.iter().chain([normal; 3].iter()) {
        for c in v.to_array() {
            bin.extend(c.to_le_bytes());
        }
    }
    for i in [0u16, 1, index] {
        bin.extend(i.to_le_bytes());
    }
    bin.extend([0u8; 2]);
    let bin_name = format!("{}.bin", name.trim_end_matches(".gltf"));
    std::fs::write(dir.join(&bin_name), &bin).unwrap();
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": {nodes},
  "meshes": [{{"name": "tri", "primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 2, "mode": 4}}]}}],
  "buffers": [{{"uri": "{bin_name}", "byteLength": {len}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 72, "byteLength": 6}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]}},
    {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}},
    {{"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ]
}}"#,
        len = bin.len()
    );
    write(dir, name, json.as_bytes())
}

#[test]
fn gltf_applies_node_transforms_and_inverse_transpose_normals() {
    let dir = tempfile::tempdir().unwrap();
    let rotation = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let nodes = format!(
        r#"[{{"mesh": 0, "translation": [1, 2, 3], "rotation": [{}, {}, {}, {}], "scale": [2, 1, 1], "children": [1]}},
           {{"mesh": 0, "translation": [0, 0, 5]}}]"#,
        rotation.x, rotation.y, rotation.z, rotation.w
    );
    let mesh = load(&write_gltf(dir.path(), "scene.gltf", &nodes, 2));
    assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (6, 2));
    let root = Mat4::from_scale_rotation_translation(Vec3::new(2.0, 1.0, 1.0), rotation, Vec3::new(1.0, 2.0, 3.0));
    let child = root * Mat4::from_translation(Vec3::new(0.0, 0.0, 5.0));
    for (k, world) in [root, child].iter().enumerate() {
        for (i, p) in [Vec3::X, Vec3::Y, Vec3::Z].iter().enumerate() {
            let got = mesh.positions()[k * 3 + i];
            assert!((got - world.transform_point3(*p)).length() < 1e-5, "node {k} vertex {i}: {got}");
        }
        // The normal stays perpendicular to the transformed triangle (inverse transpose)
        let expected = (Mat3::from_mat4(*world).inverse().transpose() * Vec3::ONE).normalize();
        let [a, b, c] = mesh.triangles()[k].map(|i| mesh.positions()[i as usize]);
        let ng = (b - a).cross(c - a).normalize();
        for i in 0..3 {
            let n = mesh.normals()[k * 3 + i];
            assert!((n - expected).length() < 1e-5, "node {k} normal {n}, expected {expected}");
            assert!((n - ng).length() < 1e-5, "node {k} normal {n} vs geometric {ng}");
        }
    }
}

#[test]
fn glb_binary_container_loads() {
    // Wrap the same document in a GLB with an embedded BIN chunk
    let dir = tempfile::tempdir().unwrap();
    let gltf = write_gltf(dir.path(), "plain.gltf", r#"[{"mesh": 0}]"#, 2);
    let json = std::fs::read_to_string(&gltf).unwrap().replace(r#""uri": "plain.bin", "#, "");
    let bin = std::fs::read(dir.path().join("plain.bin")).unwrap();
    let mut json = json.into_bytes();
    json.resize(json.len().next_multiple_of(4), b' ');
    let mut glb = Vec::new();
    glb.extend(b"glTF");
    glb.extend(2u32.to_le_bytes());
    glb.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend((json.len() as u32).to_le_bytes());
    glb.extend(b"JSON");
    glb.extend(&json);
    glb.extend((bin.len() as u32).to_le_bytes());
    glb.extend(b"BIN\0");
    glb.extend(&bin);
    let mesh = load(&write(dir.path(), "plain.GLB", &glb));
    assert_eq!(mesh.positions(), &[Vec3::X, Vec3::Y, Vec3::Z]);
    assert!((mesh.normals()[0] - Vec3::ONE.normalize()).length() < 1e-6);
}

#[test]
fn missing_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["absent.obj", "absent.ply", "absent.stl", "absent.gltf", "absent.glb"] {
        let e = load_err(&dir.path().join(name));
        assert!(e.contains("cannot read"), "{e}");
    }
}

#[test]
fn unknown_extension_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let e = load_err(&write(dir.path(), "cube.xyz", b"v 0 0 0\n"));
    assert!(e.contains("unknown file type"), "{e}");
}

#[test]
fn garbage_bytes_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let garbage: Vec<u8> = (0..997u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    for name in ["junk.obj", "junk.ply", "junk.stl", "junk.gltf", "junk.glb"] {
        load_err(&write(dir.path(), name, &garbage));
    }
}

#[test]
fn index_out_of_range_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let e = load_err(&write(dir.path(), "bad_index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"));
    assert!(e.contains("line 4") && e.contains("vertex 9") && e.contains("only 3"), "{e}");
    let mut ply = ply_header("ascii", 3, 1, false);
    ply.push_str("0 0 0\n1 0 0\n0 1 0\n3 0 1 900\n");
    let e = load_err(&write(dir.path(), "bad_index.ply", ply.as_bytes()));
    assert!(e.contains("face 0 refers to vertex 900") && e.contains("only 3"), "{e}");
    let e = load_err(&write_gltf(dir.path(), "bad_index.gltf", r#"[{"mesh": 0}]"#, 7));
    assert!(e.contains("vertex 7"), "{e}");
}

#[test]
fn nan_coordinates_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let e = load_err(&write(dir.path(), "nan.obj", b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n"));
    assert!(e.contains("non-finite") || e.contains("parse"), "{e}");
    let mut ply = ply_header("binary_little_endian", 3, 1, false).into_bytes();
    for c in [0.0, 0.0, 0.0, 1.0, f32::NAN, 0.0, 0.0, 1.0, 0.0f32] {
        ply.extend(c.to_le_bytes());
    }
    ply.push(3);
    for i in [0i32, 1, 2] {
        ply.extend(i.to_le_bytes());
    }
    let e = load_err(&write(dir.path(), "nan.ply", &ply));
    assert!(e.contains("vertex 1 has a non-finite coordinate"), "{e}");
    let tri = [([Vec3::ZERO, Vec3::new(1.0, f32::NAN, 0.0), Vec3::Y], Vec3::Z)];
    let e = load_err(&write(dir.path(), "nan.stl", &stl_binary(&tri)));
    assert!(e.contains("non-finite"), "{e}");
}

#[test]
fn files_without_triangles_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let e = load_err(&write(dir.path(), "points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"));
    assert!(e.contains("no triangles"), "{e}");
    let mut ply = ply_header("ascii", 3, 0, false);
    ply.push_str("0 0 0\n1 0 0\n0 1 0\n");
    let e = load_err(&write(dir.path(), "points.ply", ply.as_bytes()));
    assert!(e.contains("no triangles"), "{e}");
    let e = load_err(&write(dir.path(), "empty.stl", &stl_binary(&[])));
    assert!(e.contains("no triangles"), "{e}");
    let e = load_err(&write(dir.path(), "flat.stl", &stl_binary(&[([Vec3::ZERO, Vec3::X, Vec3::X * 2.0], Vec3::Z)])));
    assert!(e.contains("no triangles") && e.contains("degenerate"), "{e}");
    let e = load_err(&write(dir.path(), "empty.gltf", br#"{"asset": {"version": "2.0"}}"#));
    assert!(e.contains("no triangles"), "{e}");
}
