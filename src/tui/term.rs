//! The real terminal and the signals that concern it: TERM, INT and HUP end the console
//! the way `q` does (the terminal restored, the robots stopped), and Ctrl-Z or a TSTP
//! suspends it with the terminal restored for the shell, set up again on `fg`.

use signal_hook::consts::{SIGCONT, SIGHUP, SIGINT, SIGTERM, SIGTSTP};
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Signal flags, set by the handlers and read by the input loop each frame.
#[derive(Debug, Clone, Default)]
pub struct TermSignals {
    stop: Arc<AtomicUsize>,
    suspend: Arc<AtomicBool>,
    resumed: Arc<AtomicBool>,
}

impl TermSignals {
    pub fn install() -> std::io::Result<TermSignals> {
        let s = TermSignals::default();
        for sig in [SIGINT, SIGTERM, SIGHUP] {
            signal_hook::flag::register_usize(sig, Arc::clone(&s.stop), sig as usize)?;
        }
        // Handled, TSTP no longer stops the process by itself: the loop suspends it once
        // the terminal is restored.
        signal_hook::flag::register(SIGTSTP, Arc::clone(&s.suspend))?;
        // After a SIGSTOP the console cannot catch, a shell may have reset the terminal.
        signal_hook::flag::register(SIGCONT, Arc::clone(&s.resumed))?;
        // The micro:bit link's handlers stop the robots; the console ends itself, after
        // restoring the terminal.
        amrlab_engine::link::keep_running_on_signals();
        Ok(s)
    }

    /// The stop signal received, if any.
    pub fn stop(&self) -> Option<i32> {
        match self.stop.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }

    pub fn take_suspend(&self) -> bool {
        self.suspend.swap(false, Ordering::SeqCst)
    }

    pub fn take_resumed(&self) -> bool {
        self.resumed.swap(false, Ordering::SeqCst)
    }
}

/// Raw mode and the alternate screen, as `ratatui::try_init` sets them up.
pub fn enter() -> std::io::Result<()> {
    crossterm::terminal::enable_raw_mode()?;
    crossterm::execute!(std::io::stdout(), crossterm::terminal::EnterAlternateScreen)
}

/// Restore the terminal, stop this process as the shell's Ctrl-Z would, and set the
/// terminal up again once continued (`fg`).
pub fn suspend(signals: &TermSignals) -> std::io::Result<()> {
    ratatui::restore();
    let _ = std::io::stdout().flush();
    signal_hook::low_level::raise(signal_hook::consts::SIGSTOP)?;
    // Continued: the SIGCONT that woke us needs no second set-up.
    signals.take_resumed();
    enter()
}
