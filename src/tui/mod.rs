//! The terminal console (issue 5): the experiment browser and the run view.
//!
//! Shape (trippy, ratatui demo2, gitui): [`app`] holds the state and one method per key;
//! [`model`] folds the runner's events into what the panels draw; [`driver`] runs the
//! runner on its own thread behind a pause/step/speed gate; [`view`] draws, one file per
//! panel. [`run_loop`] is generic over the ratatui backend and the input source, so the
//! real terminal, the scripted console (`--script`) and the snapshot tests take the same
//! path.

pub mod app;
pub mod catalog;
pub mod driver;
pub mod input;
pub mod model;
pub mod options;
pub mod overlay;
pub mod run_view;
pub mod save;
pub mod script;
pub mod term;
pub mod theme;
pub mod view;

use amrlab_engine::experiment::spec::{self, Experiment};
use app::{App, Options};
use catalog::Catalog;
use input::Key;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use std::path::Path;
use std::time::{Duration, Instant};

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
}

impl TuiError {
    pub fn exit_code(&self) -> u8 {
        match self {
            TuiError::BadInput(_) => 2,
            TuiError::Failed(_) => 1,
            TuiError::Signal(s) => (128 + s).clamp(0, 255) as u8,
        }
    }
}

/// What the loop reacts to next.
#[derive(Debug, Clone, Copy, PartialEq)]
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
        terminal
            .draw(|f| view::draw(f, app))
            .map_err(|e| TuiError::Failed(format!("cannot draw: {e}")))?;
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
                .map_err(|e| TuiError::Failed(format!("cannot draw: {e}")))?,
            Input::End => return Ok(()),
        }
    }
}

/// Keys from the terminal, and a frame every ~33 ms (30 fps); the stop signals end the
/// input, Ctrl-Z and TSTP suspend.
pub struct TerminalInput {
    last_frame: Instant,
    signals: Option<term::TermSignals>,
}

impl TerminalInput {
    pub const FRAME: Duration = Duration::from_millis(33);

    pub fn new() -> Self {
        TerminalInput {
            last_frame: Instant::now(),
            signals: None,
        }
    }
}

impl Default for TerminalInput {
    fn default() -> Self {
        Self::new()
    }
}

impl TerminalInput {
    /// With the signals the console answers to.
    pub fn with_signals(signals: term::TermSignals) -> Self {
        TerminalInput {
            signals: Some(signals),
            ..Self::new()
        }
    }

    fn suspend(&self) -> Result<Input, TuiError> {
        let Some(s) = &self.signals else {
            return Ok(Input::Redraw);
        };
        term::suspend(s).map_err(|e| TuiError::Failed(format!("cannot suspend: {e}")))?;
        Ok(Input::Repaint)
    }
}

