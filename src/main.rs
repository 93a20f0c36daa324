//! The `amrlab` command: parse, dispatch, and map errors to exit codes
//! (2 bad input, 1 a failed run).

use amrlab::experiment::backend::BackendKind;
use amrlab::experiment::execute::TickRecord;
use amrlab::experiment::report::{self, write_atomic};
use amrlab::experiment::runner::{self, Observer, RunEvent, RunOptions};
use amrlab::experiment::scen::{ScenPlanner, run_scenario};
use amrlab::experiment::spec;
use amrlab::grid::{Cell, read_map};
use clap::{Parser, Subcommand, ValueEnum};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "amrlab",
    version,
    about = "Q-learning path-planning experiments for mobile robots (QL, DMMTQL, DOQL, A*)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment headless and print the paper's tables.
    Run {
        /// The experiment definition (TOML).
        experiment: PathBuf,
        /// Runs per planner (overrides the file's `runs`).
        #[arg(long)]
        runs: Option<u32>,
        /// Experiment seed (overrides the file's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// What to print on stdout.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
        /// Also write results.csv and results.json into this folder.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Write every execution tick (time, poses, motor commands, sensor errors, mode)
        /// of every run to this CSV file.
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Execute on the micro:bit relay at this serial port (overrides `[robot]`).
        #[arg(long)]
        port: Option<PathBuf>,
    },
    /// Run a planner on every problem of a Moving AI scenario (.scen) and compare with the
    /// stored optimal lengths.
    Scen {
        scen: PathBuf,
        #[arg(long, value_enum, default_value_t = ScenPlanner::Astar)]
        planner: ScenPlanner,
        /// Only the first N problems.
        #[arg(long)]
        limit: Option<usize>,
        /// Seed of the learners' generators (problem k uses stream k).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_enum, default_value_t = ScenFormat::Table)]
        format: ScenFormat,
    },
    /// List serial ports and mark the micro:bits (USB 0D28:0204).
    Ports,
    /// Emulate the micro:bit relay and the robots of an experiment behind a pseudo-terminal,
    /// so the micro:bit backend can be tried without hardware.
    Emulate {
        /// The experiment whose map and robots to simulate.
        experiment: PathBuf,
        /// Path of the symlink to create to the pseudo-terminal (give it as the port).
        #[arg(long)]
        link: PathBuf,
        /// Advance the world only when the host says (`[robot] lockstep = true`).
        #[arg(long)]
        lockstep: bool,
        /// Probability that a frame is lost, each direction.
        #[arg(long, default_value_t = 0.0)]
        drop: f64,
        /// Probability that a byte of a frame is changed, each direction.
        #[arg(long, default_value_t = 0.0)]
        corrupt: f64,
        /// Delay every reply by this many milliseconds.
        #[arg(long, default_value_t = 0)]
        delay_ms: u64,
        /// Go silent after this many frames from the host.
        #[arg(long)]
        disconnect_after_frames: Option<u64>,
        /// Go silent this many seconds after the start.
        #[arg(long)]
        disconnect_after_s: Option<f64>,
        /// On disconnect also close the pseudo-terminal (a USB unplug).
        #[arg(long)]
        hang_up: bool,
        /// Seed of the fault generator.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Radio group the emulated relay reports.
        #[arg(long, default_value_t = amrlab::link::DEFAULT_RADIO_GROUP)]
        radio_group: u8,
        /// Telemetry frames per second per robot (real-time mode).
        #[arg(long, default_value_t = 50.0)]
        telemetry_hz: f64,
    },
    /// Check an experiment file without running it.
    Check { experiment: PathBuf },
    /// Open the console's run view (or, with --script, play keys off-screen).
    Tui {
        /// The experiment definition (TOML).
        experiment: PathBuf,
        /// Play these keys (one per line; `wait N` lets N runner steps pass) off-screen.
        #[arg(long)]
        script: Option<PathBuf>,
        /// Write the final screen as text here (stdout when only --script is given).
        #[arg(long)]
        screen_dump: Option<PathBuf>,
        /// Serial port of the micro:bit relay that `b` switches to (else the first found).
        #[arg(long)]
        port: Option<PathBuf>,
    },
    /// Grid map tools.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
}

