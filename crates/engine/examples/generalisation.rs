//! generalisation: the execution level judged on the whole generalisation set
//! (docs/algorithms.md, "Measured: the execution level").
//!
//! Runs every experiment of `experiments/generalisation/` with dynamic obstacles (and
//! paper-dynamic) over several seeds, for each variant (a controller, a prediction, a
//! component switched off: each a few lines of TOML laid over the experiment file, the
//! way a user would write them), and prints one table per variant: planning and execution
//! success over all runs per planner, and the execution failures by reason.
//!
//! ```text
//! cargo run --release -p amrlab-engine --example generalisation -- [--seeds 1,2,3 | --seeds 1..12] [--runs N]
//!     [--variant NAME]... [--doql 'key = value, ...'] [--failures] [--list] [--smoke] [EXP.toml ...]
//! ```
//!
//! `--smoke` (CI): seed 1, one run a planner on each layout, the defaults only; exits 1 unless every run of
//! every layout was executed (it judges no rate: the table is for reading).
//!
//! `--failures` also lists every failed execution (experiment, seed, planner, run, time,
//! reason), to trace one with `amrlab run ... --trace`.

use amrlab_engine::experiment::results::Results;
use amrlab_engine::experiment::runner::{Quiet, RunOptions, run};
use amrlab_engine::experiment::spec;
use std::collections::BTreeMap;
use std::path::PathBuf;

const USAGE: &str = "usage: generalisation [--seeds 1,2,3 | --seeds A..B] [--runs N] [--variant NAME]... \
[--doql 'key = value, ...'] [--exec 'key = value, ...'] [--overlay TOML] [--failures] [--list] [--smoke] [EXP.toml ...]
  (run from the repository root; without files: experiments/generalisation/dyn-*.toml and
  experiments/paper-dynamic.toml; without --variant: every variant, see --list)";

/// The variants: (name, what it is, TOML tables laid over the experiment, keys written
/// into DOQL's `[[planner]]` table).
const VARIANTS: &[(&str, &str, &str, &str)] = &[
    (
        "cone",
        "the defaults: cone controller, observed prediction",
        "",
        "",
    ),
    (
        "cone-lines",
        "cone controller, prediction along the patrols' known lines",
        "[execution.prediction]\nkind = \"lines\"\n",
        "",
    ),
    (
        "dwa",
        "dynamic-window controller, observed prediction",
        "[execution.controller]\nkind = \"dwa\"\n",
        "",
    ),
    (
        "dwa-lines",
        "dynamic-window controller, prediction along the known lines",
        "[execution.controller]\nkind = \"dwa\"\n[execution.prediction]\nkind = \"lines\"\n",
        "",
    ),
    (
        "no-avoid",
        "the cone's avoidance off (range_m = 0)",
        "[execution.controller]\nrange_m = 0\n",
        "",
    ),
    (
        "no-recovery",
        "recovery off (wait for ever, never back off)",
        "[execution.recovery]\nmax_wait_s = 0\nbackoff_cells = 0\n",
        "",
    ),
    (
        "no-smooth",
        "the route drawn through every cell centre (follow.smooth_m = 0)",
        "[execution.follow]\nsmooth_m = 0\n",
        "",
    ),
    (
        "kappa-0",
        "DOQL's distortion off (kappa = 0)",
        "",
        "kappa = 0",
    ),
    (
        "no-monitor",
        "the collision monitor off (monitor.time_s = 0)",
        "[execution.monitor]\ntime_s = 0\n",
        "",
    ),
    (
        "no-reversal",
        "a stopping obstacle predicted at its velocity only (prediction.reversal_fraction = 0)",
        "[execution.prediction]\nreversal_fraction = 0\n",
        "",
    ),
    (
        "no-trail",
        "no beats: no turns learned from the trails, no crossed cells in recovery's replan (prediction.trail_s = 0)",
        "[execution.prediction]\ntrail_s = 0\n",
        "",
    ),
    (
        "no-gap",
        "recovery's gap acceptance off (recovery.clear_ahead_s = 0)",
        "[execution.recovery]\nclear_ahead_s = 0\n",
        "",
    ),
    (
        "no-backoff",
        "recovery waits and replans but never backs off (recovery.backoff_cells = 0)",
        "[execution.recovery]\nbackoff_cells = 0\n",
        "",
    ),
];

#[derive(Default)]
struct Row {
    plan_ok: u32,
    exec_ok: u32,
    runs: u32,
    reasons: BTreeMap<String, u32>,
    /// Time taken over the successful executions, s, and their count.
    time_s: f64,
    timed: u32,
    /// Online decisions in distortion mode, and those that left the table's greedy step.
    distortion: u32,
    overrides: u32,
}

