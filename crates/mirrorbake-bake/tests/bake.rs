//! Closed-form bakes: a sphere never reflects on itself; two facing mirrors and a corner
//! reflector give k and exit directions that follow from unfolding the path. Plus determinism
//! and the table file's round trip and corruption checks.

use mirrorbake_bake::{bake, BakeOptions};
use mirrorbake_core::dirs::SampleLayout;
use mirrorbake_core::frame::{reflect, Frame};
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Table, TableError, TRAPPED};

/// The built-in icosphere: radius 1, exact radial normals.
fn sphere() -> Mesh {
    mirrorbake_assets::builtin_mesh("sphere").unwrap()
}

/// A square grid in a plane: `corner + i·step·u + j·step·v` for i, j in 0..=cells, normal `n`.
fn grid(p: &mut Vec<Vec3>, n: &mut Vec<Vec3>, t: &mut Vec<[u32; 3]>, corner: Vec3, u: Vec3, v: Vec3, normal: Vec3, cells: u32, step: f32) {
    let base = p.len() as u32;
    for j in 0..=cells {
        for i in 0..=cells {
            p.push(corner + (i as f32 * step) * u + (j as f32 * step) * v);
            n.push(normal);
        }
    }
    let id = |i: u32, j: u32| base + j * (cells + 1) + i;
    for j in 0..cells {
        for i in 0..cells {
            // Wind so the face normal agrees with `normal`.
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if u.cross(v).dot(normal) > 0.0 {
                t.push([a, b, c]);
                t.push([a, c, d]);
            } else {
                t.push([a, c, b]);
                t.push([a, d, c]);
            }
        }
    }
}

/// Two facing mirrors: y = 0 facing +Y and y = 1 facing −Y, both [−5, 5]² in x, z.
fn parallel_mirrors() -> Mesh {
    let (mut p, mut n, mut t) = (vec![], vec![], vec![]);
    grid(&mut p, &mut n, &mut t, Vec3::new(-5.0, 0.0, -5.0), Vec3::X, Vec3::Z, Vec3::Y, 20, 0.5);
    grid(&mut p, &mut n, &mut t, Vec3::new(-5.0, 1.0, -5.0), Vec3::X, Vec3::Z, Vec3::NEG_Y, 20, 0.5);
    Mesh::new("mirrors", p, Some(n), t).unwrap()
}

/// A 90° corner reflector: the planes x = 0, y = 0, z = 0, each the square [0, 4]², normals into
/// the positive octant.
fn corner() -> Mesh {
    let (mut p, mut n, mut t) = (vec![], vec![], vec![]);
    grid(&mut p, &mut n, &mut t, Vec3::ZERO, Vec3::X, Vec3::Z, Vec3::Y, 8, 0.5);
    grid(&mut p, &mut n, &mut t, Vec3::ZERO, Vec3::Y, Vec3::Z, Vec3::X, 8, 0.5);
    grid(&mut p, &mut n, &mut t, Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, 8, 0.5);
    Mesh::new("corner", p, Some(n), t).unwrap()
}

