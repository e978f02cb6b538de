//! `Table::from_bytes` (every version and encoding): a table or an error. A table it accepts
//! re-encodes to bytes that read back to the same table (the format round-trips).
//! The reader call and its invariants are `common::table`, shared with the regression replay
//! and the smoke test (`crates/mirrorbake-assets/tests/`).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::init();
    let _ = common::table(data);
});
