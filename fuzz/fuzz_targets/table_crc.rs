//! `table` with the checksum made right: the input's `payload_bytes` is set from its length and
//! its CRC-32 recomputed (`mirrorbake_core::table::reseal`) before `Table::from_bytes`, so a
//! mutation reaches the field, directory and payload checks instead of dying at the checksum.
//! The reader call and its invariants are `common::table_crc`, shared with the regression replay
//! and the smoke test (`crates/mirrorbake-assets/tests/`).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let _ = common::table_crc(data);
});
