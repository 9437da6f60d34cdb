//! Signals that end a process (Ctrl-C's `SIGINT`, `SIGTERM`, `SIGHUP`) while it writes.
//!
//! Killed while staging, a command left every temporary file it had written behind
//! (hidden `.spacetime-*.tmp` files, one per frame: 2,000 of them, 30 MB, for a
//! 3,000-frame sequence stopped four seconds in); killed while putting them in
//! place, it left some frames new and the rest old, with hard-link backups beside them.
//! With [`install`], a signal that arrives while files of this process are staged or
//! being renamed is held instead: staging stops at the next file
//! ([`IoError::Interrupted`]), the staged files are removed as their
//! [`Outputs`](crate::Outputs) drops, and renames already under way are finished, so the
//! outputs are all in place or none is. [`end_if_interrupted`] then ends the process by
//! that signal. At any other time the signal acts at once, as it did before: nothing of
//! this process is on disk to clean up. A second signal while one is held acts at once
//! too (what it leaves is then what the first would have).

use crate::error::IoError;
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering::SeqCst};

/// How many write scopes ([`Writing`]) are open.
static WRITING: AtomicUsize = AtomicUsize::new(0);
/// The signal held, 0 for none.
static HELD: AtomicI32 = AtomicI32::new(0);

/// Open while this process has files staged or being put in place: a signal that
/// arrives meanwhile is held (once [`install`] is called).
#[derive(Debug)]
pub(crate) struct Writing(());

impl Writing {
    pub(crate) fn start() -> Self {
        WRITING.fetch_add(1, SeqCst);
        Writing(())
    }
}

impl Drop for Writing {
    fn drop(&mut self) {
        WRITING.fetch_sub(1, SeqCst);
    }
}

/// [`IoError::Interrupted`] where a signal is held: staging stops before the next file.
pub(crate) fn check() -> Result<(), IoError> {
    match held() {
        None => Ok(()),
        Some(signal) => Err(IoError::Interrupted { signal: signal_name(signal) }),
    }
}

/// The signal held since it arrived during a write, if any.
pub fn held() -> Option<i32> {
    Some(HELD.load(SeqCst)).filter(|&s| s != 0)
}

/// The held signal's name (`SIGINT`), if any.
pub fn held_name() -> Option<&'static str> {
    held().map(signal_name)
}

/// Holds `SIGINT`, `SIGTERM` and `SIGHUP` while files are written (module docs). For a
/// program's `main`, before any thread is started; a library (the Python package, whose
/// interpreter has its own handler) does not call it. Does nothing off Unix.
pub fn install() {
    #[cfg(unix)]
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only reads and writes atomics and calls `signal` and
        // `raise`, both async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            // A signal the process was started ignoring (a shell's `nohup`, or a
            // background job's SIGINT) stays ignored.
            let mut old: libc::sigaction = std::mem::zeroed();
            if libc::sigaction(signal, std::ptr::null(), &mut old) == 0 && old.sa_sigaction != libc::SIG_IGN {
                libc::sigaction(signal, &action, std::ptr::null_mut());
            }
        }
    }
}

/// Ends the process by the held signal, as it would have ended had it come at another
/// time (a calling shell sees the signal, exit status 128 + its number); returns where
/// none is held.
pub fn end_if_interrupted() {
    #[cfg(unix)]
    if let Some(signal) = held() {
        end_by(signal);
    }
}

#[cfg(unix)]
extern "C" fn on_signal(signal: libc::c_int) {
    if WRITING.load(SeqCst) == 0 || HELD.swap(signal, SeqCst) != 0 {
        end_by(signal);
    }
}

/// The signal's default action (ending the process), taken now.
#[cfg(unix)]
fn end_by(signal: libc::c_int) {
    // SAFETY: both calls are async-signal-safe.
    unsafe {
        libc::signal(signal, libc::SIG_DFL);
        libc::raise(signal);
    }
}

fn signal_name(signal: i32) -> &'static str {
    #[cfg(unix)]
    match signal {
        libc::SIGINT => return "SIGINT",
        libc::SIGTERM => return "SIGTERM",
        libc::SIGHUP => return "SIGHUP",
        _ => {}
    }
    let _ = signal;
    "a signal"
}