fn reason_class(why: &str) -> String {
    let w = why.to_lowercase();
    for (key, class) in [
        ("dynamic obstacle", "hit patrol"),
        ("static obstacle", "hit static"),
        ("left the map", "left map"),
        ("time limit", "time limit"),
        ("no plan", "no plan"),
        ("gave up", "gave up"),
    ] {
        if w.contains(key) {
            return class.into();
        }
    }
    "other".into()
}

fn main() {
    let mut files: Vec<PathBuf> = Vec::new();
    let mut seeds: Vec<u64> = vec![1, 2, 3];
    let mut runs: Option<u32> = None;
    let mut variants: Vec<String> = Vec::new();
    let mut doql: Option<String> = None;
    let mut overlay_extra = String::new();
    let mut exec_keys = String::new();
    let mut failures = false;
    let mut smoke = false;
    // Runs that were not executed (a smoke run fails on any).
    let mut not_executed = 0u32;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => {
                let v = args.next().expect("--seeds 1,2,3 or A..B");
                seeds = match v.split_once("..") {
                    Some((a, b)) => {
                        let (a, b): (u64, u64) =
                            (a.parse().expect("a seed"), b.parse().expect("a seed"));
                        (a..=b).collect()
                    }
                    None => v.split(',').map(|s| s.parse().expect("a seed")).collect(),
                }
            }
            "--runs" => runs = args.next().and_then(|v| v.parse().ok()),
            "--variant" => variants.push(args.next().expect("--variant NAME")),
            "--doql" => doql = Some(args.next().expect("--doql 'key = value, ...'")),
            // Keys written into every experiment's `[execution]` table.
            "--exec" => {
                exec_keys.push_str(
                    &args
                        .next()
                        .expect("--exec 'key = value'")
                        .replace(',', "\n"),
                );
                exec_keys.push('\n');
            }
            // More TOML laid over every experiment, after the variant's (`\n` for a new line).
            "--overlay" => {
                overlay_extra.push_str(&args.next().expect("--overlay TOML").replace("\\n", "\n"));
                overlay_extra.push('\n');
            }
            "--failures" => failures = true,
            "--smoke" => {
                seeds = vec![1];
                // One run a planner: most of a run is its learning, and CI's time is short.
                runs = Some(1);
                variants = vec!["cone".into()];
                smoke = true;
            }
            "--list" => {
                for (n, what, _, _) in VARIANTS {
                    println!("{n:<12} {what}");
                }
                return;
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return;
            }
            flag if flag.starts_with('-') => {
                eprintln!("unknown option {flag}\n{USAGE}");
                std::process::exit(2);
            }
            _ => files.push(a.into()),
        }
    }
    if files.is_empty() {
        let mut v: Vec<PathBuf> = std::fs::read_dir("experiments/generalisation")
            .expect("run from the repository root")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("dyn-"))
            })
            .collect();
        v.sort();
        v.push("experiments/paper-dynamic.toml".into());
        files = v;
    }
    if let Some(v) = variants
        .iter()
        .find(|v| !VARIANTS.iter().any(|(n, _, _, _)| n == v))
    {
        eprintln!("unknown variant {v}; --list names them");
        std::process::exit(2);
    }
    let chosen: Vec<_> = VARIANTS
        .iter()
        .filter(|(n, _, _, _)| variants.is_empty() || variants.iter().any(|v| v == n))
        .collect();
    for &&(vname, what, overlay, keys) in &chosen {
        println!("== variant {vname}: {what}; seeds {seeds:?}");
        println!(
            "{:<22} {:>9} {:>9} {:>9} {:>9}  failures (QL | DOQL)",
            "experiment", "QL plan", "DOQL plan", "QL exec", "DOQL exec"
        );
        // DOQL's own parameters: the variant's, then --doql's.
        let extra: Vec<&str> = [keys, doql.as_deref().unwrap_or("")]
            .into_iter()
            .filter(|k| !k.is_empty())
            .collect();
        let mut total: BTreeMap<String, Row> = BTreeMap::new();
        for file in &files {
            let mut rows: BTreeMap<String, Row> = BTreeMap::new();
            for &seed in &seeds {
                let mut text = std::fs::read_to_string(file).expect("readable");
                if !extra.is_empty() {
                    text = text.replace(
                        "kind = \"doql\"\n",
                        &format!("kind = \"doql\"\n{}\n", extra.join("\n").replace(',', "\n")),
                    );
                }
                if !exec_keys.is_empty() {
                    text = text.replace("[execution]\n", &format!("[execution]\n{exec_keys}"));
                }
                text.push('\n');
                text.push_str(overlay);
                text.push_str(&overlay_extra);
                let mut exp = spec::parse(file, &text).unwrap_or_else(|e| panic!("{e}"));
                exp.seed = seed;
                if let Some(r) = runs {
                    exp.runs = r;
                }
                let res: Results = run(&exp, &RunOptions::default(), &Quiet);
                if failures {
                    list_failures(file, seed, &res);
                }
                for p in &res.planners {
                    for key in [p.name.clone(), format!("all {}", p.name)] {
                        let pooled = key.starts_with("all ");
                        let row = if pooled {
                            total.entry(key)
                        } else {
                            rows.entry(key)
                        }
                        .or_default();
                        for r in &p.runs {
                            row.runs += 1;
                            row.plan_ok += u32::from(r.planning.success);
                            let Some(e) = r.execution.as_ref() else {
                                // Counted once per run, not again in the pooled row.
                                not_executed += u32::from(!pooled);
                                continue;
                            };
                            row.exec_ok += u32::from(e.success);
                            if let (true, Some(t)) = (e.success, e.time_taken_s) {
                                row.time_s += t;
                                row.timed += 1;
                            }
                            row.distortion += e.decisions.distortion;
                            row.overrides += e.decisions.overrides;
                            if let Some(f) = &e.failure {
                                *row.reasons.entry(reason_class(&f.to_string())).or_default() += 1;
                            }
                        }
                    }
                }
            }
            let name = file.file_stem().unwrap_or_default().to_string_lossy();
            print_row(&name, &rows, "");
        }
        print_row("ALL", &total, "all ");
        print_times(&total);
        println!();
    }
    if smoke {
        let total = files.len() as u32 * 2;
        if not_executed > 0 {
            eprintln!("smoke: {not_executed} runs were not executed");
            std::process::exit(1);
        }
        eprintln!(
            "smoke: every run of {} layouts executed ({total} per planner)",
            files.len()
        );
    }
}

