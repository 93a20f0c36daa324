//! The console's commands: the browser (`amrlab [DIR]`), the run view (`amrlab tui EXP`),
//! the replay (`amrlab replay DIR`), each in the terminal or played from a script
//! off-screen with its last screen written out (text, or SVG for a `.svg` file).

use super::app::{App, Options};
use super::catalog::Catalog;
use super::replay::ReplayView;
use super::script::{self, ScriptStep};
use super::term::run_terminal;
use super::{Input, InputSource, TuiError, driver, run_loop, scripted_options, view};
use amrlab_engine::experiment::spec::{self, Experiment};
use amrlab_engine::text::printable_lines;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use std::path::{Path, PathBuf};

/// The steps of a script, then `End`.
pub struct ScriptInput {
    steps: std::vec::IntoIter<ScriptStep>,
}

impl ScriptInput {
    pub fn new(steps: Vec<ScriptStep>) -> Self {
        ScriptInput {
            steps: steps.into_iter(),
        }
    }
}

impl InputSource for ScriptInput {
    fn next(&mut self) -> Result<Input, TuiError> {
        Ok(match self.steps.next() {
            Some(ScriptStep::Key(k)) => Input::Key(k),
            Some(ScriptStep::Wait(n)) => Input::Ticks(n),
            None => Input::End,
        })
    }
}

fn bad(message: String) -> TuiError {
    TuiError::BadInput(printable_lines(&message))
}

fn load(path: &Path) -> Result<Experiment, TuiError> {
    spec::load(path).map_err(|e| bad(e.to_string()))
}

/// `amrlab` with no arguments: the browser over `dir` (its subfolders and `*.toml`).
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

/// A script file, or none.
fn read_script(script: Option<&Path>) -> Result<script::Script, TuiError> {
    let Some(p) = script else {
        return Ok(script::Script::default());
    };
    let text = amrlab_engine::files::read_text(p, amrlab_engine::files::MAX_TEXT_BYTES)
        .map_err(|e| bad(format!("cannot read {}: {e}", p.display())))?;
    script::parse(&text).map_err(|e| bad(format!("{}: {e}", p.display())))
}

/// The last screen to `out` (an SVG picture for a `.svg` file, else text), or stdout.
fn dump(buf: &Buffer, out: Option<&Path>) -> Result<(), TuiError> {
    let Some(out) = out else {
        print!("{}", view::buffer_text(buf));
        return Ok(());
    };
    let bytes = if out.extension().is_some_and(|x| x == "svg") {
        super::screenshot::svg(buf)
    } else {
        view::buffer_text(buf)
    };
    amrlab_engine::experiment::report::write_atomic(out, bytes.as_bytes())
        .map_err(|e| TuiError::Failed(format!("cannot write {}: {e}", out.display())))
}

/// What `amrlab tui` opens, and how.
#[derive(Debug, Clone, Default)]
pub struct TuiRequest {
    pub experiment: PathBuf,
    pub script: Option<PathBuf>,
    pub screen_dump: Option<PathBuf>,
    /// The serial port the `b` key switches to.
    pub port: Option<PathBuf>,
    /// Drive that link in lockstep with an emulator.
    pub lockstep: bool,
    /// Record the planners' traces for the map ([`Options::plan_trace`]).
    pub plan_trace: bool,
}

