//! Writing output files so that a crash, a full disk or an odd target never leaves a torn file
//! (`docs/hostile-input.md`, "Outputs"). Every command that writes goes through [`write_output`]:
//!
//! | target | what happens |
//! | --- | --- |
//! | `-`, `/dev/stdout`, `/dev/fd/1`, `/proc/self/fd/1` | written to standard output (`/dev/stderr` and fd 2 likewise to standard error) |
//! | an existing device node, FIFO or socket (`/dev/null`, `/dev/full`, `mkfifo`) | opened and written through: never replaced |
//! | a directory | refused with an error that says so |
//! | a regular file, or a new name | atomic replace: a temporary sibling `.NAME.tmpPID`, written, fsynced, renamed over the target, then the folder fsynced |
//!
//! A symbolic link to a regular file is followed, so the file it points to is replaced and the
//! link stays. After a SIGKILL the target is the old file or the new one, never half of one; the
//! temporary file the killed process left is removed when the next command writing the same
//! target starts ([`preflight`]) and again at its write (only temporaries whose process is
//! gone, so a concurrent writer is never disturbed).
//! [`remove_pending_temps`] lets a signal path delete the temporaries a process is writing, and
//! [`cancel_writes`] (safe to call from a signal handler) makes every later write fail with
//! [`io::ErrorKind::Interrupted`] and abandons one in progress before its rename: after a Ctrl-C
//! the target stays as it was.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// Set by [`cancel_writes`].
static CANCELLED: AtomicBool = AtomicBool::new(false);

/// From now on, [`write_output`] writes nothing: each call fails with
/// [`io::ErrorKind::Interrupted`], and one in progress deletes its temporary file instead of
/// renaming it. One atomic store, so a signal handler may call it.
pub fn cancel_writes() {
    CANCELLED.store(true, Ordering::SeqCst);
}

fn check_cancelled() -> io::Result<()> {
    if CANCELLED.load(Ordering::SeqCst) {
        return Err(io::Error::new(io::ErrorKind::Interrupted, "interrupted"));
    }
    Ok(())
}

/// Where [`write_output`] sends bytes for a given path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutputTarget {
    /// Standard output (`-`, `/dev/stdout`, ...).
    Stdout,
    /// Standard error (`/dev/stderr`, ...).
    Stderr,
    /// An existing file that is not a regular file (device node, FIFO, socket): written through.
    Stream(PathBuf),
    /// A regular file or a new name: replaced atomically. The path has symbolic links resolved
    /// when the file exists.
    File(PathBuf),
}

impl OutputTarget {
    /// True for targets that are written through rather than replaced (standard streams,
    /// devices, FIFOs).
    pub fn is_stream(&self) -> bool {
        !matches!(self, OutputTarget::File(_))
    }
}

/// True when `path` names standard output (`-`, `/dev/stdout`, `/dev/fd/1`, `/proc/self/fd/1`):
/// commands print their reports to standard error then, so the output stays clean.
pub fn is_stdout(path: &Path) -> bool {
    matches!(path.to_str(), Some("-" | "/dev/stdout" | "/dev/fd/1" | "/proc/self/fd/1"))
}

fn is_stderr(path: &Path) -> bool {
    matches!(path.to_str(), Some("/dev/stderr" | "/dev/fd/2" | "/proc/self/fd/2"))
}

/// How [`write_output`] will treat `path`.
///
/// # Errors
/// `path` is a directory.
pub fn classify(path: &Path) -> io::Result<OutputTarget> {
    if is_stdout(path) {
        return Ok(OutputTarget::Stdout);
    }
    if is_stderr(path) {
        return Ok(OutputTarget::Stderr);
    }
    match std::fs::metadata(path) {
        Ok(meta) if meta.is_dir() => Err(io::Error::new(io::ErrorKind::IsADirectory, "is a directory: name a file inside it")),
        Ok(meta) if meta.is_file() => Ok(OutputTarget::File(std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()))),
        Ok(_) => Ok(OutputTarget::Stream(path.to_path_buf())),
        // Absent, or a path through a non-folder: the create below says which
        Err(_) => Ok(OutputTarget::File(path.to_path_buf())),
    }
}

