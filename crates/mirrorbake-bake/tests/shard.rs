//! Sharded bakes: shards of any split, baked at any thread count and merged in any order, are
//! the whole bake byte for byte, in every storage preset; every way a set of shards can be wrong
//! is refused with the file names; no reader of whole tables accepts a shard; a bake stops when
//! cancelled.

use mirrorbake_bake::{bake, bake_shard, merge, BakeError, BakeOptions, MergeError, Shard};
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, BakedMesh, Encoding, Table, TableError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

fn threads(n: usize) -> BakeOptions {
    BakeOptions { threads: Some(n), ..Default::default() }
}

/// The built-in teapot with the coarse layout (65 samples): 12,802 vertices, self-reflection at
/// the spout, handle and lid, trapped samples, and a bake in about a second.
fn teapot() -> &'static (Mesh, BakeParams, Table) {
    static T: OnceLock<(Mesh, BakeParams, Table)> = OnceLock::new();
    T.get_or_init(|| {
        let mesh = mirrorbake_assets::load_mesh("teapot").unwrap();
        let params = BakeParams::try_new("coarse", 8).unwrap();
        let table = bake(&mesh, &params, &BakeOptions::default()).unwrap().table;
        (mesh, params, table)
    })
}

/// Bakes `ranges` as shards (each written and read back as a file), merges them in the order
/// given, and returns the merged table.
fn bake_and_merge(mesh: &Mesh, params: &BakeParams, ranges: &[std::ops::Range<usize>], options: &BakeOptions, enc: Encoding) -> Table {
    let dir = tempfile::tempdir().unwrap();
    let mut shards = vec![];
    for (i, r) in ranges.iter().enumerate() {
        let mut out = bake_shard(mesh, params, r.clone(), options).unwrap();
        assert_eq!(out.shard.vertices(), r.clone());
        assert_eq!(out.report.vertices, r.len());
        assert_eq!(out.report.shard, Some([r.start, r.end]));
        out.shard.table = out.shard.table.with_encoding(enc);
        let path = dir.path().join(format!("shard{i}.mbt"));
        out.shard.write(&path).unwrap();
        let back = Shard::read(&path).unwrap();
        assert_eq!(back, out.shard, "shard {r:?} round-trips through its file");
        shards.push((path.display().to_string(), back));
    }
    let named: Vec<(&str, &Shard)> = shards.iter().map(|(n, s)| (n.as_str(), s)).collect();
    merge(&named).unwrap()
}

#[test]
fn merged_shards_are_the_whole_bake_byte_for_byte() {
    let (mesh, params, whole) = teapot();
    let n = mesh.vertex_count();
    assert!(whole.k.iter().any(|&k| k >= 2) && whole.k.contains(&0), "the teapot must have self-reflecting and trapped samples");
    // Splits: halves; a single vertex at each end and an uneven middle; boundaries off the
    // bake's 64-vertex chunks, given out of order; each at its own thread count.
    let splits: [(Vec<std::ops::Range<usize>>, usize); 3] = [
        (vec![0..n / 2, n / 2..n], 2),
        (vec![0..1, 1..5000, 5000..n - 1, n - 1..n], 1),
        (vec![129..n, 0..63, 63..129], 3),
    ];
    for (ranges, t) in &splits {
        for enc in [Encoding::COMPACT, Encoding::DENSE, Encoding::FLAGS] {
            let merged = bake_and_merge(mesh, params, ranges, &threads(*t), enc);
            let expected = whole.clone().with_encoding(enc).to_bytes();
            assert_eq!(merged.to_bytes(), expected, "split {ranges:?} at {t} threads, {enc}: merged bytes differ from the whole bake");
            assert_eq!(merged, Table::from_bytes("merged", &expected).unwrap());
        }
    }
}

#[test]
fn one_shard_per_vertex_merges_too() {
    let mesh = mirrorbake_assets::load_mesh("corner").unwrap();
    let params = BakeParams::paper();
    let whole = bake(&mesh, &params, &threads(2)).unwrap().table.with_encoding(Encoding::COMPACT);
    let ranges: Vec<_> = (0..mesh.vertex_count()).rev().map(|v| v..v + 1).collect();
    let merged = bake_and_merge(&mesh, &params, &ranges, &threads(1), Encoding::COMPACT);
    assert_eq!(merged.to_bytes(), whole.to_bytes());
}

