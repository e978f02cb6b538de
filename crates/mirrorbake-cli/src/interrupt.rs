//! Ctrl-C (SIGINT) and SIGTERM: stop within a second and leave nothing behind.
//!
//! The first signal sets a flag that the bake checks before every tile of vertices (at most 16)
//! ([`mirrorbake_bake::BakeOptions::cancel`]) and cancels every write
//! ([`mirrorbake_core::output::cancel_writes`]: a write in progress deletes its temporary file
//! instead of renaming it), so a command returns early and `main` exits with status 130. Work
//! that does not check the flag (a CPU render, an image decode) is cut short by a watchdog
//! thread: one second after the signal it deletes this process's temporary files and exits with
//! 130. A second signal exits at once (the next write to the same target removes a temporary
//! file left then).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// The exit status after an interrupt (128 + SIGINT), as shells report it.
pub const EXIT_INTERRUPTED: u8 = 130;

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The flag the first signal sets (shared with the bake).
pub fn flag() -> Arc<AtomicBool> {
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false))).clone()
}

/// True once SIGINT or SIGTERM arrived.
pub fn requested() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::SeqCst))
}

/// Installs the handlers and starts the watchdog. Call once, first thing in `main`.
pub fn install() {
    let flag = flag();
    #[cfg(unix)]
    unsafe {
        // Only async-signal-safe work in the handler: atomic loads and stores, _exit.
        extern "C" fn on_signal(_: libc::c_int) {
            let Some(flag) = FLAG.get() else { return };
            if flag.swap(true, Ordering::SeqCst) {
                unsafe { libc::_exit(EXIT_INTERRUPTED as libc::c_int) };
            }
            mirrorbake_core::output::cancel_writes();
        }
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_signal as *const () as usize;
        action.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(libc::SIGINT, &action, std::ptr::null_mut());
        libc::sigaction(libc::SIGTERM, &action, std::ptr::null_mut());
    }
    // The watchdog: a polled flag, because a signal handler may not take locks or allocate.
    let spawned = std::thread::Builder::new().name("interrupt-watchdog".into()).spawn(move || {
        while !flag.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(900));
        mirrorbake_core::output::remove_pending_temps();
        eprintln!("mirrorbake: interrupted");
        std::process::exit(EXIT_INTERRUPTED as i32);
    });
    if let Err(e) = spawned {
        eprintln!("warning: no Ctrl-C watchdog ({e}); an interrupted render finishes before it stops");
    }
}
