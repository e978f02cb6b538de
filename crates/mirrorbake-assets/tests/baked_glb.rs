//! The baked GLB (`MIRRORBAKE_self_reflection`, docs/gltf-extension.md): a table written into a
//! GLB and read back is the same table byte for byte, the mesh reads back with the same
//! fingerprint through the ordinary glTF loader, the texture layout's ranks address every
//! flagged sample, and damaged or mismatched files are refused with a message naming the file.

use mirrorbake_assets::baked_glb::{read_baked_glb, write_baked_glb, TextureLayout, EXTENSION};
use mirrorbake_core::dirs::{ExitQuantizer, SampleLayout};
use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::{BakeParams, Encoding, Table, TableHeader, FORMAT_VERSION, TRAPPED};
use mirrorbake_core::visibility::{DirectionMasks, WORDS};

/// A deterministic table for `mesh`: mostly k = 1, a tail of k = 2..=K, some trapped samples.
fn synthetic_table(mesh: &Mesh, params: BakeParams) -> Table {
    let s = params.layout.count();
    let v = mesh.vertex_count();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut k = vec![1u8; v * s];
    let mut exit = vec![0u16; v * s];
    for i in 0..v * s {
        k[i] = match next() % 100 {
            0..=79 => 1,
            80..=94 => (2 + next() % (params.max_bounces as u64 - 1)) as u8,
            _ => TRAPPED,
        };
        if k[i] >= 2 {
            exit[i] = (next() % params.quantizer.count() as u64) as u16;
        }
    }
    // One vertex that never self-reflects, as most of a real mesh's do
    k[..s].fill(1);
    exit[..s].fill(0);
    let header = TableHeader {
        version: FORMAT_VERSION,
        encoding: Encoding::COMPACT.to_bits(),
        mesh_fingerprint: mesh.fingerprint(),
        vertex_count: v as u32,
        triangle_count: mesh.triangle_count() as u32,
        params,
        rays_traced: 987_654_321,
    };
    Table { header, k, exit, masks: None }
}

fn sphere() -> Mesh {
    mirrorbake_assets::load_mesh("sphere").unwrap()
}

#[test]
fn table_round_trips_byte_for_byte() {
    let mesh = sphere();
    for params in [BakeParams::paper(), BakeParams { layout: SampleLayout::LatLong { azimuths: 8, rings: 8 }, max_bounces: 3, quantizer: ExitQuantizer { azimuths: 64, rings: 31 }, offset_scale: 2.5e-4 }] {
        let table = synthetic_table(&mesh, params);
        let glb = write_baked_glb(&mesh, &table, "sphere").unwrap();
        let (mesh_back, table_back) = read_baked_glb("sphere.glb", &glb).unwrap();
        assert_eq!(mesh_back.fingerprint(), mesh.fingerprint());
        assert_eq!(table_back, table);
        assert_eq!(table_back.to_bytes(), table.to_bytes(), "the compact file of the table read back differs");
        // Deterministic output: the same table gives the same bytes
        assert_eq!(write_baked_glb(&mesh, &table, "sphere").unwrap(), glb);
    }
}

#[test]
fn flag_only_tables_round_trip() {
    let mesh = sphere();
    let table = synthetic_table(&mesh, BakeParams::paper()).to_flag_only();
    let glb = write_baked_glb(&mesh, &table, "sphere").unwrap();
    let (_, back) = read_baked_glb("sphere.glb", &glb).unwrap();
    assert!(back.is_flag_only());
    assert_eq!(back.to_bytes(), table.to_bytes());
}

#[test]
fn the_mesh_reads_back_through_the_gltf_loader() {
    let mesh = sphere();
    let table = synthetic_table(&mesh, BakeParams::paper());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sphere.glb");
    std::fs::write(&path, write_baked_glb(&mesh, &table, "sphere").unwrap()).unwrap();
    let loaded = mirrorbake_assets::load_mesh(path.to_str().unwrap()).unwrap();
    assert_eq!(loaded.fingerprint(), mesh.fingerprint(), "a table exported with the mesh must still match the mesh read from the GLB");
}

