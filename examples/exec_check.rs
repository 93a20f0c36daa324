//! exec_check: a developer harness for the execution level (seed sec. 4.4-4.5).
//!
//! Plans every planner x run of the experiments through the runner, then executes every
//! run whose planning succeeded on the simulator, the way the runner does with
//! `[execution]`:
//!
//! - path = the planned route (`Plan::path`, captured from the runner's `PlanReady` event)
//!   with consecutive duplicates removed, as `runner::run_one` executes it;
//! - patrols = `exp.obstacles` as `PatrolLine { cells: o.path, speed_mps: None }`, starting
//!   at `draw_patrol_phases(world_seed(exp.seed, run), n)` (the same for every planner of
//!   run k);
//! - sim seed = `run_seed(exp.seed, planner, run) ^ 0x5EED`;
//! - `ExecutionParams::default()`, or the experiment's `[execution]` table when it has one.
//!
//! It prints per planner: success rate (over all runs; a failed plan is a failed run),
//! collisions, mean time taken, mean distance (m and image px), mean and max deviation,
//! the minimum clearance to a patrol, the runs in which the collision cone acted, and the
//! simulation speed (simulated seconds / wall seconds).
//!
//! ```text
//! cargo run --release --example exec_check [-- [--runs N] [--threads T] [-v] [EXP.toml ...]]
//! ```
//!
//! Without files it checks `experiments/paper-static.toml` and
//! `experiments/paper-dynamic.toml`. `-v` prints one line per execution; `--trace PLANNER
//! RUN FILE.csv` writes that execution's ticks as CSV. No test depends on this program.

use amrlab::experiment::execute::{
    ExecWorld, ExecutionOutcome, ExecutionParams, PatrolLine, TickRecord, draw_patrol_phases,
    execute, sim_backend_with_phases, write_trace_csv,
};
use amrlab::experiment::runner::{Observer, RunEvent, RunOptions, run, run_seed, world_seed};
use amrlab::experiment::spec;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

/// Keeps every run's planned route (`Plan::path`), which the runner executes.
#[derive(Default)]
struct Routes(Mutex<std::collections::HashMap<(usize, u32), Vec<amrlab::grid::Cell>>>);

impl Observer for Routes {
    fn on_event(&self, event: RunEvent) {
        if let RunEvent::PlanReady {
            planner, run, plan, ..
        } = event
        {
            self.0
                .lock()
                .expect("routes")
                .insert((planner, run), plan.path);
        }
    }
}

/// The experiment's `[execution]` table, if it has one (the runner's schema may not know
/// it yet, so it is read from the file here).
fn execution_params(file: &std::path::Path) -> ExecutionParams {
    let text = std::fs::read_to_string(file).unwrap_or_default();
    let table: toml::Table = toml::from_str(&text).unwrap_or_default();
    match table.get("execution") {
        Some(v) => v
            .clone()
            .try_into()
            .unwrap_or_else(|e| panic!("{}: [execution]: {e}", file.display())),
        None => ExecutionParams::default(),
    }
}

