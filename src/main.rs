//! The `amrlab` command: parse, dispatch, and map errors to exit codes
//! (2 bad input, 1 a failed run).

mod cli;

use amrlab_engine::grid::Cell;
use amrlab_engine::ranges::excerpt;
use clap::{CommandFactory, Parser, Subcommand};
use cli::calibrate::{CalibrateArgs, cmd_calibrate};
use cli::firmware::cmd_firmware;
use cli::link::{CarsArgs, EmulateArgs, cmd_cars, cmd_emulate, cmd_ports};
use cli::map::cmd_map_show;
use cli::map_image::{FromImageArgs, cmd_map_from_image};
use cli::merge::{MergeArgs, cmd_merge};
use cli::new::cmd_new;
use cli::plot::{PlotArgs, cmd_plot};
use cli::replay::{ReplayArgs, cmd_replay};
use cli::rig::{RigCommand, cmd_rig};
use cli::run::{RunArgs, cmd_check, cmd_run};
use cli::scen::{ScenArgs, cmd_scen};
use cli::track::{TrackArgs, cmd_track};
use cli::tui_failure;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "amrlab",
    version,
    about = "Q-learning path-planning experiments for mobile robots (QL, DMMTQL, DOQL, A*)"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// With no command: a folder to browse (default `experiments`), or an experiment file
    /// to open in the console.
    #[arg(value_name = "DIR|FILE.toml")]
    path: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment headless and print the paper's tables.
    Run(RunArgs),
    /// Combine the out folders of `run --shard I/N` into the results of the whole sweep.
    Merge(MergeArgs),
    /// Run a planner on the problems of a Moving AI scenario (.scen) and compare with the
    /// stored optimal lengths (and with A*'s time on the same problems).
    Scen(ScenArgs),
    /// List serial ports and mark the micro:bits (USB 0D28:0204).
    Ports,
    /// List the cars a relay hears: id, micro:bit serial number (for `[robot] cars`),
    /// firmware version, and ids claimed twice.
    Cars(CarsArgs),
    /// Write the micro:bit firmware (relay.hex, robot.hex) to DIR, to drag onto the boards.
    Firmware {
        /// The folder to write relay.hex and robot.hex into (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Emulate the micro:bit relay and the robots of an experiment behind a pseudo-terminal,
    /// so the micro:bit backend can be tried without hardware.
    Emulate(EmulateArgs),
    /// Check an experiment file without running it.
    Check {
        /// The experiment definition (TOML).
        experiment: PathBuf,
    },
    /// Write a commented experiment template NAME.toml (and NAME.map without --map) that
    /// passes `check`.
    New {
        /// The experiment's name; the file is NAME.toml in the current folder.
        name: String,
        /// Use this Moving AI .map (start and goal are picked on it).
        #[arg(long, value_name = "FILE")]
        map: Option<PathBuf>,
    },
    /// Print a shell completion script (e.g. `amrlab completions bash >
    /// ~/.local/share/bash-completion/completions/amrlab`).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff), or write one page per command into a folder.
    Man {
        /// Write amrlab.1 and amrlab-COMMAND.1 here instead of printing amrlab.1.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Open the console's run view (or, with --script, play keys off-screen).
    Tui {
        /// The experiment definition (TOML).
        experiment: PathBuf,
        /// Play these keys (one per line; `wait N` lets N runner steps pass) off-screen.
        #[arg(long)]
        script: Option<PathBuf>,
        /// Write the final screen here: an SVG picture for a .svg file, else text (stdout
        /// when only --script is given).
        #[arg(long)]
        screen_dump: Option<PathBuf>,
        /// Serial port of the micro:bit relay that `b` switches to (else the first found).
        #[arg(long)]
        port: Option<PathBuf>,
        /// Drive that link in lockstep with `amrlab emulate --lockstep`.
        #[arg(long)]
        lockstep: bool,
        /// Record the planners' traces to show on the map (DOQL's strongest distortion,
        /// DMMTQL's virtual target); their CPU times then include the recording.
        #[arg(long)]
        plan_trace: bool,
    },
    /// Replay a recorded run of an out folder in the console: scrub its ticks, pick a
    /// run, compare two planners' runs of the same world side by side.
    Replay(ReplayArgs),
    /// Track the cars' marker LEDs in camera frames (a directory, or a command's raw
    /// video) and print their poses (CSV) or a summary (JSON).
    Track(TrackArgs),
    /// Write a camera calibration (pixel -> metres) from the map's corners in an image.
    Calibrate(CalibrateArgs),
    /// Measure the real rig: the camera's delay (`latency`) and each car's drive train
    /// (`identify`), through the relay and the camera.
    Rig {
        #[command(subcommand)]
        command: RigCommand,
    },
    /// Draw a results folder as SVG, PNG and PDF figures: a run's paths over the map (the
    /// paper's Tables 5 and 12), learning curves, one bar chart per metric with 95 %
    /// confidence intervals and the paper's values; for a --seeds folder or a sweep, each
    /// folder's figures and each metric against the seed or the swept value; an animated
    /// GIF of one execution (--animate); for a folder of `scen --format json` reports, the
    /// query cost against the map size.
    Plot(PlotArgs),
    /// Grid map tools.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
}

#[derive(Subcommand)]
enum MapCommand {
    /// Print a .map file as a Moving AI map (`@` obstacle, `.` free, `S` start and `G`
    /// goal, both passable terrain), which reads back as the same map.
    Show {
        /// The Moving AI .map file.
        map: PathBuf,
        /// Start cell as X,Y.
        #[arg(long, value_parser = parse_cell)]
        start: Option<Cell>,
        /// Goal cell as X,Y.
        #[arg(long, value_parser = parse_cell)]
        goal: Option<Cell>,
        /// Number the columns and rows (for reading coordinates; not a .map file then).
        #[arg(long)]
        rulers: bool,
    },
    /// Build a .map from a photo of the empty arena (dark cells are obstacles).
    FromImage(FromImageArgs),
}

fn parse_cell(s: &str) -> Result<Cell, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y (like 3,4), found `{}`", excerpt(s, 40)))?;
    let x = x
        .trim()
        .parse::<i32>()
        .map_err(|_| format!("X must be a whole number, found `{}`", excerpt(x, 40)))?;
    let y = y
        .trim()
        .parse::<i32>()
        .map_err(|_| format!("Y must be a whole number, found `{}`", excerpt(y, 40)))?;
    Ok(Cell::new(x, y))
}