fn print_row(name: &str, rows: &BTreeMap<String, Row>, prefix: &str) {
    let get = |p: &str| rows.get(&format!("{prefix}{p}"));
    let rate = |r: Option<&Row>, f: fn(&Row) -> u32| {
        r.map_or("-".to_string(), |r| {
            format!("{:.3}", f64::from(f(r)) / f64::from(r.runs.max(1)))
        })
    };
    let why = |r: Option<&Row>| {
        r.map_or(String::new(), |r| {
            r.reasons
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
    };
    let (ql, doql) = (get("QL"), get("DOQL"));
    println!(
        "{:<22} {:>9} {:>9} {:>9} {:>9}  {} | {}",
        name,
        rate(ql, |r| r.plan_ok),
        rate(doql, |r| r.plan_ok),
        rate(ql, |r| r.exec_ok),
        rate(doql, |r| r.exec_ok),
        why(ql),
        why(doql)
    );
}

/// Pooled over everything: each planner's mean time over its successful executions, DOQL's
/// against QL's (the paper's improvement %), and DOQL's distortion decisions.
fn print_times(total: &BTreeMap<String, Row>) {
    let mean = |p: &str| {
        total
            .get(&format!("all {p}"))
            .map_or(f64::NAN, |r| r.time_s / f64::from(r.timed.max(1)))
    };
    let (ql, doql) = (mean("QL"), mean("DOQL"));
    let d = total.get("all DOQL");
    println!(
        "time taken (successful runs): QL {ql:.3} s, DOQL {doql:.3} s, DOQL vs QL {:+.2} %; \
         DOQL decisions in distortion mode {}; off the table's own greedy step (distortion or optimization) {}",
        100.0 * (ql - doql) / ql,
        d.map_or(0, |r| r.distortion),
        d.map_or(0, |r| r.overrides)
    );
}

fn list_failures(file: &std::path::Path, seed: u64, res: &Results) {
    let name = file.file_stem().unwrap_or_default().to_string_lossy();
    for p in &res.planners {
        for r in &p.runs {
            let Some(e) = r.execution.as_ref() else {
                continue;
            };
            if let Some(f) = &e.failure {
                let t = e.time_taken_s.unwrap_or(0.0);
                println!(
                    "  FAIL {name} seed {seed} {} run {} at {t:.2} s: {f}",
                    p.name, r.run
                );
            }
        }
    }
}
