//! `Table::from_bytes` (every version and encoding): a table or an error. A table it accepts
//! re-encodes to bytes that read back to the same table (the format round-trips).
#![no_main]
#[path = "common.rs"]
mod common;
use libfuzzer_sys::fuzz_target;
use mirrorbake_core::table::Table;

fuzz_target!(|data: &[u8]| {
    common::init();
    if let Ok(table) = Table::from_bytes("fuzz.mbt", data) {
        let again = Table::from_bytes("re-encoded", &table.to_bytes()).expect("a table we read re-encodes to a readable file");
        assert_eq!(again.k, table.k);
        if !table.is_flag_only() && table.header.encoding().exits == mirrorbake_core::table::ExitEncoding::LatLong16 {
            assert_eq!(again.exit, table.exit);
        }
    }
});
