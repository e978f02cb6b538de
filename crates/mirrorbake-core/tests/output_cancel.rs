//! `output::cancel_writes` (what a Ctrl-C handler calls) stops every later write and leaves
//! the target as it was. Its own test binary: the cancel is process-wide and permanent.

use mirrorbake_core::output::{cancel_writes, temp_files_for, write_output};

#[test]
fn after_a_cancel_nothing_is_written_and_the_old_file_stays() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mbt");
    write_output(&path, b"old").unwrap();
    cancel_writes();
    let err = write_output(&path, b"new").unwrap_err();
    assert_eq!(err.kind(), std::io::ErrorKind::Interrupted);
    assert_eq!(std::fs::read(&path).unwrap(), b"old");
    assert!(temp_files_for(&path).is_empty());
    let fresh = dir.path().join("fresh.mbt");
    assert!(write_output(&fresh, b"x").is_err());
    assert!(!fresh.exists());
}