/// Checks, before minutes of work, that [`write_output`] can write `path`: not a directory, a
/// folder that exists, and (for files) one where a temporary file can be created, so a
/// read-only or missing folder is reported up front. Creates nothing that stays.
///
/// # Errors
/// Why the write would fail, as [`write_output`] would say it.
pub fn preflight(path: &Path) -> io::Result<OutputTarget> {
    let target = classify(path)?;
    if let OutputTarget::File(p) = &target {
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let file_name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        // A run killed before its write leaves its probe (or its temporary): cleared here, at
        // the start, so that at most one temporary (this run's) is ever beside the target
        remove_stale_temps(dir, &file_name);
        let probe = dir.join(format!("{}{}", temp_prefix(&file_name), std::process::id()));
        let _ = std::fs::remove_file(&probe);
        OpenOptions::new().write(true).create_new(true).open(&probe).map_err(|e| io::Error::new(e.kind(), format!("{e}: cannot create a file in {}", dir.display())))?;
        let _ = std::fs::remove_file(&probe);
    }
    Ok(target)
}

/// Writes `bytes` to `path` as the module docs describe: standard output for `-`, written
/// through for devices and FIFOs, an atomic replace (temp file, fsync, rename, fsync of the
/// folder) for regular files; a directory is refused.
///
/// # Errors
/// The I/O error, reworded to say what was left: after a failed atomic replace (a full disk,
/// a read-only folder, [`cancel_writes`]) no temporary file remains and the target is as it was.
pub fn write_output(path: &Path, bytes: &[u8]) -> io::Result<()> {
    check_cancelled()?;
    match classify(path)? {
        OutputTarget::Stdout => {
            let mut out = io::stdout().lock();
            out.write_all(bytes)?;
            out.flush()
        }
        OutputTarget::Stderr => {
            let mut out = io::stderr().lock();
            out.write_all(bytes)?;
            out.flush()
        }
        OutputTarget::Stream(p) => {
            let mut f = OpenOptions::new().write(true).open(&p)?;
            f.write_all(bytes)?;
            f.flush()
        }
        OutputTarget::File(p) => replace_atomically(&p, bytes),
    }
}

/// Temporaries this process is writing now, for [`remove_pending_temps`].
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Deletes the temporary files of writes in progress in this process (for a signal path that
/// is about to exit: the targets stay as they were).
pub fn remove_pending_temps() {
    if let Ok(pending) = PENDING.try_lock() {
        for p in pending.iter() {
            let _ = std::fs::remove_file(p);
        }
    }
}

fn temp_prefix(file_name: &str) -> String {
    format!(".{file_name}.tmp")
}

fn replace_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    remove_stale_temps(dir, &file_name);
    let tmp = dir.join(format!("{}{}", temp_prefix(&file_name), std::process::id()));
    let existed = path.exists();
    if let Ok(mut pending) = PENDING.lock() {
        pending.push(tmp.clone());
    }
    let result = (|| {
        // A leftover of an earlier process with our pid: not ours to keep.
        let _ = std::fs::remove_file(&tmp);
        let mut f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        // Keep the permissions of the file being replaced
        if let Ok(meta) = std::fs::metadata(path) {
            let _ = f.set_permissions(meta.permissions());
        }
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        check_cancelled()?;
        std::fs::rename(&tmp, path)?;
        sync_dir(dir)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    if let Ok(mut pending) = PENDING.lock() {
        pending.retain(|p| p != &tmp);
    }
    result.map_err(|e| {
        let left = if existed { "the file is as it was" } else { "no file was created" };
        io::Error::new(e.kind(), format!("{e}: nothing was written ({left}, no temporary file is left)"))
    })
}

/// Flushes the rename to disk: without it a power cut can undo the rename after we said "wrote".
fn sync_dir(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        match File::open(dir).and_then(|d| d.sync_all()) {
            // Some file systems cannot fsync a directory; the rename itself has happened.
            Err(e) if e.kind() == io::ErrorKind::InvalidInput || e.raw_os_error() == Some(22) => Ok(()),
            r => r,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

/// Removes `.NAME.tmpPID` files in `dir` whose process no longer runs (left by a SIGKILL or a
/// power cut). Only on Linux, where `/proc/PID` tells whether a process runs.
fn remove_stale_temps(dir: &Path, file_name: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let prefix = temp_prefix(file_name);
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(|n| n.strip_prefix(&prefix)).and_then(|p| p.parse::<u32>().ok()) else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The temporary files that writes to `path` may leave (for tests and tools): `.NAME.tmp*`
/// siblings of `path`.
pub fn temp_files_for(path: &Path) -> Vec<PathBuf> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Some(file_name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else { return Vec::new() };
    let prefix = temp_prefix(&file_name);
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|it| it.flatten().filter(|e| e.file_name().to_str().is_some_and(|n| n.starts_with(&prefix))).map(|e| e.path()).collect())
        .unwrap_or_default();
    out.sort();
    out
}
