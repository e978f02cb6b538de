//! Table format v2 (and v1): every encoding round-trips, v1 files still read, flag-only tables
//! keep exactly the k ≠ 1 flags, and bad input of every kind gives a `TableError` naming the
//! file and the field, never a panic.

use mirrorbake_core::dirs::ExitQuantizer;
use mirrorbake_core::table::octahedral::OCT16_MAX_ERROR_DEG;
use mirrorbake_core::visibility::{DirectionMasks, Mask};
use mirrorbake_core::table::{
    BakeParams, Compression, Contents, Encoding, ExitEncoding, Storage, Table, TableError, TableHeader, FLAGGED, FORMAT_VERSION, FORMAT_VERSION_V1, TRAPPED,
};

/// A deterministic table shaped like a teapot's: ~80 % k = 1, a tail of k = 2..=8, ~5 % trapped,
/// exits spread over the whole grid but smooth within a vertex.
fn synthetic(vertices: usize) -> Table {
    let params = BakeParams::paper();
    let s = params.layout.count();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut k = vec![1u8; vertices * s];
    let mut exit = vec![0u16; vertices * s];
    for v in 0..vertices {
        let base = (next() % 32_000) as u16;
        for si in 0..s {
            let i = v * s + si;
            let r = next() % 100;
            k[i] = match r {
                0..=79 => 1,
                80..=91 => 2,
                92..=94 => (3 + next() % 6) as u8,
                _ => TRAPPED,
            };
            if k[i] >= 2 {
                exit[i] = ((base as u32 + si as u32 * 3 + (next() % 5) as u32) % ExitQuantizer::PAPER.count()) as u16;
            }
        }
    }
    let header = TableHeader {
        version: FORMAT_VERSION,
        encoding: Encoding::DENSE.to_bits(),
        mesh_fingerprint: 0x0123_4567_89ab_cdef,
        vertex_count: vertices as u32,
        triangle_count: 2 * vertices as u32,
        params,
        rays_traced: 12_345,
    };
    Table { header, k, exit, masks: None }
}

fn all_encodings() -> Vec<Encoding> {
    let mut out = vec![];
    for storage in [Storage::Dense, Storage::Sparse] {
        for exits in [ExitEncoding::LatLong16, ExitEncoding::Octahedral16] {
            for compression in [Compression::None, Compression::Zstd] {
                for contents in [Contents::Full, Contents::FlagOnly] {
                    let e = Encoding { storage, exits, compression, contents };
                    if e.validate().is_ok() {
                        out.push(e);
                    }
                }
            }
        }
    }
    out
}

fn with_encoding(table: &Table, enc: Encoding) -> Table {
    let mut t = if enc.contents == Contents::FlagOnly { table.to_flag_only() } else { table.clone() };
    t.header.version = FORMAT_VERSION;
    t.header.encoding = enc.to_bits();
    t
}