fn main() {
    let mut files: Vec<PathBuf> = Vec::new();
    let mut runs: Option<u32> = None;
    let mut threads = 2usize;
    let mut verbose = false;
    let mut trace: Option<(String, u32, PathBuf)> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--runs" => runs = args.next().and_then(|v| v.parse().ok()),
            "--threads" => threads = args.next().and_then(|v| v.parse().ok()).unwrap_or(2),
            "-v" | "--verbose" => verbose = true,
            "--trace" => {
                let (p, r, f) = (args.next(), args.next(), args.next());
                match (p, r.and_then(|r| r.parse().ok()), f) {
                    (Some(p), Some(r), Some(f)) => trace = Some((p, r, f.into())),
                    _ => panic!("--trace PLANNER RUN FILE.csv"),
                }
            }
            _ => files.push(a.into()),
        }
    }
    if files.is_empty() {
        files = vec![
            "experiments/paper-static.toml".into(),
            "experiments/paper-dynamic.toml".into(),
        ];
    }
    for file in &files {
        let mut exp = match spec::load(file) {
            Ok(e) => e,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        };
        if let Some(n) = runs {
            exp.runs = n;
        }
        let params = execution_params(file);
        if let Err(e) = params.validate() {
            eprintln!("{}: {e}", file.display());
            std::process::exit(2);
        }
        let t0 = Instant::now();
        let routes = Routes::default();
        let results = run(
            &exp,
            &RunOptions {
                threads,
                ..RunOptions::default()
            },
            &routes,
        );
        let routes = routes.0.into_inner().expect("routes");
        let planning_wall = t0.elapsed().as_secs_f64();
        let patrols: Vec<PatrolLine> = exp.patrol_lines();
        let world = ExecWorld {
            grid: &exp.world.grid,
            cell_size_m: exp.cell_size_m,
            patrols: &patrols,
        };
        println!(
            "== {} ({} runs, {} patrols; planning {planning_wall:.1} s wall)",
            exp.name,
            exp.runs,
            patrols.len()
        );
        println!(
            "{:<8} {:>5} {:>6} {:>4} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>9} {:>5} {:>7}",
            "planner",
            "plan",
            "succ",
            "coll",
            "time_s",
            "dist_m",
            "dist_px",
            "cells",
            "dev_m",
            "maxdev",
            "min_clr_m",
            "cone",
            "speed"
        );
        for (pi, planner) in exp.planners.iter().enumerate() {
            let mut outs: Vec<(u32, f64, ExecutionOutcome)> = Vec::new();
            let mut planned_ok = 0u32;
            for rec in results.records.iter().filter(|r| r.planner == pi) {
                if !rec.planning.success {
                    continue;
                }
                planned_ok += 1;
                let mut path = routes[&(pi, rec.run)].clone();
                path.dedup();
                let phases = draw_patrol_phases(world_seed(exp.seed, rec.run), patrols.len());
                let seed = run_seed(exp.seed, pi, rec.run) ^ 0x5EED;
                let mut sim = sim_backend_with_phases(&path, &world, &params, seed, &phases);
                let traced = trace
                    .as_ref()
                    .filter(|(p, r, _)| *p == planner.name && *r == rec.run);
                let mut ticks = Vec::new();
                let mut keep = |t: &TickRecord| ticks.push(t.clone());
                let out = execute(
                    &path,
                    &world,
                    &mut sim,
                    &params,
                    traced
                        .is_some()
                        .then_some(&mut keep as &mut dyn FnMut(&TickRecord)),
                );
                if let Some((_, _, f)) = traced {
                    let file = std::fs::File::create(f).expect("trace file");
                    write_trace_csv(file, &ticks).expect("trace");
                    eprintln!(
                        "trace of {} run {} -> {}; path {:?}",
                        planner.name,
                        rec.run,
                        f.display(),
                        path
                    );
                }
                if verbose {
                    println!(
                        "  {} run {:>2}: phases {:?} {} t {:.2} s d {:.3} m clr {:?} cone {} {}",
                        planner.name,
                        rec.run,
                        phases
                            .iter()
                            .map(|p| (p * 100.0).round() / 100.0)
                            .collect::<Vec<_>>(),
                        if out.success { "ok  " } else { "FAIL" },
                        out.time_taken_s,
                        out.distance_m,
                        out.min_clearance_m.map(|c| (c * 1000.0).round() / 1000.0),
                        out.avoid_ticks,
                        out.failure
                            .as_ref()
                            .map_or(String::new(), |f| f.to_string())
                    );
                }
                outs.push((rec.run, rec.planning.path_length, out));
            }
            let n = outs.len().max(1) as f64;
            let ok = outs.iter().filter(|(_, _, o)| o.success).count();
            let coll: usize = outs.iter().map(|(_, _, o)| o.collisions.len()).sum();
            let mean = |f: &dyn Fn(&ExecutionOutcome) -> f64| {
                outs.iter().map(|(_, _, o)| f(o)).sum::<f64>() / n
            };
            let cells = outs.iter().map(|(_, l, _)| l).sum::<f64>() / n;
            let min_clr = outs
                .iter()
                .filter_map(|(_, _, o)| o.min_clearance_m)
                .fold(None, |m: Option<f64>, c| Some(m.map_or(c, |m| m.min(c))));
            let cone = outs.iter().filter(|(_, _, o)| o.avoid_ticks > 0).count();
            let sim_s: f64 = outs.iter().map(|(_, _, o)| o.time_taken_s).sum();
            let wall_s: f64 = outs.iter().map(|(_, _, o)| o.wall_time_s).sum();
            println!(
                "{:<8} {:>5} {:>6.2} {:>4} {:>7.3} {:>7.3} {:>7.1} {:>7.2} {:>7.4} {:>7.4} {:>9} {:>5} {:>6.0}x",
                planner.name,
                planned_ok,
                ok as f64 / f64::from(exp.runs.max(1)),
                coll,
                mean(&|o| o.time_taken_s),
                mean(&|o| o.distance_m),
                mean(&|o| o.distance_px),
                cells,
                mean(&|o| o.mean_deviation_m),
                outs.iter()
                    .map(|(_, _, o)| o.max_deviation_m)
                    .fold(0.0, f64::max),
                min_clr.map_or("-".into(), |c| format!("{c:.4}")),
                cone,
                sim_s / wall_s.max(1e-12)
            );
            for (run, _, o) in outs.iter().filter(|(_, _, o)| !o.success) {
                println!(
                    "    run {run}: {}",
                    o.failure.as_ref().map_or("?".into(), |f| f.to_string())
                );
            }
        }
    }
}