/// Two shards of the teapot, written to files, and their names.
fn halves(enc: Encoding) -> (tempfile::TempDir, Vec<(String, Shard)>) {
    let (mesh, params, whole) = teapot();
    let n = mesh.vertex_count() as u32;
    let dir = tempfile::tempdir().unwrap();
    let shard = |first: u32, end: u32| {
        let s = whole.sample_count();
        let mut table = whole.clone();
        table.header.vertex_count = end - first;
        table.k = whole.k[first as usize * s..end as usize * s].to_vec();
        table.exit = whole.exit[first as usize * s..end as usize * s].to_vec();
        Shard { table: table.with_encoding(enc), first_vertex: first, mesh_vertex_count: n }
    };
    let _ = params;
    let shards = vec![(dir.path().join("a.mbt").display().to_string(), shard(0, 6000)), (dir.path().join("b.mbt").display().to_string(), shard(6000, n))];
    (dir, shards)
}

fn named(shards: &[(String, Shard)]) -> Vec<(&str, &Shard)> {
    shards.iter().map(|(n, s)| (n.as_str(), s)).collect()
}

#[test]
fn bad_sets_of_shards_are_refused_naming_the_files() {
    let (_dir, good) = halves(Encoding::COMPACT);
    let n = teapot().0.vertex_count() as u32;
    assert!(merge(&named(&good)).is_ok());
    assert!(matches!(merge(&[]), Err(MergeError::NoShards)));

    // A missing shard: the end, then the start
    let e = merge(&named(&good[..1])).unwrap_err();
    assert!(matches!(e, MergeError::Missing { ref missing, .. } if *missing == (6000..n)), "{e}");
    assert!(e.to_string().contains(&format!("6000..{n}")), "{e}");
    let e = merge(&named(&good[1..])).unwrap_err();
    assert!(matches!(e, MergeError::Missing { ref missing, .. } if *missing == (0..6000)), "{e}");

    // A gap in the middle
    let mut gap = good.clone();
    gap.push(gap[1].clone());
    gap[1].1 = shrink(&gap[1].1, 6000, 7000);
    gap[2].1 = shrink(&gap[2].1, 7100, n);
    let e = merge(&named(&gap)).unwrap_err();
    assert!(matches!(e, MergeError::Missing { ref missing, .. } if *missing == (7000..7100)), "{e}");

    // Overlap: the same shard twice, and two that share vertices
    let mut twice = good.clone();
    twice.push((format!("{}-copy", good[1].0), good[1].1.clone()));
    let e = merge(&named(&twice)).unwrap_err();
    assert!(matches!(e, MergeError::Overlap { .. }), "{e}");
    assert!(e.to_string().contains("b.mbt") && e.to_string().contains("overlap"), "{e}");
    let mut overlap = good.clone();
    overlap[1].1 = Shard { table: widen(&good, 5990), first_vertex: 5990, mesh_vertex_count: n };
    let e = merge(&named(&overlap)).unwrap_err();
    assert!(matches!(e, MergeError::Overlap { ref ra, ref rb, .. } if *ra == (0..6000) && *rb == (5990..n)), "{e}");

    // Another mesh: the corner's shard
    let corner = mirrorbake_assets::load_mesh("corner").unwrap();
    let other = bake_shard(&corner, &teapot().1, 0..10, &BakeOptions::default()).unwrap().shard;
    let mut foreign = good.clone();
    foreign.push(("corner.mbt".into(), other));
    let e = merge(&named(&foreign)).unwrap_err();
    assert!(matches!(e, MergeError::MeshMismatch { .. }), "{e}");
    assert!(e.to_string().contains("a.mbt") && e.to_string().contains("corner.mbt") && e.to_string().contains("different meshes"), "{e}");

    // Another K, another encoding
    let mut other_k = good.clone();
    other_k[1].1.table.header.params.max_bounces = 4;
    let e = merge(&named(&other_k)).unwrap_err();
    assert!(e.to_string().contains("K 8 against 4") && e.to_string().contains("b.mbt"), "{e}");
    let mut other_enc = good.clone();
    other_enc[1].1.table.header.encoding = Encoding::DENSE.to_bits();
    let e = merge(&named(&other_enc)).unwrap_err();
    assert!(e.to_string().contains("encoding") && e.to_string().contains("sparse+latlong16+zstd+full against dense"), "{e}");
}

/// `shard` cut down to vertices first..end (which it must hold).
fn shrink(shard: &Shard, first: u32, end: u32) -> Shard {
    let s = shard.table.sample_count();
    let at = (first - shard.first_vertex) as usize;
    let len = (end - first) as usize;
    let mut table = shard.table.clone();
    table.header.vertex_count = end - first;
    table.k = shard.table.k[at * s..(at + len) * s].to_vec();
    table.exit = shard.table.exit[at * s..(at + len) * s].to_vec();
    Shard { table, first_vertex: first, mesh_vertex_count: shard.mesh_vertex_count }
}

/// The second half's table, grown to start at `first` (from the whole bake).
fn widen(good: &[(String, Shard)], first: u32) -> Table {
    let whole = &teapot().2;
    let s = whole.sample_count();
    let n = good[1].1.mesh_vertex_count;
    let mut table = good[1].1.table.clone();
    table.header.vertex_count = n - first;
    table.k = whole.k[first as usize * s..].to_vec();
    table.exit = whole.exit[first as usize * s..].to_vec();
    table
}

