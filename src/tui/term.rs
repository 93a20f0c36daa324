//! The real terminal and the signals that concern it: TERM, INT and HUP end the console
//! the way `q` does (the terminal restored, the robots stopped), and so does a terminal
//! that is gone (hung up, closed, at the end of its input: [`super::tty`]); Ctrl-Z or a
//! TSTP suspends it with the terminal restored for the shell, set up again on `fg`.

use super::app::App;
use super::tty::{Tty, TtyState};
use super::{Input, InputSource, TuiError, driver, input, run_loop};
use signal_hook::consts::{SIGCONT, SIGHUP, SIGINT, SIGTERM, SIGTSTP};
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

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
    ratatui::try_restore()?;
    let _ = std::io::stdout().flush();
    signal_hook::low_level::raise(signal_hook::consts::SIGSTOP)?;
    // Continued: the SIGCONT that woke us needs no second set-up.
    signals.take_resumed();
    enter()
}

/// Keys from the terminal, and a frame every ~33 ms (30 fps); the stop signals and a
/// lost terminal end the input, Ctrl-Z and TSTP suspend.
pub struct TerminalInput {
    last_frame: Instant,
    signals: TermSignals,
    tty: Tty,
}

impl TerminalInput {
    pub const FRAME: Duration = Duration::from_millis(33);

    pub fn new(signals: TermSignals, tty: Tty) -> Self {
        TerminalInput {
            last_frame: Instant::now(),
            signals,
            tty,
        }
    }

    fn suspend(&self) -> Result<Input, TuiError> {
        suspend(&self.signals).map_err(|e| TuiError::Failed(format!("cannot suspend: {e}")))?;
        Ok(Input::Repaint)
    }
}

impl InputSource for TerminalInput {
    fn next(&mut self) -> Result<Input, TuiError> {
        use crossterm::event::{self, Event, KeyCode, KeyModifiers};
        let s = &self.signals;
        if s.stop().is_some() {
            return Ok(Input::End);
        }
        if s.take_suspend() {
            return self.suspend();
        }
        if s.take_resumed() {
            enter().map_err(|e| TuiError::Failed(format!("terminal: {e}")))?;
            return Ok(Input::Repaint);
        }
        let due = self.last_frame + Self::FRAME;
        let wait = due.saturating_duration_since(Instant::now());
        let io = |e: std::io::Error| TuiError::Failed(format!("terminal input: {e}"));
        // crossterm reads only what is there: on a terminal that is gone its reader spins.
        let ready = match self.tty.wait(wait) {
            TtyState::Lost(why) => return Ok(Input::Lost(why)),
            TtyState::Ready => true,
            TtyState::Idle => false,
        };
        if ready && event::poll(Duration::ZERO).map_err(io)? {
            return match event::read().map_err(io)? {
                Event::Key(k)
                    if k.code == KeyCode::Char('z')
                        && k.modifiers.contains(KeyModifiers::CONTROL) =>
                {
                    self.suspend()
                }
                Event::Key(k) => Ok(input::from_crossterm(k).map_or(Input::Redraw, Input::Key)),
                _ => Ok(Input::Redraw),
            };
        }
        let now = Instant::now();
        let dt = now - self.last_frame;
        self.last_frame = now;
        Ok(Input::Frame(dt))
    }
}

/// Run `app` in the real terminal; the terminal is restored on quit, on error and (by
/// ratatui's hook) on a panic of the console. A panic on the runner thread leaves the
/// console up (the run just ends) and is reported once the terminal is restored. Ctrl-C
/// arrives as a key in raw mode and quits. A lost terminal or a stop signal ends it after
/// the experiment and the robots are stopped; if the console has not ended half a second
/// later, the watchdog stops the robots and ends the process.
pub fn run_terminal(mut app: App) -> Result<(), TuiError> {
    use std::io::IsTerminal;
    if !std::io::stdout().is_terminal() {
        return Err(TuiError::BadInput(
            "the console needs a terminal; for scripts use `amrlab tui EXP.toml --script FILE --screen-dump OUT.txt`"
                .into(),
        ));
    }
    let tty = Tty::open().map_err(|e| {
        TuiError::BadInput(format!(
            "the console needs a terminal to read keys from: {e}"
        ))
    })?;
    let signals = TermSignals::install()
        .map_err(|e| TuiError::Failed(format!("cannot handle signals: {e}")))?;
    let running = Arc::new(AtomicBool::new(true));
    let watched = signals.clone();
    tty.watchdog(Arc::clone(&running), move || watched.stop());
    let mut terminal = ratatui::try_init()
        .map_err(|e| TuiError::Failed(format!("cannot set up the terminal: {e}")))?;
    let restore_and_report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().name() == Some(driver::RUNNER_THREAD) {
            driver::note_runner_panic(info.to_string());
        } else {
            restore_and_report(info);
        }
    }));
    let result = run_loop(
        &mut terminal,
        &mut app,
        &mut TerminalInput::new(signals.clone(), tty),
    );
    app.quit();
    // Not `ratatui::restore`, nor the terminal's drop: on a terminal that is gone both
    // report the failure on stderr, which panics (and there is nothing to restore).
    if matches!(result, Err(TuiError::Lost(_))) {
        std::mem::forget(terminal);
    } else {
        drop(terminal);
    }
    let _ = ratatui::try_restore();
    running.store(false, Ordering::SeqCst);
    let _ = std::panic::take_hook();
    if let Some(sig) = signals.stop() {
        return Err(TuiError::Signal(sig));
    }
    match driver::take_runner_panic() {
        Some(message) => Err(TuiError::Failed(format!(
            "the runner stopped on an internal error: {message}"
        ))),
        None => result,
    }
}
