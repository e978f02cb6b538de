//! `mirrorbake_core::output`: atomic replaces of regular files, write-through for devices,
//! FIFOs and standard output, directories refused, stale temporaries of dead processes removed.

use mirrorbake_core::output::{classify, preflight, temp_files_for, write_output, OutputTarget};
use std::path::Path;

#[test]
fn regular_files_are_replaced_whole_and_keep_their_permissions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mbt");
    write_output(&path, b"old").unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
    }
    write_output(&path, b"new contents").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new contents");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o640);
    }
    assert!(temp_files_for(&path).is_empty(), "{:?}", temp_files_for(&path));
}

#[test]
fn a_directory_is_refused_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let err = write_output(dir.path(), b"x").unwrap_err();
    assert_eq!(err.kind(), std::io::ErrorKind::IsADirectory);
    assert!(err.to_string().contains("is a directory"), "{err}");
    assert!(dir.path().is_dir());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    assert!(preflight(dir.path()).is_err());
}

#[cfg(unix)]
#[test]
fn devices_and_standard_streams_are_written_through() {
    assert_eq!(classify(Path::new("-")).unwrap(), OutputTarget::Stdout);
    assert_eq!(classify(Path::new("/dev/stdout")).unwrap(), OutputTarget::Stdout);
    assert_eq!(classify(Path::new("/dev/stderr")).unwrap(), OutputTarget::Stderr);
    assert_eq!(classify(Path::new("/dev/null")).unwrap(), OutputTarget::Stream("/dev/null".into()));
    write_output(Path::new("/dev/null"), b"discarded").unwrap();
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    if Path::new("/dev/full").exists() {
        let err = write_output(Path::new("/dev/full"), &[0u8; 4096]).unwrap_err();
        assert_eq!(err.raw_os_error(), Some(28), "{err}");
        assert!(std::fs::metadata("/dev/full").unwrap().file_type().is_char_device(), "/dev/full was replaced");
    }
}

#[cfg(unix)]
#[test]
fn a_fifo_is_written_through_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let status = std::process::Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
    assert!(status.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let bytes: Vec<u8> = (0..200_000u32).map(|i| (i * 7 % 251) as u8).collect();
    write_output(&fifo, &bytes).unwrap();
    assert_eq!(reader.join().unwrap(), bytes);
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(temp_files_for(&fifo).is_empty());
}

#[test]
fn a_path_through_a_regular_file_fails_for_root_too_and_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("plain");
    std::fs::write(&file, b"x").unwrap();
    let target = file.join("t.mbt");
    let err = preflight(&target).unwrap_err();
    assert!(err.to_string().contains("cannot create a file in"), "{err}");
    let err = write_output(&target, b"data").unwrap_err();
    assert!(err.to_string().contains("nothing was written"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[cfg(unix)]
#[test]
fn a_symlink_keeps_pointing_at_the_replaced_file() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.mbt");
    let link = dir.path().join("link.mbt");
    std::fs::write(&real, b"old").unwrap();
    std::os::unix::fs::symlink(&real, &link).unwrap();
    write_output(&link, b"new").unwrap();
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read(&real).unwrap(), b"new");
}

#[cfg(target_os = "linux")]
#[test]
fn temporaries_of_dead_processes_are_removed_by_the_next_write() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mbt");
    // No process has a pid above the kernel's largest pid_max (2^22).
    let dead = dir.path().join(".t.mbt.tmp4194305");
    // pid 1 runs as long as the machine does: its temporary belongs to a live writer.
    let live = dir.path().join(".t.mbt.tmp1");
    let other = dir.path().join(".other.mbt.tmp4194305");
    for p in [&dead, &live, &other] {
        std::fs::write(p, b"torn").unwrap();
    }
    write_output(&path, b"whole").unwrap();
    assert!(!dead.exists(), "a dead process's temporary survived");
    assert!(live.exists(), "a live process's temporary was removed");
    assert!(other.exists(), "another target's temporary was removed");
    assert_eq!(std::fs::read(&path).unwrap(), b"whole");
}
