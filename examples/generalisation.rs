//! generalisation: the execution level's rules judged on the whole generalisation set
//! (docs/algorithms.md, "Execution: what each rule buys").
//!
//! Runs every experiment of `experiments/generalisation/` with dynamic obstacles (and
//! paper-dynamic) over several seeds, for each variant of the rules (one rule switched off
//! at a time), and prints one table per variant: planning and execution success over all
//! runs per planner, and the execution failures by reason.
//!
//! ```text
//! cargo run --release --example generalisation -- [--seeds 1,2,3] [--runs N]
//!     [--variant NAME]... [--doql 'key = value, ...'] [--failures] [--list] [EXP.toml ...]
//! ```
//!
//! `--failures` also lists every failed execution (experiment, seed, planner, run, time,
//! reason), to trace one with `amrlab run ... --trace`.

use amrlab_engine::exec::ExecutionParams;
use amrlab_engine::experiment::results::Results;
use amrlab_engine::experiment::runner::{Quiet, RunOptions, run};
use amrlab_engine::experiment::spec;
use std::collections::BTreeMap;
use std::path::PathBuf;

const USAGE: &str = "usage: generalisation [--seeds 1,2,3] [--runs N] [--variant NAME]... \
[--doql 'key = value, ...'] [--failures] [--list] [EXP.toml ...]
  (run from the repository root; without files: experiments/generalisation/dyn-*.toml and
  experiments/paper-dynamic.toml; without --variant: every variant, see --list)";

type Tweak = fn(&mut ExecutionParams);

/// The rule variants: (name, what it switches off, the change).
const VARIANTS: &[(&str, &str, Tweak)] = &[
    ("all", "every rule as shipped", |_| {}),
    ("no-lines", "patrols predicted at constant velocity", |p| {
        p.avoid.predict_along_lines = false
    }),
    ("no-smooth", "zigzag smoothing off", |p| {
        p.smooth_zigzags = false
    }),
    ("no-guard", "command guard off", |p| p.guard_s = 0.0),
    ("guard-0.3s", "command guard horizon 0.3 s (not 0.1)", |p| {
        p.guard_s = 0.3
    }),
    (
        "guard-0.05s",
        "command guard horizon 0.05 s, one tick",
        |p| p.guard_s = 0.05,
    ),
    ("static-guard", "command guard for static cells only", |p| {
        p.guard_patrols = false
    }),
    (
        "guard-entry",
        "guard refuses entering rho only, not closer",
        |p| p.guard_closer = false,
    ),
    (
        "no-touch",
        "nothing clear: rank by rho's conflict only",
        |p| p.avoid.touch_fallback = false,
    ),
    ("rho-only", "no-touch and guard-entry together", |p| {
        p.avoid.touch_fallback = false;
        p.guard_closer = false
    }),
    ("no-rejoin", "rejoin aim off", |p| {
        p.rejoin_lookahead_m = 0.0
    }),
    ("no-avoid", "collision-cone avoidance off", |p| {
        p.avoid.enabled = false
    }),
    (
        "no-footprint",
        "planner sees patrol centre cells only",
        |p| p.footprint = false,
    ),
    ("no-wait-bound", "wait for ever", |p| p.max_wait_s = 0.0),
    ("still-wait", "the wait counts standing still only", |p| {
        p.wait_without_progress = false
    }),
    ("no-veto", "planner route changes never refused", |p| {
        p.veto_s = 0.0
    }),
    ("margin-5cm", "safety margin 0.05 m", |p| {
        p.avoid.safety_margin_m = 0.05
    }),
    ("horizon-3s", "prediction horizon 3 s", |p| {
        p.avoid.horizon_s = 3.0
    }),
    ("horizon-1s", "prediction horizon 1 s", |p| {
        p.avoid.horizon_s = 1.0
    }),
];

/// Variants of DOQL's own parameters: (name, what it switches off, keys written into its
/// `[[planner]]` table, as `--doql` writes them).
const DOQL_VARIANTS: &[(&str, &str, &str)] = &[(
    "hazard-straight",
    "DOQL judges a move straight on past its cell",
    "hazard_along_route = false",
)];

/// Every variant: (name, what, the execution change, DOQL's keys).
fn every_variant() -> Vec<(&'static str, &'static str, Tweak, &'static str)> {
    let keep: Tweak = |_| {};
    VARIANTS
        .iter()
        .map(|&(n, w, t)| (n, w, t, ""))
        .chain(DOQL_VARIANTS.iter().map(|&(n, w, k)| (n, w, keep, k)))
        .collect()
}

struct Row {
    plan_ok: u32,
    exec_ok: u32,
    runs: u32,
    reasons: BTreeMap<String, u32>,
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
    let mut failures = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => {
                seeds = args
                    .next()
                    .expect("--seeds 1,2,3")
                    .split(',')
                    .map(|s| s.parse().expect("a seed"))
                    .collect()
            }
            "--runs" => runs = args.next().and_then(|v| v.parse().ok()),
            "--variant" => variants.push(args.next().expect("--variant NAME")),
            "--doql" => doql = Some(args.next().expect("--doql 'key = value, ...'")),
            "--failures" => failures = true,
            "--list" => {
                for (n, what, _, _) in every_variant() {
                    println!("{n:<14} {what}");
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
    let all = every_variant();
    if let Some(v) = variants
        .iter()
        .find(|v| !all.iter().any(|(n, _, _, _)| n == v))
    {
        eprintln!("unknown variant {v}; --list names them");
        std::process::exit(2);
    }
    let chosen: Vec<_> = all
        .into_iter()
        .filter(|(n, _, _, _)| variants.is_empty() || variants.iter().any(|v| v == n))
        .collect();
    for (vname, what, tweak, keys) in chosen {
        println!("== variant {vname}: {what}; seeds {seeds:?}");
        println!(
            "{:<18} {:>9} {:>9} {:>9} {:>9}  failures (QL | DOQL)",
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
                let mut exp = if extra.is_empty() {
                    spec::load(file)
                } else {
                    // Written into DOQL's [[planner]] table.
                    let text = std::fs::read_to_string(file).expect("readable");
                    let text = text.replace(
                        "kind = \"doql\"\n",
                        &format!("kind = \"doql\"\n{}\n", extra.join("\n").replace(',', "\n")),
                    );
                    spec::parse(file, &text)
                }
                .unwrap_or_else(|e| panic!("{e}"));
                exp.seed = seed;
                if let Some(r) = runs {
                    exp.runs = r;
                }
                if let Some(p) = exp.execution.as_mut() {
                    tweak(p);
                }
                let res: Results = run(&exp, &RunOptions::default(), &Quiet);
                if failures {
                    list_failures(file, seed, &res);
                }
                for p in &res.planners {
                    for key in [p.name.clone(), format!("all {}", p.name)] {
                        let row = if key.starts_with("all ") {
                            total.entry(key)
                        } else {
                            rows.entry(key)
                        }
                        .or_insert(Row {
                            plan_ok: 0,
                            exec_ok: 0,
                            runs: 0,
                            reasons: BTreeMap::new(),
                        });
                        for r in &p.runs {
                            row.runs += 1;
                            row.plan_ok += u32::from(r.planning.success);
                            let e = r.execution.as_ref().expect("an [execution] table");
                            row.exec_ok += u32::from(e.success);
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
        println!();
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
        "{:<18} {:>9} {:>9} {:>9} {:>9}  {} | {}",
        name,
        rate(ql, |r| r.plan_ok),
        rate(doql, |r| r.plan_ok),
        rate(ql, |r| r.exec_ok),
        rate(doql, |r| r.exec_ok),
        why(ql),
        why(doql)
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