/// Recomputes the trailing CRC-32 after a deliberate edit, so the reader gets past the checksum.
fn fix_crc(bytes: &mut [u8]) {
    let n = bytes.len() - 4;
    let crc = crc32fast::hash(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
}

fn angle_deg(q: ExitQuantizer, a: u16, b: u16) -> f32 {
    q.decode(a as u32).dot(q.decode(b as u32)).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn every_encoding_round_trips() {
    let table = synthetic(60);
    let q = table.header.params.quantizer;
    for enc in all_encodings() {
        let t = with_encoding(&table, enc);
        let bytes = t.to_bytes();
        assert_eq!(bytes.len(), t.encoded_len(), "{enc}");
        let back = Table::from_bytes("t.mbt", &bytes).unwrap_or_else(|e| panic!("{enc}: {e}"));
        assert_eq!(back.header, t.header, "{enc}");
        assert_eq!(back.k, t.k, "{enc}");
        assert_eq!(back.is_flag_only(), enc.contents == Contents::FlagOnly);
        match enc.exits {
            ExitEncoding::LatLong16 => assert_eq!(back.exit, t.exit, "{enc}"),
            // Octahedral codes are decoded back into the lat-long grid: one more rounding.
            ExitEncoding::Octahedral16 => {
                let bound = OCT16_MAX_ERROR_DEG + q.max_error_rad().to_degrees() + 1e-3;
                for i in (0..t.k.len()).filter(|&i| t.k[i] >= 2) {
                    let a = angle_deg(q, back.exit[i], t.exit[i]);
                    assert!(a <= bound, "{enc}: sample {i} moved {a}°");
                }
            }
        }
        // The same table gives the same bytes.
        assert_eq!(t.to_bytes(), bytes, "{enc}");
    }
}

#[test]
fn sparse_zstd_is_smaller_than_dense() {
    let table = synthetic(200);
    let dense = table.encode(Encoding::DENSE).len();
    let compact = table.encode(Encoding::COMPACT).len();
    let flags = table.encode(Encoding::FLAGS).len();
    assert!(compact * 2 < dense, "compact {compact} vs dense {dense}");
    // 1 bit per sample is the uncompressed bound of a flag-only table.
    assert!(flags < 96 + 64 + 200 * 257 / 8 + 200, "flags {flags}");
    let (_, parts) = table.encode_with_parts(Encoding::COMPACT);
    let names: Vec<_> = parts.iter().map(|p| p.name).collect();
    assert_eq!(names, ["header", "directory", "offsets", "mask", "k", "exits", "checksum"]);
    assert_eq!(parts.iter().map(|p| p.stored_bytes).sum::<u64>() as usize, compact);
}

#[test]
fn version_1_files_still_read() {
    let mut table = synthetic(30);
    table.header.version = FORMAT_VERSION_V1;
    let bytes = table.to_bytes();
    assert_eq!(&bytes[8..12], &1u32.to_le_bytes());
    let n = table.k.len();
    assert_eq!(bytes.len(), 96 + n + n % 2 + 2 * n + 4);
    assert_eq!(bytes.len(), table.encoded_len());
    let back = Table::from_bytes("v1.mbt", &bytes).unwrap();
    assert_eq!(back, table);
    // Re-encoded as v2 it is the same table.
    let v2 = Table::from_bytes("v2.mbt", &back.encode(Encoding::COMPACT)).unwrap();
    assert_eq!((v2.k, v2.exit), (table.k, table.exit));
}

#[test]
fn flag_only_keeps_exactly_the_k_not_one_flags() {
    let table = synthetic(40);
    let flags = table.to_flag_only();
    assert!(flags.is_flag_only() && !table.is_flag_only());
    for (a, b) in table.k.iter().zip(&flags.k) {
        assert_eq!(*a == 1, *b == 1);
        assert!(*b == 1 || *b == FLAGGED);
    }
    // Writing a full table flag-only drops its exits; a flag-only table stays flag-only.
    let back = Table::from_bytes("f.mbt", &table.encode(Encoding::FLAGS)).unwrap();
    assert_eq!(back.k, flags.k);
    assert!(back.is_flag_only() && back.exit.iter().all(|&e| e == 0));
    let again = Table::from_bytes("f.mbt", &back.encode(Encoding::COMPACT)).unwrap();
    assert!(again.is_flag_only());
}

#[test]
fn truncated_or_flipped_files_are_refused_for_every_encoding() {
    let table = synthetic(12);
    for enc in all_encodings() {
        let bytes = with_encoding(&table, enc).to_bytes();
        // Truncated anywhere
        let step = (bytes.len() / 97).max(1);
        for cut in (0..bytes.len()).step_by(step).chain([bytes.len() - 1]) {
            let err = Table::from_bytes("cut.mbt", &bytes[..cut]).unwrap_err();
            assert!(matches!(err, TableError::Truncated { .. } | TableError::BadMagic { .. }), "{enc}, cut {cut}: {err}");
            assert!(err.to_string().contains("cut.mbt"), "{err}");
        }
        // One flipped byte anywhere: header, directory, sections, checksum
        let step = (bytes.len() / 301).max(1);
        for at in (0..bytes.len()).step_by(step).chain([bytes.len() - 1]) {
            let mut bad = bytes.clone();
            bad[at] ^= 0x20;
            let err = Table::from_bytes("flip.mbt", &bad).unwrap_err();
            assert!(err.to_string().contains("flip.mbt"), "{enc}, byte {at}: {err}");
            if at >= 16 {
                assert!(matches!(err, TableError::Checksum { .. } | TableError::Truncated { .. } | TableError::BadField { field: "payload_bytes", .. }), "{enc}, byte {at}: {err}");
            }
        }
    }
}

#[test]
fn bad_fields_behind_a_valid_checksum_are_named() {
    let table = synthetic(10);
    let edit = |enc: Encoding, f: &dyn Fn(&mut Vec<u8>)| {
        let mut b = table.encode(enc);
        f(&mut b);
        fix_crc(&mut b);
        Table::from_bytes("edit.mbt", &b).unwrap_err()
    };
    // Unknown version, encoding word, reserved bits
    let err = edit(Encoding::COMPACT, &|b| b[8] = 3);
    assert!(matches!(err, TableError::Version { found: 3, .. }), "{err}");
    let err = edit(Encoding::COMPACT, &|b| b[12] = 0x03);
    assert!(matches!(err, TableError::BadField { field: "encoding", .. }) && err.to_string().contains("storage"), "{err}");
    // Bit 8 is the shard flag (docs/table-format.md, "Shards"), bit 9 the masks flag: 10–31 are reserved
    let err = edit(Encoding::COMPACT, &|b| b[13] = 0x04);
    assert!(matches!(err, TableError::BadField { field: "encoding", .. }) && err.to_string().contains("reserved"), "{err}");
    // The shard flag on a whole table: its first section is no shard section
    let err = edit(Encoding::COMPACT, &|b| b[13] = 0x01);
    assert!(matches!(err, TableError::BadSection { section: "shard", .. }), "{err}");
    let err = edit(Encoding::COMPACT, &|b| b[12] = 0x21);
    assert!(err.to_string().contains("compression"), "{err}");
    // Flag-only must be dense
    let err = edit(Encoding::FLAGS, &|b| b[12] |= 1);
    assert!(matches!(err, TableError::BadField { field: "encoding", .. }), "{err}");
    // Counts that do not match the sections
    let err = edit(Encoding::COMPACT, &|b| b[80] ^= 1);
    assert!(matches!(err, TableError::BadSection { .. } | TableError::BadField { .. }), "{err}");
    // A directory entry with the wrong raw length
    let err = edit(Encoding::COMPACT, &|b| b[96 + 8] ^= 4);
    assert!(matches!(err, TableError::BadSection { section: "offsets", .. }), "{err}");
    // A stored length running past the payload
    let err = edit(Encoding::COMPACT, &|b| b[96 + 16 + 7] = 0x7f);
    assert!(matches!(err, TableError::BadSection { section: "mask", .. }), "{err}");
    // Garbage inside a zstd frame
    let err = edit(Encoding::COMPACT, &|b| {
        let at = 96 + 64 + 4;
        b[at] ^= 0xff;
        b[at + 1] ^= 0xff;
    });
    assert!(matches!(err, TableError::BadSection { section: "offsets", .. }), "{err}");

    // Uncompressed sparse: offsets, mask padding, k = 1 stored, exit index out of range
    let raw = Encoding { compression: Compression::None, ..Encoding::COMPACT };
    let s = 257usize;
    let v = 10usize;
    let offsets_at = 96 + 64;
    let mask_at = offsets_at + 4 * (v + 1);
    let k_at = mask_at + v * s.div_ceil(8);
    let err = edit(raw, &|b| b[offsets_at + 4] ^= 1);
    assert!(matches!(err, TableError::BadSection { section: "offsets", .. }) && err.to_string().contains("vertex 0"), "{err}");
    let err = edit(raw, &|b| b[mask_at + 32] |= 0x80);
    assert!(matches!(err, TableError::BadSection { section: "mask", .. }) && err.to_string().contains("padding"), "{err}");
    let err = edit(raw, &|b| b[k_at] = 1);
    assert!(matches!(err, TableError::BadSample { vertex: 0, .. }), "{err}");
    let err = edit(raw, &|b| b[k_at] = 9);
    assert!(err.to_string().contains("exceeds K"), "{err}");
    let flagged = table.k.iter().filter(|&&k| k != 1).count();
    let exits = table.k.iter().filter(|&&k| k >= 2).count();
    let err = edit(raw, &|b| {
        // The first exit's high byte: past the 32,514-direction grid.
        b[k_at + flagged + exits] = 0xff;
    });
    assert!(matches!(err, TableError::BadSample { .. }) && err.to_string().contains("exit index"), "{err}");
    // Trailing bytes after the checksum
    let mut b = table.encode(Encoding::COMPACT);
    b.extend_from_slice(&[0; 4]);
    assert!(matches!(Table::from_bytes("t.mbt", &b), Err(TableError::BadField { field: "payload_bytes", .. })));
}

/// Masks shaped like a real mesh's: most sides empty or full, a few distinct partial masks
/// shared by several sides.
fn synthetic_masks(triangles: usize) -> DirectionMasks {
    let partial: Vec<Mask> = (0..5u32).map(|i| std::array::from_fn(|w| (0x9e37_79b9u32.wrapping_mul(i * 8 + w as u32 + 1)) | 1)).collect();
    let sides: Vec<Mask> = (0..2 * triangles)
        .map(|i| match i % 7 {
            0 | 3 => [0; 8],
            1 | 5 => [u32::MAX; 8],
            _ => partial[i % partial.len()],
        })
        .collect();
    DirectionMasks::from_masks(&sides)
}

#[test]
fn direction_masks_round_trip_in_every_encoding() {
    let mut table = synthetic(20);
    let masks = synthetic_masks(table.header.triangle_count as usize);
    assert!(masks.entries() > 2 && masks.entries() < 2 * 40 + 2);
    table.masks = Some(masks.clone());
    for enc in all_encodings() {
        let t = with_encoding(&table, enc);
        assert_eq!(t.masks.as_ref(), Some(&masks), "{enc}: to_flag_only keeps the masks");
        let bytes = t.to_bytes();
        assert_eq!(bytes.len(), t.encoded_len(), "{enc}");
        assert_eq!(bytes[13] & 0x02, 0x02, "{enc}: the masks flag is set");
        let back = Table::from_bytes("m.mbt", &bytes).unwrap_or_else(|e| panic!("{enc}: {e}"));
        assert_eq!(back.masks.as_ref(), Some(&masks), "{enc}");
        assert_eq!(back.k, t.k, "{enc}");
        // Re-encoding what was read gives the same bytes (octahedral exits come back re-quantised
        // to the lat-long grid, so only lat-long ones); without masks the file is smaller.
        if enc.exits == ExitEncoding::LatLong16 {
            assert!(back.to_bytes() == bytes, "{enc}: re-encoded bytes differ");
        }
        let plain = Table { masks: None, ..t.clone() }.to_bytes();
        assert!(plain.len() < bytes.len(), "{enc}");
        assert_eq!(plain[13] & 0x02, 0, "{enc}");
        assert_eq!(Table::from_bytes("p.mbt", &plain).unwrap().masks, None, "{enc}");
    }
    // The sections come after the encoding's own, in this order
    let (_, parts) = table.encode_with_parts(Encoding::FLAGS);
    let names: Vec<_> = parts.iter().map(|p| p.name).collect();
    assert_eq!(names, ["header", "directory", "mask", "masks_index", "masks_words", "checksum"]);
}

#[test]
fn bad_direction_masks_are_named() {
    let table = synthetic(10);
    let t = table.header.triangle_count as usize;
    let with = |m: DirectionMasks| {
        let bytes = Table { masks: Some(m), ..table.clone() }.encode(Encoding::FLAGS);
        Table::from_bytes("bad.mbt", &bytes).unwrap_err()
    };
    let good = synthetic_masks(t);
    // An index past the pool
    let mut m = good.clone();
    m.index[7] = m.entries() as u32;
    let err = with(m);
    assert!(matches!(err, TableError::BadSection { section: "masks_index", .. }) && err.to_string().contains("bad.mbt") && err.to_string().contains("triangle 3 side 1"), "{err}");
    // Pool entries 0 and 1 must be the empty and the full mask
    let mut m = good.clone();
    m.words[3] = 1;
    let err = with(m);
    assert!(matches!(err, TableError::BadSection { section: "masks_index", .. }) && err.to_string().contains("empty"), "{err}");
    // A pool of a partial mask, or larger than one mask per triangle side
    let mut m = good.clone();
    m.words.truncate(8 + 4);
    let err = with(m);
    assert!(matches!(err, TableError::BadSection { section: "masks_words", .. }), "{err}");
    let mut m = good.clone();
    m.words.resize(8 * (2 * t + 3), 7);
    let err = with(m);
    assert!(matches!(err, TableError::BadSection { section: "masks_words", .. }), "{err}");
    // The masks flag with the sections missing: a truncated or foreign file
    let mut b = table.encode(Encoding::FLAGS);
    b[13] |= 0x02;
    fix_crc(&mut b);
    assert!(Table::from_bytes("nf.mbt", &b).is_err());
}

#[test]
fn tables_past_2_24_samples_round_trip() {
    // 65,600 vertices × 257 = 16,859,200 samples, past 2^24 (16,777,216): where an index went
    // through an f32 or a 24-bit field, the last vertices' samples would come back wrong
    let table = synthetic(65_600);
    assert!(table.k.len() > 1 << 24);
    for enc in [Encoding::DENSE, Encoding::COMPACT, Encoding { compression: Compression::None, ..Encoding::COMPACT }] {
        let back = Table::from_bytes("big.mbt", &table.encode(enc)).unwrap();
        assert_eq!(back.header.vertex_count, 65_600, "{enc}");
        assert!(back.k == table.k && back.exit == table.exit, "{enc}: samples differ");
    }
    let flags = Table::from_bytes("big.mbt", &table.encode(Encoding::FLAGS)).unwrap();
    assert!(flags.k.iter().zip(&table.k).all(|(&f, &k)| (f == FLAGGED) == (k != 1)));
}

#[test]
fn headers_past_2_31_and_2_32_samples_are_refused_without_overflow() {
    // A header alone claiming 8,400,000 vertices (× 257 = 2,158,800,000 samples: past 2^31, a
    // signed 32-bit index's end) or 16,800,000 (past 2^32, the format's end): each is refused
    // by its check, naming the field, before anything is allocated
    let table = synthetic(10);
    for (vertices, needle) in [(8_400_000u32, "--max-table-samples"), (16_800_000, "2^32")] {
        let mut b = table.encode(Encoding::COMPACT);
        b[24..28].copy_from_slice(&vertices.to_le_bytes());
        fix_crc(&mut b);
        let err = Table::from_bytes("huge.mbt", &b).unwrap_err();
        assert!(matches!(err, TableError::BadField { field: "vertex_count", .. }) && err.to_string().contains(needle), "{vertices}: {err}");
    }
    // Raised past them, the 2^31 header reads as far as its sections, which do not match it
    mirrorbake_core::limits::set(mirrorbake_core::limits::Limits { max_table_samples: 1 << 32, ..Default::default() });
    let mut b = table.encode(Encoding::COMPACT);
    b[24..28].copy_from_slice(&8_400_000u32.to_le_bytes());
    fix_crc(&mut b);
    let err = Table::from_bytes("huge.mbt", &b).unwrap_err();
    mirrorbake_core::limits::set(Default::default());
    assert!(matches!(err, TableError::BadSection { .. } | TableError::BadField { .. }), "{err}");
}
