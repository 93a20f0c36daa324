//! The terminal console: the experiment browser, the run view and the replay.
//!
//! Shape (trippy, ratatui demo2, gitui): [`app`] holds the screen shown and the keys
//! every screen shares; a screen is a state and its panels ([`component`]), each panel
//! a file of [`view`] that draws itself, answers its own keys and lists them for the
//! help. [`model`] folds the runner's events into what the run view's panels draw;
//! [`driver`] runs the runner on its own thread behind a pause/step/skip/speed gate;
//! [`replay`] is a recorded out folder. [`run_loop`] is generic over the ratatui backend
//! and the input source, so the real terminal, the scripted console (`--script`) and the
//! snapshot tests take the same path.

pub mod app;
pub mod catalog;
mod commands;
pub mod component;
pub mod driver;
pub mod input;
pub mod model;
pub mod options;
pub mod overlay;
pub mod replay;
pub mod run_view;
pub mod save;
pub mod screenshot;
pub mod script;
pub mod term;
pub mod theme;
mod tty;
pub mod view;

pub use commands::{
    ReplayRequest, ScriptInput, TuiRequest, browse, open, play, play_app, play_buffer, play_with,
    replay_command, replay_view, tui_command,
};
pub use term::{TerminalInput, run_terminal};

use app::{App, Options};
use input::Key;
use ratatui::Terminal;
use std::time::Duration;

/// Options of the scripted console and the snapshot tests: lock-step runner, frozen
/// clock, no micro:bit (a screen must not depend on the machine).
pub fn scripted_options() -> Options {
    Options {
        sync: true,
        frozen_clock: true,
        find_ports: Vec::new,
        ..Options::default()
    }
}

/// A console failure, with the exit code the CLI uses (2 bad input, 1 failure).
#[derive(Debug, thiserror::Error)]
pub enum TuiError {
    #[error("{0}")]
    BadInput(String),
    #[error("{0}")]
    Failed(String),
    /// Ended by a signal (the terminal restored first); exit code 128 + the signal.
    #[error("the console was stopped by signal {0}")]
    Signal(i32),
    /// The terminal went away; the experiment and the robots were stopped.
    #[error("{0}: the console stopped its experiment and the robots, and ended")]
    Lost(String),
}

impl TuiError {
    pub fn exit_code(&self) -> u8 {
        match self {
            TuiError::BadInput(_) => 2,
            TuiError::Failed(_) | TuiError::Lost(_) => 1,
            TuiError::Signal(s) => (128 + s).clamp(0, 255) as u8,
        }
    }
}

/// What the loop reacts to next.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    Key(Key),
    /// Scripted time: this many runner steps pass (unless paused).
    Ticks(u64),
    /// Real time: a frame's worth has passed.
    Frame(Duration),
    /// Nothing happened (a resize, an ignored event): just redraw.
    Redraw,
    /// The screen was lost (the console was suspended): draw all of it again.
    Repaint,
    /// No more input.
    End,
    /// The terminal is gone (hung up, closed, its input ended): why.
    Lost(String),
}

/// Where input comes from: the terminal, a script, a test.
pub trait InputSource {
    fn next(&mut self) -> Result<Input, TuiError>;
}

/// The console loop: fold events, draw, react to one input; until quit or the end of
/// input. Never waits for the runner (only a scripted `App` does, inside its methods).
pub fn run_loop<B>(
    terminal: &mut Terminal<B>,
    app: &mut App,
    input: &mut dyn InputSource,
) -> Result<(), TuiError>
where
    B: ratatui::backend::Backend,
    B::Error: std::fmt::Display,
{
    loop {
        app.pump();
        // A screen that cannot be written is a terminal that is gone.
        terminal
            .draw(|f| app.draw(f))
            .map_err(|e| TuiError::Lost(format!("cannot draw on the terminal: {e}")))?;
        if app.quit {
            return Ok(());
        }
        match input.next()? {
            Input::Key(k) => app.on_key(k),
            Input::Ticks(n) => app.on_ticks(n),
            Input::Frame(dt) => app.on_frame(dt),
            Input::Redraw => {}
            Input::Repaint => terminal
                .clear()
                .map_err(|e| TuiError::Lost(format!("cannot draw on the terminal: {e}")))?,
            Input::End => return Ok(()),
            Input::Lost(why) => return Err(TuiError::Lost(why)),
        }
    }
}
