//! Ctrl-C, TERM and HUP during a headless run: the first one cancels the run (the runner
//! stops the robots, the finished runs are written and their tables printed, and the
//! exit code is 128 + the signal); a second one ends the process at once.

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The stop signals of a headless run, once installed.
pub struct StopSignals {
    which: Arc<AtomicUsize>,
}

impl StopSignals {
    /// Set `cancel` on SIGINT, SIGTERM and SIGHUP; exit with 128 + the signal on the
    /// second one.
    pub fn install(cancel: &Arc<AtomicBool>) -> std::io::Result<StopSignals> {
        let which = Arc::new(AtomicUsize::new(0));
        for sig in [SIGINT, SIGTERM, SIGHUP] {
            // Registered first, so it sees the flag as the previous signal left it. The
            // exit goes through the link's stop too: the robots are stopped, and nothing
            // else is sent, whichever signal ran first.
            let again = Arc::clone(cancel);
            // SAFETY: halt and exit are async-signal-safe; the load is an atomic.
            unsafe {
                signal_hook::low_level::register(sig, move || {
                    if again.load(Ordering::SeqCst) {
                        amrlab_engine::link::halt();
                        signal_hook::low_level::exit(128 + sig);
                    }
                })?;
            }
            signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize)?;
            signal_hook::flag::register(sig, Arc::clone(cancel))?;
        }
        // The micro:bit link's own handlers stop the robots; the run ends itself.
        amrlab_engine::link::keep_running_on_signals();
        Ok(StopSignals { which })
    }

    /// The signal that cancelled the run, if one did.
    pub fn received(&self) -> Option<i32> {
        match self.which.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// `SIGINT` for 2, and so on.
pub fn name(sig: i32) -> &'static str {
    match sig {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}
