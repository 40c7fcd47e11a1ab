//! Ctrl-C for long commands (`climb run`, `climb render`): the first SIGINT sets a
//! [`CancelFlag`] the pipeline and the simulator check (at every trace sample, rendered frame
//! and video frame), so the command stops, removes its staging folder and exits 130 with a
//! message; a second SIGINT exits 130 at once (a staging folder it leaves is removed by the
//! next run). Written on `libc::sigaction` (already a dependency) rather than a crate: the
//! handler only stores to an atomic and writes a constant message, both async-signal-safe.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use climb_sim::CancelFlag;

/// The exit status of a command stopped by SIGINT (128 + 2, as shells report it).
pub const EXIT_INTERRUPTED: u8 = 130;

/// The flag the handler sets (created before the handler is installed, never replaced).
static FLAG: OnceLock<CancelFlag> = OnceLock::new();

const FIRST: &[u8] = b"\nclimb: interrupted, stopping (Ctrl-C again to quit at once)\n";
const SECOND: &[u8] = b"\nclimb: interrupted again, quitting\n";

extern "C" fn on_sigint(_: libc::c_int) {
    let Some(flag) = FLAG.get() else {
        // SAFETY: _exit is async-signal-safe.
        unsafe { libc::_exit(EXIT_INTERRUPTED as libc::c_int) };
    };
    if flag.swap(true, Ordering::SeqCst) {
        // SAFETY: write and _exit are async-signal-safe; the buffer is a static.
        unsafe {
            libc::write(2, SECOND.as_ptr().cast(), SECOND.len());
            libc::_exit(EXIT_INTERRUPTED as libc::c_int);
        }
    }
    // SAFETY: as above; signal(2) is async-signal-safe. The Ctrl-C of a terminal also reaches
    // ffmpeg (same process group): writing to it after it ended must be an error the video
    // handles (EPIPE), not SIGPIPE ending this process before it cleans up.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
        libc::write(2, FIRST.as_ptr().cast(), FIRST.len());
    }
}

/// Install the SIGINT handler (once) and return its flag. Commands that do not call this keep
/// the default SIGINT (the process ends at once).
pub fn install() -> CancelFlag {
    let flag = FLAG
        .get_or_init(|| Arc::new(AtomicBool::new(false)))
        .clone();
    // SAFETY: a zeroed sigaction is valid; the handler is an extern "C" fn that only touches
    // an atomic and async-signal-safe calls. SA_RESTART keeps blocking reads and writes going.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_sigint as extern "C" fn(libc::c_int) as libc::sighandler_t;
        action.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(libc::SIGINT, &action, std::ptr::null_mut());
    }
    flag
}

/// Whether `e` is (caused by) an interrupt.
pub fn is_interrupt(e: &anyhow::Error) -> bool {
    let interrupted =
        |s: &climb_sim::SimError| matches!(s, climb_sim::SimError::Interrupted { .. });
    e.chain().any(|c| {
        c.downcast_ref::<climb_sim::SimError>()
            .is_some_and(interrupted)
            || matches!(
                c.downcast_ref::<climb_pipeline::PipelineError>(),
                Some(climb_pipeline::PipelineError::Sim(s)) if interrupted(s)
            )
    })
}
