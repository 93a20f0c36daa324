//! The `amrlab` command: parse, dispatch, and map errors to exit codes
//! (2 bad input, 1 a failed run).

use amrlab::experiment::report::{self, write_atomic};
use amrlab::experiment::runner::{self, Observer, RunEvent, RunOptions};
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

/// A progress bar on stderr, only when stderr is a terminal.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Observer for Progress {
    fn on_event(&self, event: RunEvent) {
        if let (Some(bar), RunEvent::RunFinished { .. }) = (&self.bar, event) {
            bar.inc(1);
        }
    }
}

fn cmd_run(
    path: &Path,
    runs: Option<u32>,
    seed: Option<u64>,
    format: Format,
    out: Option<&Path>,
    threads: Option<usize>,
) -> Result<(), Failure> {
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
    let mut opts = RunOptions::default();
    if let Some(t) = threads {
        opts.threads = t.max(1);
    }
    let total = exp.runs as u64 * exp.planners.len() as u64;
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(total);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, ~{eta} left",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_message(exp.name.clone());
        b
    });
    let progress = Progress { bar };
    let results = runner::run(&exp, &opts, &progress);
    if let Some(b) = &progress.bar {
        b.finish_and_clear();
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
    Ok(())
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
        }) => cmd_run(&experiment, runs, seed, format, out.as_deref(), threads),
        Some(Command::Check { experiment }) => cmd_check(&experiment),
        Some(Command::Tui {
            experiment,
            script,
            screen_dump,
        }) => amrlab::tui::tui_command(&experiment, script.as_deref(), screen_dump.as_deref())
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