fn main() -> ExitCode {
    // Output piped into `head` ends like any Unix tool's when the pipe closes, instead of
    // failing every later write (and panicking in print!).
    // SAFETY: called before any thread starts; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Past `ulimit -f` a write fails with EFBIG, which every writer reports (the run log's
    // append stops the run with a message), instead of SIGXFSZ killing the process
    // silently.
    // SAFETY: as above; SIG_IGN is a valid disposition.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        None => amrlab::tui::open(cli.path.as_deref().unwrap_or(Path::new("experiments")))
            .map_err(tui_failure),
        Some(Command::Run(args)) => cmd_run(&args),
        Some(Command::Merge(args)) => cmd_merge(&args),
        Some(Command::Scen(args)) => cmd_scen(&args),
        Some(Command::Ports) => cmd_ports(),
        Some(Command::Cars(args)) => cmd_cars(&args),
        Some(Command::Firmware { out }) => cmd_firmware(&out),
        Some(Command::Emulate(args)) => cmd_emulate(&args),
        Some(Command::Check { experiment }) => cmd_check(&experiment),
        Some(Command::New { name, map }) => cmd_new(&name, map.as_deref()),
        Some(Command::Completions { shell }) => {
            clap_complete::generate(shell, &mut Cli::command(), "amrlab", &mut std::io::stdout());
            Ok(())
        }
        Some(Command::Man { out }) => cli::man::cmd_man(Cli::command(), out.as_deref()),
        Some(Command::Tui {
            experiment,
            script,
            screen_dump,
            port,
            lockstep,
            plan_trace,
        }) => amrlab::tui::tui_command(&amrlab::tui::TuiRequest {
            experiment,
            script,
            screen_dump,
            port,
            lockstep,
            plan_trace,
        })
        .map_err(tui_failure),
        Some(Command::Plot(args)) => cmd_plot(&args),
        Some(Command::Map {
            command:
                MapCommand::Show {
                    map,
                    start,
                    goal,
                    rulers,
                },
        }) => cmd_map_show(&map, start, goal, rulers),
        Some(Command::Map {
            command: MapCommand::FromImage(args),
        }) => cmd_map_from_image(&args),
        Some(Command::Replay(args)) => cmd_replay(&args),
        Some(Command::Track(args)) => cmd_track(&args),
        Some(Command::Calibrate(args)) => cmd_calibrate(&args),
        Some(Command::Rig { command }) => cmd_rig(&command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // Messages quote input; none may flood the terminal. A stderr that is gone (the
            // console's terminal, lost) must not turn the exit code into a panic's.
            let _ = writeln!(std::io::stderr(), "error: {}", excerpt(&f.message, 4000));
            ExitCode::from(f.code)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every command and every argument says what it is (`--help`, the man page and the
    /// completions show these texts).
    #[test]
    fn every_argument_has_a_description() {
        fn walk(cmd: &clap::Command, path: &str, missing: &mut Vec<String>) {
            for a in cmd.get_arguments() {
                let id = a.get_id().as_str();
                if id != "help" && id != "version" && a.get_help().is_none() {
                    missing.push(format!("{path} {id}"));
                }
            }
            for sub in cmd.get_subcommands() {
                if sub.get_name() != "help" && sub.get_about().is_none() {
                    missing.push(format!("{path} {}", sub.get_name()));
                }
                walk(sub, &format!("{path} {}", sub.get_name()), missing);
            }
        }
        let mut missing = Vec::new();
        walk(&Cli::command(), "amrlab", &mut missing);
        assert!(missing.is_empty(), "without a description: {missing:?}");
        Cli::command().debug_assert();
    }
}