impl InputSource for TerminalInput {
    fn next(&mut self) -> Result<Input, TuiError> {
        use crossterm::event::{self, Event, KeyCode, KeyModifiers};
        if let Some(s) = &self.signals {
            if s.stop().is_some() {
                return Ok(Input::End);
            }
            if s.take_suspend() {
                return self.suspend();
            }
            if s.take_resumed() {
                term::enter().map_err(|e| TuiError::Failed(format!("terminal: {e}")))?;
                return Ok(Input::Repaint);
            }
        }
        let due = self.last_frame + Self::FRAME;
        let wait = due.saturating_duration_since(Instant::now());
        let io = |e: std::io::Error| TuiError::Failed(format!("terminal input: {e}"));
        if event::poll(wait).map_err(io)? {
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

/// The steps of a script, then `End`.
pub struct ScriptInput {
    steps: std::vec::IntoIter<script::Step>,
}

impl ScriptInput {
    pub fn new(steps: Vec<script::Step>) -> Self {
        ScriptInput {
            steps: steps.into_iter(),
        }
    }
}

impl InputSource for ScriptInput {
    fn next(&mut self) -> Result<Input, TuiError> {
        Ok(match self.steps.next() {
            Some(script::Step::Key(k)) => Input::Key(k),
            Some(script::Step::Wait(n)) => Input::Ticks(n),
            None => Input::End,
        })
    }
}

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

fn load(path: &Path) -> Result<Experiment, TuiError> {
    spec::load(path).map_err(|e| TuiError::BadInput(e.to_string()))
}

/// Run `app` in the real terminal; the terminal is restored on quit, on error and (by
/// ratatui's hook) on a panic of the console. A panic on the runner thread leaves the
/// console up (the run just ends) and is reported once the terminal is restored. Ctrl-C
/// arrives as a key in raw mode and quits.
pub fn run_terminal(mut app: App) -> Result<(), TuiError> {
    use std::io::IsTerminal;
    if !std::io::stdout().is_terminal() {
        return Err(TuiError::BadInput(
            "the console needs a terminal; for scripts use `amrlab tui EXP.toml --script FILE --screen-dump OUT.txt`"
                .into(),
        ));
    }
    let signals = term::TermSignals::install()
        .map_err(|e| TuiError::Failed(format!("cannot handle signals: {e}")))?;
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
        &mut TerminalInput::with_signals(signals.clone()),
    );
    app.quit();
    ratatui::restore();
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

/// `amrlab` with no arguments: the browser over `dir/*.toml`.
pub fn browse(dir: &Path) -> Result<(), TuiError> {
    run_terminal(App::browser(Catalog::scan(dir), Options::default()))
}

/// `amrlab PATH`: an experiment file opens in the run view (`esc` goes to the browser of
/// its folder); anything else is browsed as a folder.
pub fn open(path: &Path) -> Result<(), TuiError> {
    if path.is_file() {
        run_terminal(App::run_view(load(path)?, Options::default()))
    } else {
        browse(path)
    }
}

/// `amrlab tui EXP.toml [--script FILE] [--screen-dump OUT.txt] [--port PATH]
/// [--lockstep]`; `port` is the serial port the `b` key switches to, driven in lockstep
/// with an emulator when `lockstep`.
pub fn tui_command(
    experiment: &Path,
    script: Option<&Path>,
    screen_dump: Option<&Path>,
    port: Option<&Path>,
    lockstep: bool,
) -> Result<(), TuiError> {
    if script.is_none() && screen_dump.is_none() {
        let opts = Options {
            port: port.map(Path::to_path_buf),
            lockstep,
            ..Options::default()
        };
        return run_terminal(App::run_view(load(experiment)?, opts));
    }
    let script = match script {
        Some(p) => {
            let text = amrlab_engine::files::read_text(p, amrlab_engine::files::MAX_TEXT_BYTES)
                .map_err(|e| TuiError::BadInput(format!("cannot read {}: {e}", p.display())))?;
            script::parse(&text).map_err(|e| TuiError::BadInput(format!("{}: {e}", p.display())))?
        }
        None => script::Script::default(),
    };
    let opts = Options {
        port: port.map(Path::to_path_buf),
        lockstep,
        ..scripted_options()
    };
    let screen = play_with(load(experiment)?, &script, opts)?;
    match screen_dump {
        Some(out) => amrlab_engine::experiment::report::write_atomic(out, screen.as_bytes())
            .map_err(|e| TuiError::Failed(format!("cannot write {}: {e}", out.display()))),
        None => {
            print!("{screen}");
            Ok(())
        }
    }
}

/// Play a script against an off-screen backend and return the final screen as text.
pub fn play(exp: Experiment, script: &script::Script) -> Result<String, TuiError> {
    play_with(exp, script, scripted_options())
}

/// [`play`] with other options (a `--port`).
pub fn play_with(
    mut exp: Experiment,
    script: &script::Script,
    opts: Options,
) -> Result<String, TuiError> {
    if let Some(r) = script.runs {
        exp.runs = r;
    }
    if let Some(s) = script.seed {
        exp.seed = s;
    }
    let mut app = App::run_view(exp, opts);
    let screen = play_app(&mut app, script);
    app.quit();
    if let Some(message) = driver::take_runner_panic() {
        return Err(TuiError::Failed(format!(
            "the runner stopped on an internal error: {message}"
        )));
    }
    screen
}

/// Play a script against `app` (already built) and return the final screen. The app
/// lives on (tests play several scripts against one app); `App::quit` ends it.
pub fn play_app(app: &mut App, script: &script::Script) -> Result<String, TuiError> {
    let (w, h) = script.size;
    let mut terminal = Terminal::new(TestBackend::new(w, h))
        .map_err(|e| TuiError::Failed(format!("cannot make the screen: {e}")))?;
    run_loop(
        &mut terminal,
        app,
        &mut ScriptInput::new(script.steps.clone()),
    )?;
    Ok(view::buffer_text(terminal.backend().buffer()))
}