#[test]
fn whole_table_readers_refuse_a_shard_and_say_to_merge() {
    let (dir, shards) = halves(Encoding::COMPACT);
    let path = dir.path().join("a.mbt");
    shards[0].1.write(&path).unwrap();
    let e = Table::read(&path).unwrap_err();
    assert!(matches!(e, TableError::Shard { first: 0, end: 6000, .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("a.mbt") && msg.contains("vertices 0..6000 of 12802") && msg.contains("mirrorbake merge"), "{msg}");
    // And the other way round: a whole table is not a shard
    let whole = dir.path().join("whole.mbt");
    teapot().2.write(&whole).unwrap();
    let e = Shard::read(&whole).unwrap_err();
    assert!(matches!(e, TableError::NotShard { .. }) && e.to_string().contains("whole.mbt"), "{e}");
    // A shard's table given to the lookup directly is refused too (it is not the mesh's size)
    assert!(BakedMesh::new(teapot().0.clone(), shards[0].1.table.clone(), "a.mbt").is_err());
}

#[test]
fn damaged_shard_files_are_refused() {
    let (_dir, shards) = halves(Encoding::DENSE);
    let bytes = shards[1].1.to_bytes();
    assert_eq!(Shard::from_bytes("b.mbt", &bytes).unwrap(), shards[1].1);
    // A flipped byte: the checksum
    let mut bad = bytes.clone();
    bad[200] ^= 1;
    assert!(matches!(Shard::from_bytes("b.mbt", &bad), Err(TableError::Checksum { .. })));
    // A range past the mesh, with a valid checksum: the shard section
    let mut past = shards[1].1.clone();
    past.mesh_vertex_count = 100;
    let e = Shard::from_bytes("b.mbt", &past.to_bytes()).unwrap_err();
    assert!(matches!(e, TableError::BadSection { section: "shard", .. }) && e.to_string().contains("b.mbt"), "{e}");
    // Truncated
    assert!(matches!(Shard::from_bytes("b.mbt", &bytes[..bytes.len() - 9]), Err(TableError::Truncated { .. })));
}

#[test]
fn whole_tables_are_unchanged_by_the_shard_format() {
    // A whole table's encoding word never has the shard flag: the files of older builds and of
    // this one are the same bytes.
    let t = teapot().2.clone().with_encoding(Encoding::COMPACT);
    let bytes = t.to_bytes();
    assert_eq!(u32::from_le_bytes(bytes[12..16].try_into().unwrap()), Encoding::COMPACT.to_bits());
    assert_eq!(Table::from_bytes("t", &bytes).unwrap(), t);
    assert!(!mirrorbake_core::table::shard::is_shard_file(&bytes));
    assert!(mirrorbake_core::table::shard::is_shard_file(&halves(Encoding::COMPACT).1[0].1.to_bytes()));
}

#[test]
fn bad_vertex_ranges_are_refused() {
    let mesh = mirrorbake_assets::load_mesh("corner").unwrap();
    let n = mesh.vertex_count();
    let p = BakeParams::paper();
    #[allow(clippy::reversed_empty_ranges)]
    let e = bake_shard(&mesh, &p, 10..10, &BakeOptions::default()).unwrap_err();
    assert!(matches!(e, BakeError::Range { .. }) && e.to_string().contains("empty"), "{e}");
    let e = bake_shard(&mesh, &p, 10..n + 1, &BakeOptions::default()).unwrap_err();
    assert!(e.to_string().contains(&format!("only {n} vertices")), "{e}");
}

#[test]
fn a_cancelled_bake_stops_with_cancelled() {
    let mesh = &teapot().0;
    let params = BakeParams::paper();
    // Cancelled before it starts
    let cancel = Arc::new(AtomicBool::new(true));
    let e = bake(mesh, &params, &BakeOptions { cancel: Some(cancel), ..Default::default() }).unwrap_err();
    assert!(matches!(e, BakeError::Cancelled), "{e}");
    // Cancelled from the progress callback after the first chunk: far fewer vertices traced
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let calls2 = calls.clone();
    let options = BakeOptions {
        threads: Some(1),
        progress: Some(Arc::new(move |_, _| {
            calls2.fetch_add(1, Ordering::Relaxed);
            flag.store(true, Ordering::Relaxed);
        })),
        cancel: Some(cancel),
        ..Default::default()
    };
    let e = bake_shard(mesh, &params, 0..mesh.vertex_count(), &options).unwrap_err();
    assert!(matches!(e, BakeError::Cancelled), "{e}");
    assert_eq!(calls.load(Ordering::Relaxed), 1, "one thread: the chunk after the cancel must not run");
}