#[derive(Subcommand)]
enum MapCommand {
    /// Draw a .map file as text (`#` obstacle, `.` free, `S` start, `G` goal).
    Show {
        map: PathBuf,
        /// Start cell as X,Y.
        #[arg(long, value_parser = parse_cell)]
        start: Option<Cell>,
        /// Goal cell as X,Y.
        #[arg(long, value_parser = parse_cell)]
        goal: Option<Cell>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum ScenFormat {
    Table,
    Json,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Table,
    Csv,
    Json,
}

fn parse_cell(s: &str) -> Result<Cell, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y (like 3,4), found `{s}`"))?;
    let x = x
        .trim()
        .parse::<i32>()
        .map_err(|_| format!("X must be a whole number, found `{x}`"))?;
    let y = y
        .trim()
        .parse::<i32>()
        .map_err(|_| format!("Y must be a whole number, found `{y}`"))?;
    Ok(Cell::new(x, y))
}

/// A user-facing failure and its exit code.
struct Failure {
    code: u8,
    message: String,
}

fn bad_input(message: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: message.to_string(),
    }
}

fn failed(message: impl std::fmt::Display) -> Failure {
    Failure {
        code: 1,
        message: message.to_string(),
    }
}

fn tui_failure(e: amrlab::tui::TuiError) -> Failure {
    Failure {
        code: e.exit_code(),
        message: e.to_string(),
    }
}

/// A progress bar on stderr counting `unit`, or none when stderr is not a terminal (a
/// script's log should not fill with redraws).
fn progress_bar(len: u64, unit: &str, message: String) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(len);
        let template = format!(
            "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ~{{eta}} left"
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_message(message);
        b
    })
}

/// A progress bar on stderr, only when stderr is a terminal; collects the ticks for
/// `--trace`.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    ticks: Option<std::sync::Mutex<Vec<(usize, u32, TickRecord)>>>,
}