#[test]
fn texture_layout_ranks_address_every_flagged_sample() {
    let mesh = sphere();
    let table = synthetic_table(&mesh, BakeParams::paper());
    let layout = TextureLayout::of(&table);
    let s = table.sample_count();
    let w = layout.words_per_vertex;
    assert_eq!(w, 9);
    let mut seen = 0;
    for v in 0..table.vertex_count() {
        for si in 0..s {
            let (word, bit) = (si / 32, si % 32);
            let m = layout.mask[v * w + word];
            let k = table.k_of(v)[si];
            assert_eq!(m >> bit & 1 == 1, k != 1);
            if k != 1 {
                // The shader's rank: the word's offset + the set bits below this one
                let rank = layout.word_offsets[v * w + word] + (m & ((1u32 << bit) - 1)).count_ones();
                let e = layout.entries[rank as usize];
                assert_eq!((e >> 16) as u8, k);
                assert_eq!(e & 0xffff, if k >= 2 { table.exit_of(v)[si] as u32 } else { 0 });
                seen += 1;
            }
        }
    }
    assert_eq!(seen, layout.entries.len());
}

/// The GLB's JSON chunk as text, and a function writing a changed JSON back into a GLB.
fn json_chunk(glb: &[u8]) -> String {
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    String::from_utf8(glb[20..20 + len].to_vec()).unwrap()
}
fn with_json(glb: &[u8], json: &str) -> Vec<u8> {
    let old_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut j = json.as_bytes().to_vec();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut out = glb[..12].to_vec();
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&j);
    out.extend(&glb[20 + old_len..]);
    let total = out.len() as u32;
    out[8..12].copy_from_slice(&total.to_le_bytes());
    out
}

#[test]
fn damaged_or_mismatched_files_are_refused_by_name() {
    let mesh = sphere();
    let table = synthetic_table(&mesh, BakeParams::paper());
    let glb = write_baked_glb(&mesh, &table, "sphere").unwrap();
    let json = json_chunk(&glb);
    let expect_err = |bytes: &[u8], needle: &str| {
        let e = read_baked_glb("bad.glb", bytes).unwrap_err().to_string();
        assert!(e.starts_with("bad.glb") && e.contains(needle), "expected '{needle}' in: {e}");
    };
    // Truncated anywhere
    expect_err(&glb[..glb.len() / 2], "not a valid glTF");
    expect_err(&glb[..40], "not a valid glTF");
    // A flipped byte in the table data (the last bytes of the binary chunk are entries)
    let mut flipped = glb.clone();
    let n = flipped.len();
    flipped[n - 5] ^= 0x40;
    expect_err(&flipped, "checksum");
    // Another version
    expect_err(&with_json(&glb, &json.replace("\"version\":1", "\"version\":2")), "version 2 is not supported");
    // A vertex count that is not the mesh's
    let v = format!("\"vertexCount\":{}", mesh.vertex_count());
    expect_err(&with_json(&glb, &json.replace(&v, "\"vertexCount\":7")), "vertexCount");
    // No extension at all: a plain glTF
    expect_err(&with_json(&glb, &json.replace(EXTENSION, "OTHER_extension")), "no mesh primitive carries");
    // Exporting a table with another mesh
    let other = mirrorbake_assets::load_mesh("corner").unwrap();
    assert!(write_baked_glb(&other, &table, "x").unwrap_err().contains("another mesh"));
}

/// Synthetic direction masks for `mesh`: most sides empty, some full, the rest a few shared
/// patterns (the pool shares equal masks, as the bake's).
fn synthetic_masks(mesh: &Mesh) -> DirectionMasks {
    let masks: Vec<[u32; WORDS]> = (0..2 * mesh.triangle_count())
        .map(|i| match i % 7 {
            0 | 1 | 2 => [0; WORDS],
            3 => [u32::MAX; WORDS],
            r => std::array::from_fn(|w| (0x9e37_79b9u32.wrapping_mul((r * 31 + w) as u32)) >> (i % 3)),
        })
        .collect();
    DirectionMasks::from_masks(&masks)
}