fn vertex_at(mesh: &Mesh, p: Vec3, n: Vec3) -> usize {
    (0..mesh.vertex_count()).find(|&i| (mesh.positions()[i] - p).length() < 1e-5 && mesh.normals()[i].dot(n) > 0.99).unwrap()
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn sphere_never_self_reflects() {
    let mesh = sphere();
    let out = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap();
    assert!(out.table.k.iter().all(|&k| k == 1), "histogram {:?}", out.table.k_histogram());
    assert_eq!(out.table.header.rays_traced, out.table.k.len() as u64);
}

#[test]
fn parallel_mirrors_bounce_count_and_exit_follow_from_unfolding() {
    let mesh = parallel_mirrors();
    let params = BakeParams { max_bounces: 6, ..BakeParams::paper() };
    let table = bake(&mesh, &params, &BakeOptions::default()).unwrap().table;
    let v = vertex_at(&mesh, Vec3::ZERO, Vec3::Y);
    let frame = Frame::from_normal(Vec3::Y);
    let s_count = params.layout.count();
    let (mut checked, mut multi) = (0, 0);
    for s in 0..s_count {
        let wo = frame.to_world(params.layout.direction(s as u32));
        let r = reflect(-wo, Vec3::Y);
        // Unfolded, the path is a straight line: hit m lies at horizontal offset m · tanθ.
        let (expected_k, near_edge) = if r.y <= 1e-6 {
            (1u32, false)
        } else {
            let step = Vec3::new(r.x, 0.0, r.z) / r.y;
            let mut m = 0;
            let mut near = false;
            loop {
                let q = step * (m + 1) as f32;
                let margin = 5.0 - q.x.abs().max(q.z.abs());
                if margin.abs() < 0.05 {
                    near = true;
                }
                if margin <= 0.0 || m + 1 > 50 {
                    break;
                }
                m += 1;
            }
            (1 + m, near)
        };
        if near_edge {
            continue;
        }
        let k = table.k[v * s_count + s];
        checked += 1;
        if expected_k > params.max_bounces as u32 {
            assert_eq!(k, TRAPPED, "sample {s}: expected trapped");
            continue;
        }
        assert_eq!(k as u32, expected_k, "sample {s} r = {r}");
        if k >= 2 {
            multi += 1;
            // An odd count leaves upward along r; an even count leaves downward, mirrored in y.
            let expected = if k % 2 == 1 { r } else { Vec3::new(r.x, -r.y, r.z) };
            let got = params.quantizer.decode(table.exit[v * s_count + s] as u32);
            assert!(angle_deg(got, expected) < 1.1, "sample {s}: exit {got} vs {expected}");
        }
    }
    assert!(checked > 200 && multi > 50, "checked {checked}, multi {multi}");
}

#[test]
fn corner_reflector_retroreflects() {
    let mesh = corner();
    let params = BakeParams::paper();
    let table = bake(&mesh, &params, &BakeOptions::default()).unwrap().table;
    let origin = Vec3::new(1.0, 0.0, 1.0);
    let v = vertex_at(&mesh, origin, Vec3::Y);
    let frame = Frame::from_normal(Vec3::Y);
    let s_count = params.layout.count();
    let mut retro = 0;
    for s in 0..s_count {
        let wo = frame.to_world(params.layout.direction(s as u32));
        let r = reflect(-wo, Vec3::Y);
        if r.y <= 1e-6 {
            continue;
        }
        // Unfolded straight line from the floor vertex: does it cross x = 0 (z = 0) inside the wall?
        let crosses = |along: f32, other: f32, d_along: f32, d_other: f32| -> Option<bool> {
            if d_along >= 0.0 {
                return Some(false);
            }
            let t = along / -d_along;
            let (y, o) = (r.y * t, (other + d_other * t).abs());
            let margin = (4.0 - y).min(4.0 - o);
            if margin.abs() < 0.05 { None } else { Some(margin > 0.0) }
        };
        let (Some(hx), Some(hz)) = (crosses(origin.x, origin.z, r.x, r.z), crosses(origin.z, origin.x, r.z, r.x)) else {
            continue;
        };
        // A path through the edge where the two walls meet is ambiguous: skip it.
        if hx && hz && (origin.x / -r.x - origin.z / -r.z).abs() < 0.05 {
            continue;
        }
        let expected_k = 1 + hx as u8 + hz as u8;
        let k = table.k[v * s_count + s];
        assert_eq!(k, expected_k, "sample {s}, r = {r}");
        if k >= 2 {
            let expected = Vec3::new(if hx { -r.x } else { r.x }, r.y, if hz { -r.z } else { r.z });
            let got = params.quantizer.decode(table.exit[v * s_count + s] as u32);
            assert!(angle_deg(got, expected) < 1.1, "sample {s}: {got} vs {expected}");
        }
        if k == 3 {
            // Both walls and the floor: the ray goes back where it came from.
            let got = params.quantizer.decode(table.exit[v * s_count + s] as u32);
            assert!(angle_deg(got, wo) < 1.1);
            retro += 1;
        }
    }
    assert!(retro > 5, "only {retro} retroreflected samples");
}

#[test]
fn bounce_limit_traps_paths() {
    let mesh = parallel_mirrors();
    let params = BakeParams { max_bounces: 1, ..BakeParams::paper() };
    let table = bake(&mesh, &params, &BakeOptions::default()).unwrap().table;
    // With K = 1 every sample that would hit the other mirror is trapped: no k ≥ 2 at all.
    assert!(table.k.iter().all(|&k| k == 1 || k == TRAPPED));
    assert!(table.k.iter().any(|&k| k == TRAPPED));
}

#[test]
fn bake_is_identical_at_any_thread_count() {
    let mesh = corner();
    let params = BakeParams::paper();
    let one = bake(&mesh, &params, &BakeOptions { threads: Some(1), ..Default::default() }).unwrap().table.to_bytes();
    let two = bake(&mesh, &params, &BakeOptions { threads: Some(2), ..Default::default() }).unwrap().table.to_bytes();
    let three = bake(&mesh, &params, &BakeOptions { threads: Some(3), ..Default::default() }).unwrap().table.to_bytes();
    assert!(one == two && two == three);
}

#[test]
fn tables_past_2_32_samples_are_refused_and_past_2_31_sized_in_64_bits() {
    let paper = BakeParams::paper();
    // 16.8 M vertices × 257 samples = 4.3 G, past the table format's 32-bit sample counts
    let e = mirrorbake_bake::check_memory(16_800_000, &paper).unwrap_err();
    assert!(e.to_string().contains("2^32") && e.to_string().contains("--vertices"), "{e}");
    // 8.4 M × 257 = 2.16 G, past 2^31: the format takes it; only the machine's memory decides,
    // and the bytes asked for are the true ones (no 32-bit wrap)
    match mirrorbake_bake::check_memory(8_400_000, &paper) {
        Ok(()) => {}
        Err(mirrorbake_bake::BakeError::TooLarge { needed_mib, .. }) => assert_eq!(needed_mib, (8_400_000u64 * 257 * 6) >> 20),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn absurd_parameters_are_refused() {
    let mesh = corner();
    let zero_k = BakeParams { max_bounces: 0, ..BakeParams::paper() };
    assert!(bake(&mesh, &zero_k, &BakeOptions::default()).unwrap_err().to_string().contains("max-bounces"));
    let huge = BakeParams { layout: SampleLayout::LatLong { azimuths: 4096, rings: 4096 }, ..BakeParams::paper() };
    assert!(bake(&mesh, &huge, &BakeOptions::default()).unwrap_err().to_string().contains("memory"));
    let zero = BakeParams { layout: SampleLayout::LatLong { azimuths: 0, rings: 4 }, ..BakeParams::paper() };
    assert!(bake(&mesh, &zero, &BakeOptions::default()).is_err());
    assert!(bake(&mesh, &BakeParams::paper(), &BakeOptions { threads: Some(0), ..Default::default() }).is_err());
}

#[test]
fn table_round_trips_through_a_file() {
    let mesh = corner();
    let table = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap().table;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("corner.mbt");
    table.write(&path).unwrap();
    let back = Table::read(&path).unwrap();
    assert_eq!(back, table);
    assert_eq!(std::fs::metadata(&path).unwrap().len() as usize, table.encoded_len());
    // No temporary file is left beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn corrupt_tables_are_refused_with_the_reason() {
    let mesh = corner();
    let table = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap().table;
    let bytes = table.to_bytes();
    // Truncated anywhere
    for cut in [0, 5, 50, 96, bytes.len() / 2, bytes.len() - 1] {
        let err = Table::from_bytes("t.mbt", &bytes[..cut]).unwrap_err();
        assert!(matches!(err, TableError::Truncated { .. } | TableError::BadMagic { .. }), "cut {cut}: {err}");
        assert!(err.to_string().contains("t.mbt"));
    }
    // One flipped byte anywhere: magic, version, header fields, payload, checksum
    for at in [0, 8, 20, 40, 70, 100, bytes.len() / 2, bytes.len() - 2] {
        let mut bad = bytes.clone();
        bad[at] ^= 0x10;
        let err = Table::from_bytes("t.mbt", &bad).unwrap_err();
        assert!(err.to_string().contains("t.mbt"), "{err}");
    }
    let mut bad = bytes.clone();
    bad[bytes.len() / 2] ^= 1;
    assert!(matches!(Table::from_bytes("t.mbt", &bad), Err(TableError::Checksum { .. })));
}

#[test]
fn table_refuses_another_mesh() {
    let table = bake(&corner(), &BakeParams::paper(), &BakeOptions::default()).unwrap().table;
    let err = mirrorbake_core::table::BakedMesh::new(parallel_mirrors(), table, "corner.mbt").unwrap_err();
    assert!(matches!(err, TableError::MeshMismatch { .. }));
    assert!(err.to_string().contains("corner.mbt") && err.to_string().contains("mirrors"));
}

#[test]
fn every_sample_of_a_shard_is_its_path_traced_alone_from_the_root() {
    // The bake proves most first rays leave with the escape cut and walks the rest from the
    // cut, skipping the leaves below the tangent plane (and on a big tree takes tiles of
    // vertices sample by sample, which give the same table: bake.rs's unit tests). Each sample
    // of a shard whose start and end cut through chunks must be the path traced on its own,
    // one ray after another from the root, with nothing skipped
    use mirrorbake_bake::{bake_shard, Bvh, PathEnd, Tracer};
    let mesh = mirrorbake_assets::builtin::teapot::teapot_with_segments(6);
    let params = BakeParams::paper();
    let vertices = 37..1_101;
    let shard = bake_shard(&mesh, &params, vertices.clone(), &BakeOptions { threads: Some(2), ..Default::default() }).unwrap().shard;
    let (bvh, s_count) = (Bvh::build(&mesh), params.layout.count());
    let tracer = Tracer::with_offset_scale(&mesh, &bvh, params.offset_scale);
    let (mut rays, mut self_reflecting) = (0, 0);
    for (row, v) in vertices.enumerate() {
        let (p, n) = (mesh.positions()[v], mesh.normals()[v]);
        let frame = Frame::from_normal(n);
        for s in 0..s_count {
            let r = reflect(-frame.to_world(params.layout.direction(s as u32)), n);
            let (k, exit) = match tracer.follow(p + tracer.offset * n, r, params.max_bounces, &mut rays) {
                PathEnd::Exit { k, dir } => (k, if k >= 2 { params.quantizer.encode(dir) as u16 } else { 0 }),
                PathEnd::Trapped => (TRAPPED, 0),
            };
            let at = row * s_count + s;
            assert_eq!((shard.table.k[at], shard.table.exit[at]), (k, exit), "vertex {v}, sample {s}");
            self_reflecting += usize::from(k != 1);
        }
    }
    assert!(self_reflecting > 10_000, "the shard should self-reflect in places: {self_reflecting} samples");
    assert_eq!(rays, shard.table.header.rays_traced, "the bake counts each path's rays as traced");
}

/// `teapot:6` rebuilt with its vertices listed in `order` (`order[new] = old`), normals given,
/// and `order`'s inverse.
fn teapot_in_order(order: &[usize]) -> (Mesh, Vec<u32>) {
    let base = mirrorbake_assets::builtin::teapot::teapot_with_segments(6);
    let mut new_of = vec![0u32; order.len()];
    for (new, &old) in order.iter().enumerate() {
        new_of[old] = new as u32;
    }
    let positions = order.iter().map(|&o| base.positions()[o]).collect();
    let normals = order.iter().map(|&o| base.normals()[o]).collect();
    let triangles = base.triangles().iter().map(|t| t.map(|i| new_of[i as usize])).collect();
    (Mesh::new("teapot:6", positions, Some(normals), triangles).unwrap(), new_of)
}

#[test]
fn a_mesh_bakes_to_the_same_rows_in_any_vertex_order() {
    // The bake takes the vertices in space-filling order, not the mesh's: the same mesh with
    // its vertices shuffled bakes to the same rows, shuffled alike, with the same ray count
    let n = mirrorbake_assets::builtin::teapot::teapot_with_segments(6).vertex_count();
    let mut shuffled: Vec<usize> = (0..n).collect();
    let mut seed = 7u64;
    for i in (1..n).rev() {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        shuffled.swap(i, (seed >> 33) as usize % (i + 1));
    }
    let (in_order, _) = teapot_in_order(&(0..n).collect::<Vec<_>>());
    let (mixed, _) = teapot_in_order(&shuffled);
    let params = BakeParams::paper();
    let options = BakeOptions { threads: Some(2), ..Default::default() };
    let (a, b) = (bake(&in_order, &params, &options).unwrap().table, bake(&mixed, &params, &options).unwrap().table);
    let s = params.layout.count();
    for (new, &old) in shuffled.iter().enumerate() {
        assert_eq!(b.k[new * s..(new + 1) * s], a.k[old * s..(old + 1) * s], "vertex {old} (listed {new}th)");
        assert_eq!(b.exit[new * s..(new + 1) * s], a.exit[old * s..(old + 1) * s], "vertex {old} (listed {new}th)");
    }
    assert_eq!(a.header.rays_traced, b.header.rays_traced);
    assert!(a.k.iter().any(|&k| k != 1), "the teapot self-reflects");
}