/// The `--trace` CSV: planner and run, then the tick's own columns.
fn trace_csv(exp: &spec::Experiment, ticks: &[(usize, u32, TickRecord)]) -> csv::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let robots = 1 + exp.obstacles.len();
    let mut header = vec!["planner".to_string(), "run".to_string()];
    header.extend(TickRecord::csv_header(robots));
    w.write_record(&header)?;
    for (p, r, t) in ticks {
        let mut row = vec![exp.planners[*p].name.clone(), r.to_string()];
        row.extend(t.csv_row());
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

impl Observer for Progress {
    fn on_event(&self, event: RunEvent) {
        if let (Some(ticks), RunEvent::Tick { planner, run, tick }) = (&self.ticks, &event) {
            if let Ok(mut v) = ticks.lock() {
                v.push((*planner, *run, tick.clone()));
            }
            return;
        }
        if let (Some(bar), RunEvent::RunFinished { .. }) = (&self.bar, event) {
            bar.inc(1);
        }
    }
}

struct RunArgs {
    path: PathBuf,
    runs: Option<u32>,
    seed: Option<u64>,
    format: Format,
    out: Option<PathBuf>,
    threads: Option<usize>,
    trace: Option<PathBuf>,
    port: Option<PathBuf>,
}

fn cmd_run(args: &RunArgs) -> Result<(), Failure> {
    let RunArgs {
        path,
        runs,
        seed,
        format,
        out,
        threads,
        trace,
        port,
    } = args;
    let (runs, seed, format, threads) = (*runs, *seed, *format, *threads);
    let mut exp = spec::load(path).map_err(bad_input)?;
    if let Some(r) = runs {
        if r == 0 {
            return Err(bad_input("--runs must be at least 1"));
        }
        exp.runs = r;
    }
    if let Some(s) = seed {
        exp.seed = s;
    }
    if let Some(p) = port {
        exp.robot.backend = BackendKind::Microbit;
        exp.robot.port = Some(p.clone());
    }
    let mut opts = RunOptions::default();
    if let Some(t) = threads {
        opts.threads = t.max(1);
    }
    if exp.robot.backend == BackendKind::Microbit {
        // One serial link, one robot world: executions must take turns.
        opts.threads = 1;
        amrlab::link::install_signal_stop();
    }
    if trace.is_some() {
        if exp.execution.is_none() {
            return Err(bad_input(format!(
                "--trace records execution ticks, but {} has no [execution] table",
                path.display()
            )));
        }
        opts.tick_events = true;
    }
    let total = exp.runs as u64 * exp.planners.len() as u64;
    let bar = progress_bar(total, "runs", exp.name.clone());
    let progress = Progress {
        bar,
        ticks: trace.as_ref().map(|_| std::sync::Mutex::new(Vec::new())),
    };
    let results = runner::run(&exp, &opts, &progress);
    if let Some(b) = &progress.bar {
        b.finish_and_clear();
    }
    if let (Some(file), Some(ticks)) = (trace, progress.ticks) {
        let mut ticks = ticks.into_inner().unwrap_or_else(|e| e.into_inner());
        // Runs finish in any order on many threads; the file is in (planner, run, tick) order.
        ticks.sort_by_key(|(p, r, t)| (*p, *r, t.tick));
        let bytes =
            trace_csv(&exp, &ticks).map_err(|e| failed(format!("cannot write the trace: {e}")))?;
        write_atomic(file, &bytes)
            .map_err(|e| failed(format!("cannot write {}: {e}", file.display())))?;
        eprintln!("wrote {} ({} ticks)", file.display(), ticks.len());
    }
    if let Some(dir) = out {
        let csv_path = dir.join("results.csv");
        let json_path = dir.join("results.json");
        write_atomic(&csv_path, report::csv::to_string(&results).as_bytes())
            .map_err(|e| failed(format!("cannot write {}: {e}", csv_path.display())))?;
        write_atomic(&json_path, report::json::to_string(&results).as_bytes())
            .map_err(|e| failed(format!("cannot write {}: {e}", json_path.display())))?;
        eprintln!("wrote {} and {}", csv_path.display(), json_path.display());
    }
    let text = match format {
        Format::Table => report::table::to_string(&results),
        Format::Csv => report::csv::to_string(&results),
        Format::Json => report::json::to_string(&results),
    };
    print!("{text}");
    // A robot link that failed is not a result but a run that could not be carried out.
    let link_failures: Vec<String> = results
        .records
        .iter()
        .filter_map(|r| {
            let why = r.execution.as_ref()?.failure.as_ref()?;
            (why.starts_with("backend:")
                || why.starts_with("cannot open")
                || why.starts_with("skipped:"))
            .then(|| format!("{} run {}: {why}", results.planners[r.planner].name, r.run))
        })
        .collect();
    if let Some(first) = link_failures.first() {
        return Err(failed(format!(
            "{} execution(s) failed on the robot link (results above are kept); first: {first}",
            link_failures.len()
        )));
    }
    Ok(())
}

fn cmd_scen(
    path: &Path,
    planner: ScenPlanner,
    limit: Option<usize>,
    seed: u64,
    format: ScenFormat,
) -> Result<(), Failure> {
    let bar = progress_bar(0, "problems", path.display().to_string());
    let report = run_scenario(path, planner, limit, seed, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })
    .map_err(bad_input)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match format {
        ScenFormat::Table => print!("{}", report.table()),
        ScenFormat::Json => println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| failed(e.to_string()))?
        ),
    }
    Ok(())
}

fn cmd_ports() -> Result<(), Failure> {
    let ports = amrlab::link::list_ports();
    if ports.is_empty() {
        println!(
            "no serial ports found (a micro:bit shows as USB 0D28:0204; try `amrlab emulate` without one)"
        );
    }
    for p in ports {
        println!("{p}");
    }
    Ok(())
}

fn cmd_emulate(path: &Path, opts: amrlab::link::EmulatorOptions) -> Result<(), Failure> {
    opts.validate().map_err(bad_input)?;
    let exp = spec::load(path).map_err(bad_input)?;
    let world = amrlab::experiment::backend::emulated_world(&exp);
    let stop = opts.stop.clone();
    install_stop_flag(stop);
    eprintln!(
        "emulating {} robot(s) of {} at {} ({}); Ctrl-C stops",
        1 + exp.obstacles.len(),
        exp.name,
        opts.link.display(),
        if opts.lockstep {
            "lockstep"
        } else {
            "real time"
        }
    );
    let report = amrlab::link::run_emulator(opts, Box::new(world)).map_err(failed)?;
    eprintln!("{report:?}");
    Ok(())
}