#[test]
fn direction_masks_round_trip_and_are_refused_when_damaged() {
    let mesh = sphere();
    for flag_only in [false, true] {
        let mut table = synthetic_table(&mesh, BakeParams::paper());
        if flag_only {
            table = table.to_flag_only();
        }
        table.masks = Some(synthetic_masks(&mesh));
        let glb = write_baked_glb(&mesh, &table, "sphere").unwrap();
        let (_, back) = read_baked_glb("sphere.glb", &glb).unwrap();
        assert_eq!(back.masks, table.masks);
        assert_eq!(back.to_bytes(), table.to_bytes(), "the table file read back (masks section included) differs");
        // Without masks the field is absent, and the GLB is the one without them
        let mut plain = table.clone();
        plain.masks = None;
        let plain_glb = write_baked_glb(&mesh, &plain, "sphere").unwrap();
        assert!(!json_chunk(&plain_glb).contains("directionMasks"));
        assert_eq!(read_baked_glb("sphere.glb", &plain_glb).unwrap().1.masks, None);
    }
    let mut table = synthetic_table(&mesh, BakeParams::paper());
    let masks = synthetic_masks(&mesh);
    table.masks = Some(masks.clone());
    let glb = write_baked_glb(&mesh, &table, "sphere").unwrap();
    let json = json_chunk(&glb);
    let expect_err = |bytes: &[u8], needle: &str| {
        let e = read_baked_glb("bad.glb", bytes).unwrap_err().to_string();
        assert!(e.starts_with("bad.glb") && e.contains("directionMasks") && e.contains(needle), "expected '{needle}' in: {e}");
    };
    // The masks' words end the binary chunk: a flipped bit there fails their checksum
    let mut flipped = glb.clone();
    let n = flipped.len();
    flipped[n - 3] ^= 0x10;
    expect_err(&flipped, "checksum");
    // Another grid
    expect_err(&with_json(&glb, &json.replace("\"grid\":16", "\"grid\":8")), "grid is 8");
    // A pool entry count the words do not hold
    let entries = format!("\"entries\":{}", masks.entries());
    expect_err(&with_json(&glb, &json.replace(&entries, &format!("\"entries\":{}", masks.entries() + 1))), "bytes, but the counts need");
    // Counts whose bytes overflow 64 bits (a check that overflowed would accept or panic)
    for huge in [1u64 << 58, 1 << 59, 1 << 60, 1 << 61, u64::MAX] {
        let edited = with_json(&glb, &json.replace(&entries, &format!("\"entries\":{huge}")));
        // 2^58 masks are 2^63 bytes, which a u64 still counts
        expect_err(&edited, if huge == 1 << 58 { "bytes, but the counts need 9223372036854775808" } else { "more masks than any file holds" });
    }
    // A view that is not there
    let index_view = format!("\"index\":{}", json.split("\"index\":").nth(1).unwrap().split(&[',', '}'][..]).next().unwrap());
    expect_err(&with_json(&glb, &json.replace(&index_view, "\"index\":999")), ".index: buffer view 999 does not exist");
    // An index past the pool, resealed so that only the structure is wrong
    // (the index and then the words end the binary chunk, which needs no padding: all words)
    let index_at = glb.len() - 4 * (masks.words.len() + masks.index.len());
    let mut past = glb.clone();
    past[index_at + 4..index_at + 8].copy_from_slice(&(masks.entries() as u32).to_le_bytes());
    let past = mirrorbake_assets::baked_glb::reseal_baked_glb(&past).unwrap();
    expect_err(&past, &format!("mask {} of a pool of {}", masks.entries(), masks.entries()));
    // Masks for another mesh cannot be written
    let mut wrong = table.clone();
    wrong.masks = Some(DirectionMasks { index: masks.index[..masks.index.len() - 2].to_vec(), words: masks.words.clone() });
    assert!(write_baked_glb(&mesh, &wrong, "x").unwrap_err().contains("direction masks do not fit"));
}