/// `amrlab tui EXP.toml [--script FILE] [--screen-dump OUT] [--port PATH] [--lockstep]
/// [--plan-trace]`.
pub fn tui_command(req: &TuiRequest) -> Result<(), TuiError> {
    let (experiment, script, screen_dump) = (
        req.experiment.as_path(),
        req.script.as_deref(),
        req.screen_dump.as_deref(),
    );
    let with = |base: Options| Options {
        port: req.port.clone(),
        lockstep: req.lockstep,
        plan_trace: req.plan_trace,
        ..base
    };
    if script.is_none() && screen_dump.is_none() {
        return run_terminal(App::run_view(load(experiment)?, with(Options::default())));
    }
    let script = read_script(script)?;
    let opts = with(scripted_options());
    let mut exp = load(experiment)?;
    if let Some(r) = script.runs {
        exp.runs = r;
    }
    if let Some(s) = script.seed {
        exp.seed = s;
    }
    let mut app = App::run_view(exp, opts);
    let screen = play_buffer(&mut app, &script);
    app.quit();
    if let Some(message) = driver::take_runner_panic() {
        return Err(TuiError::Failed(format!(
            "the runner stopped on an internal error: {message}"
        )));
    }
    dump(&screen?, screen_dump)
}

/// What `amrlab replay` opens.
#[derive(Debug, Clone, Default)]
pub struct ReplayRequest {
    /// An out folder (or its `seed-S/` or `pooled/`).
    pub dir: PathBuf,
    /// The planner shown; else the first recorded.
    pub planner: Option<String>,
    /// Its run, from 1.
    pub run: Option<u32>,
    pub seed: Option<u64>,
    /// The planner whose run of the same world is shown beside it.
    pub compare: Option<String>,
    /// The tick shown first.
    pub tick: Option<usize>,
    pub script: Option<PathBuf>,
    pub screen_dump: Option<PathBuf>,
}

/// The replay `req` asks for.
pub fn replay_view(req: &ReplayRequest, opts: &Options) -> Result<ReplayView, TuiError> {
    let mut v = ReplayView::open(&req.dir, opts).map_err(bad)?;
    if let Some(s) = req.seed {
        v.set_seed(s).map_err(bad)?;
    }
    let planner = match &req.planner {
        Some(name) => v.planner_index(name).map_err(bad)?,
        None => v.current().map_or(0, |r| r.planner),
    };
    if req.planner.is_some() || req.run.is_some() {
        v.select(planner, req.run.unwrap_or(1)).map_err(bad)?;
    }
    if let Some(name) = &req.compare {
        let c = v.planner_index(name).map_err(bad)?;
        if c == planner {
            return Err(bad(format!(
                "--compare {name}: the run shown is {name}'s; compare with another planner"
            )));
        }
        v.set_compare(Some(c));
    }
    if let Some(k) = req.tick {
        v.seek(k);
    }
    Ok(v)
}

/// `amrlab replay DIR [--planner NAME] [--run K] [--seed S] [--compare NAME] [--tick K]
/// [--script FILE] [--screen-dump OUT]`.
pub fn replay_command(req: &ReplayRequest) -> Result<(), TuiError> {
    if req.script.is_none() && req.screen_dump.is_none() {
        let opts = Options::default();
        return run_terminal(App::replay(replay_view(req, &opts)?, opts));
    }
    let script = read_script(req.script.as_deref())?;
    if script.runs.is_some() {
        return Err(bad(
            "a replay plays what was recorded: its script cannot set `runs`".into(),
        ));
    }
    let req = ReplayRequest {
        seed: script.seed.or(req.seed),
        ..req.clone()
    };
    let opts = scripted_options();
    let mut app = App::replay(replay_view(&req, &opts)?, opts);
    let screen = play_buffer(&mut app, &script)?;
    dump(&screen, req.screen_dump.as_deref())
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
    play_buffer(app, script).map(|b| view::buffer_text(&b))
}

/// [`play_app`], the final screen as the buffer (its colours too).
pub fn play_buffer(app: &mut App, script: &script::Script) -> Result<Buffer, TuiError> {
    let (w, h) = script.size;
    let mut terminal = Terminal::new(TestBackend::new(w, h))
        .map_err(|e| TuiError::Failed(format!("cannot make the screen: {e}")))?;
    run_loop(
        &mut terminal,
        app,
        &mut ScriptInput::new(script.steps.clone()),
    )?;
    Ok(terminal.backend().buffer().clone())
}
