//! SIGINT and SIGTERM (Ctrl-C, `kill`, a cancelled Slurm task): noted in a flag that the long
//! loops look at, so that a run stops where it is, stops its YADE child too, keeps what it
//! wrote in `DIR.partial` marked incomplete with the reason, and exits 130 or 143.

use crate::error::DemparError;
use std::sync::atomic::{AtomicI32, AtomicI64, Ordering};
use std::sync::Once;

/// The signal received (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
static INSTALL: Once = Once::new();

/// When the first signal came (CLOCK_MONOTONIC, whole milliseconds; 0: none yet).
static FIRST_MS: AtomicI64 = AtomicI64::new(0);
/// A signal this soon after the first is the same request again, not an insistence:
/// coreutils `timeout` sends SIGTERM to its child and then to the whole group, so dempar gets
/// two at once, and ending at the second left stale locks mid-cleanup.
const REPEAT_MS: i64 = 2000;

fn now_ms() -> i64 {
    // SAFETY: clock_gettime is async-signal-safe and writes only `t`.
    let mut t: libc::timespec = unsafe { std::mem::zeroed() };
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
    (t.tv_sec as i64) * 1000 + (t.tv_nsec as i64) / 1_000_000 + 1
}

extern "C" fn note(sig: libc::c_int) {
    // Only atomics, clock_gettime and _exit: what a signal handler may safely call.
    let now = now_ms();
    match FIRST_MS.compare_exchange(0, now, Ordering::SeqCst, Ordering::SeqCst) {
        Ok(_) => SIGNAL.store(sig, Ordering::SeqCst),
        // A second request, later than a repeat: end at once, as without dempar's handling.
        Err(first) if now - first > REPEAT_MS => unsafe { libc::_exit(128 + sig) },
        Err(_) => {}
    }
}

/// Installs the handlers (once). A second signal more than 2 s after the first ends the
/// process at once, as without dempar's handling; one sooner is the same request repeated.
pub fn install() {
    INSTALL.call_once(|| {
        // SIGHUP (a closed terminal, `kill -HUP`) is a request to stop like SIGTERM.
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: `note` is async-signal-safe (atomics, clock_gettime, _exit).
            unsafe {
                let mut act: libc::sigaction = std::mem::zeroed();
                act.sa_sigaction = note as *const () as usize;
                act.sa_flags = libc::SA_RESTART;
                libc::sigemptyset(&mut act.sa_mask);
                libc::sigaction(sig, &act, std::ptr::null_mut());
            }
        }
    });
}

/// The signal received so far, if any.
pub fn received() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// `Err(Interrupted)` once a signal has arrived: for loops to call between their steps.
pub fn check(what: &str) -> Result<(), DemparError> {
    match received() {
        None => Ok(()),
        Some(sig) => Err(DemparError::Interrupted { signal: sig, what: what.to_string(), kept: None }),
    }
}

/// Makes the child `cmd` starts get `sig` when this process dies, however it dies (`kill -KILL`
/// included, which no handler sees), so that no YADE or matrix job outlives dempar. Linux's
/// PR_SET_PDEATHSIG, set in the child before it runs the program; if this process is already
/// gone by then, the child signals itself.
pub fn die_with_parent(cmd: &mut std::process::Command, sig: i32) {
    use std::os::unix::process::CommandExt;
    // SAFETY: prctl, getppid and raise are async-signal-safe, which is all a pre_exec closure
    // may call between fork and exec.
    let parent = std::process::id() as libc::pid_t;
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, sig as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::getppid() != parent {
                libc::raise(sig);
            }
            Ok(())
        });
    }
}