/// Ctrl-C (SIGINT) and SIGTERM set `stop`, so the emulator closes its pseudo-terminal and
/// removes its link before it exits.
fn install_stop_flag(stop: std::sync::Arc<std::sync::atomic::AtomicBool>) {
    static FLAG: std::sync::OnceLock<std::sync::Arc<std::sync::atomic::AtomicBool>> =
        std::sync::OnceLock::new();
    if FLAG.set(stop).is_err() {
        return;
    }
    extern "C" fn on_signal(_: libc::c_int) {
        if let Some(f) = FLAG.get() {
            f.store(true, std::sync::atomic::Ordering::SeqCst);
        }
    }
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

fn cmd_check(path: &Path) -> Result<(), Failure> {
    let exp = spec::load(path).map_err(bad_input)?;
    let names: Vec<&str> = exp.planners.iter().map(|p| p.name.as_str()).collect();
    println!(
        "{}: ok. {}x{} map {}, start {}, goal {}, A* optimum {:.4} cells; planners {} (reference {}); {} runs, seed {}",
        path.display(),
        exp.world.grid.width(),
        exp.world.grid.height(),
        exp.map_path.display(),
        exp.world.start,
        exp.world.goal,
        exp.optimal_length,
        names.join(", "),
        exp.planners[exp.reference].name,
        exp.runs,
        exp.seed
    );
    Ok(())
}

fn cmd_map_show(path: &Path, start: Option<Cell>, goal: Option<Cell>) -> Result<(), Failure> {
    let grid = read_map(path).map_err(|e| {
        bad_input(format!(
            "{}:{}:{}: {}",
            path.display(),
            e.line,
            e.column,
            e.message
        ))
    })?;
    for (label, c) in [("--start", start), ("--goal", goal)] {
        if let Some(c) = c {
            if !grid.in_bounds(c) {
                return Err(bad_input(format!(
                    "{label} {c} is off the {}x{} map",
                    grid.width(),
                    grid.height()
                )));
            }
            if grid.is_blocked(c) {
                return Err(bad_input(format!("{label} {c} is an obstacle")));
            }
        }
    }
    let mut out = String::with_capacity((grid.width() + 1) * grid.height());
    for y in 0..grid.height() as i32 {
        for x in 0..grid.width() as i32 {
            let c = Cell::new(x, y);
            out.push(if Some(c) == start {
                'S'
            } else if Some(c) == goal {
                'G'
            } else if grid.is_free(c) {
                '.'
            } else {
                '#'
            });
        }
        out.push('\n');
    }
    print!("{out}");
    println!(
        "{}x{}, {} free cells",
        grid.width(),
        grid.height(),
        grid.free_count()
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => amrlab::tui::browse(Path::new("experiments")).map_err(tui_failure),
        Some(Command::Run {
            experiment,
            runs,
            seed,
            format,
            out,
            threads,
            trace,
            port,
        }) => cmd_run(&RunArgs {
            path: experiment,
            runs,
            seed,
            format,
            out,
            threads,
            trace,
            port,
        }),
        Some(Command::Scen {
            scen,
            planner,
            limit,
            seed,
            format,
        }) => cmd_scen(&scen, planner, limit, seed, format),
        Some(Command::Ports) => cmd_ports(),
        Some(Command::Emulate {
            experiment,
            link,
            lockstep,
            drop,
            corrupt,
            delay_ms,
            disconnect_after_frames,
            disconnect_after_s,
            hang_up,
            seed,
            radio_group,
            telemetry_hz,
        }) => {
            let mut opts = amrlab::link::EmulatorOptions::new(link);
            opts.lockstep = lockstep;
            opts.telemetry_hz = telemetry_hz;
            opts.radio_group = radio_group;
            opts.faults = amrlab::link::Faults {
                drop_prob: drop,
                corrupt_prob: corrupt,
                delay: std::time::Duration::from_millis(delay_ms),
                disconnect_after_frames,
                disconnect_after: disconnect_after_s.map(std::time::Duration::from_secs_f64),
                hang_up,
                seed,
            };
            cmd_emulate(&experiment, opts)
        }
        Some(Command::Check { experiment }) => cmd_check(&experiment),
        Some(Command::Tui {
            experiment,
            script,
            screen_dump,
            port,
        }) => amrlab::tui::tui_command(
            &experiment,
            script.as_deref(),
            screen_dump.as_deref(),
            port.as_deref(),
        )
        .map_err(tui_failure),
        Some(Command::Map {
            command: MapCommand::Show { map, start, goal },
        }) => cmd_map_show(&map, start, goal),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
