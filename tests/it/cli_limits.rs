//! Every input that once crashed, hung or exhausted memory (tests/fuzz/corpus holds them): exit code 2 with a
//! message naming the place, the key and what is allowed; never a panic; within 20 s and
//! 500 MB of address space (`ulimit -v` in the shell that starts the binary); and never
//! more than a short excerpt of the input on stderr.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_amrlab");
const CORPUS: &str = "tests/fuzz/corpus";

/// Run the binary under `ulimit -v 512000` (500 MB) and `timeout 20`; (code, stderr).
/// The time limit catches a hang, not a slow parse: each of these inputs takes well under
/// a second, but CI's debug build on two shared cores has taken over 5 s for the largest.
fn limited(args: &[&str]) -> (i32, String) {
    let t0 = Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        .arg(r#"ulimit -v 512000 && exec timeout 20 "$0" "$@""#)
        .arg(BIN)
        .args(args)
        .output()
        .expect("sh runs");
    let took = t0.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let code = out.status.code().unwrap_or(-1);
    assert_ne!(code, 124, "{args:?} ran past 20 s");
    assert!(took < Duration::from_secs(20), "{args:?} took {took:?}");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert!(
        stderr.len() < 5000,
        "{args:?} printed {} bytes",
        stderr.len()
    );
    (code, stderr)
}

fn refused(args: &[&str], wants: &[&str]) {
    let (code, stderr) = limited(args);
    assert_eq!(code, 2, "{args:?}: {stderr}");
    for w in wants {
        assert!(stderr.contains(w), "{args:?}: no `{w}` in {stderr}");
    }
}

/// (experiment in the corpus, file:line:col, what the message names)
const EXPERIMENTS: &[(&str, &str, &[&str])] = &[
    (
        "px-per-cell-2pow32",
        ":11:15:",
        &["`execution.follow.px_per_cell`", "1 <= value <= 100"],
    ),
    (
        "px-per-cell-1e6",
        ":11:15:",
        &["`execution.follow.px_per_cell`"],
    ),
    (
        "pacing-1e-300",
        ":11:10:",
        &["`robot.pacing`", "0 or 0.01 <= value <= 1000"],
    ),
    ("pacing-1e-9", ":11:10:", &["`robot.pacing`"]),
    (
        "control-rate-1e-300",
        ":11:19:",
        &["`execution.control_rate_hz`", "0.1 <= value"],
    ),
    (
        "control-rate-1e12",
        ":11:19:",
        &["`execution.control_rate_hz`"],
    ),
    (
        "horizon-1e300",
        ":11:13:",
        &["`execution.prediction.horizon_s`", "0 < value <= 60"],
    ),
    (
        "speed-1e18",
        ":12:9:",
        &["`dynamic_obstacle.speed`", "0 <= value <= 10"],
    ),
    (
        "patrol-far",
        ":10:1:",
        &["`dynamic_obstacle`", "off the 20x20 map"],
    ),
    ("runs-1e9", ":5:8:", &["`runs`", "expected a whole number"]),
    ("runs-1e9-whole", ":5:8:", &["`runs`", "1..=100000"]),
    ("inflate-100000", ":6:17:", &["`inflate_cells`", "0..=1000"]),
    (
        "inflate-2pow32plus1",
        ":6:17:",
        &["`inflate_cells`", "4294967297"],
    ),
    (
        "episodes-max",
        ":9:16:",
        &["`planner.max_episodes`", "1..=1000000"],
    ),
    (
        "alpha-gamma",
        ":9:9:",
        &["`planner.alpha`", "0 < value <= 1"],
    ),
    (
        "map-huge-height",
        ":2:7:",
        &["huge-height.map:2:1:", "the limit is 67108864"],
    ),
    (
        "map-dev-zero",
        ":2:7:",
        &["/dev/zero", "not a regular file"],
    ),
];

#[test]
fn reproducer_experiments_are_refused_by_check_and_run() {
    for (name, at, wants) in EXPERIMENTS {
        let path = format!("{CORPUS}/experiment/{name}.toml");
        for cmd in ["check", "run"] {
            let mut all = vec![format!("{path}{at}")];
            all.extend(wants.iter().map(|w| w.to_string()));
            let all: Vec<&str> = all.iter().map(String::as_str).collect();
            refused(&[cmd, &path], &all);
        }
    }
}

#[test]
fn reproducer_maps_scenarios_and_scripts_are_refused() {
    refused(
        &["map", "show", &format!("{CORPUS}/map/huge-height.map")],
        &["huge-height.map:2:1:", "6148914691236517206 x 3 cells"],
    );
    refused(
        &[
            "map",
            "show",
            &format!("{CORPUS}/map/tall-header-short-file.map"),
        ],
        &["the header says 8388608 rows, the file has 1"],
    );
    refused(
        &["scen", &format!("{CORPUS}/scen/huge-height.map.scen")],
        &["huge-height.map.scen:2:"],
    );
    refused(&["map", "show", "/dev/zero"], &["not a regular file"]);
    refused(
        &[
            "tui",
            &format!("{CORPUS}/experiment/valid-static.toml"),
            "--script",
            &format!("{CORPUS}/script/size-65535.txt"),
        ],
        &["line 1: size is WIDTHxHEIGHT with WIDTH in 20..=1000"],
    );
}

#[test]
fn a_fifo_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("map.map");
    let ok = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(ok.success());
    let f = fifo.to_str().unwrap();
    refused(&["map", "show", f], &["not a regular file"]);
    let exp = dir.path().join("e.toml");
    std::fs::write(
        &exp,
        format!("name = \"f\"\nmap = \"{f}\"\nstart = [0, 0]\ngoal = [1, 0]\n[[planner]]\nkind = \"astar\"\n"),
    )
    .unwrap();
    refused(&["check", exp.to_str().unwrap()], &["not a regular file"]);
}

#[test]
fn messages_quote_only_an_excerpt_of_huge_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let key = "k".repeat(900_000);
    let exp = dir.path().join("e.toml");
    std::fs::write(&exp, format!("{key} = 1\nname = \"x\"\n")).unwrap();
    refused(&["check", exp.to_str().unwrap()], &["characters)"]);
    let map = dir.path().join("m.map");
    std::fs::write(
        &map,
        format!(
            "type octile\nheight {}\nwidth 3\nmap\n",
            "9".repeat(2_000_000)
        ),
    )
    .unwrap();
    refused(
        &["map", "show", map.to_str().unwrap()],
        &["m.map:2:", "characters)"],
    );
    let script = dir.path().join("s.txt");
    std::fs::write(&script, format!("{} x\n", "w".repeat(900_000))).unwrap();
    refused(
        &[
            "tui",
            &format!("{CORPUS}/experiment/valid-static.toml"),
            "--script",
            script.to_str().unwrap(),
        ],
        &["line 1:", "characters)"],
    );
    let big = dir.path().join("big.toml");
    std::fs::write(&big, "#".repeat(2 << 20)).unwrap();
    refused(
        &["check", big.to_str().unwrap()],
        &["larger than the limit of 1 MiB"],
    );
}

#[test]
fn options_out_of_range_are_usage_errors() {
    let exp = "experiments/fig1.toml";
    for (args, want) in [
        (vec!["run", exp, "--runs", "4294967295"], "--runs"),
        (vec!["run", exp, "--threads", "100000"], "--threads"),
        (vec!["run", exp, "--threads", "0"], "--threads"),
    ] {
        refused(&args, &[want]);
    }
    for v in ["-1", "nan", "inf", "1e300"] {
        let flag = format!("--disconnect-after-s={v}");
        refused(
            &["emulate", exp, "--link", "/tmp/amrlab-limits-unused", &flag],
            &["--disconnect-after-s"],
        );
    }
}

#[test]
fn out_and_trace_that_cannot_be_written_fail_before_the_first_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let exp = "tests/data/resume/small.toml";
    let t0 = Instant::now();
    let (code, stderr) = limited(&["run", exp, "--out", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("cannot write to the out folder") && stderr.contains("not a folder"),
        "{stderr}"
    );
    let (code, stderr) = limited(&["run", exp, "--trace", dir.path().to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("cannot write the trace") && stderr.contains("folder"),
        "{stderr}"
    );
    let (code, stderr) = limited(&["run", exp, "--trace", "/proc/amrlab/none.csv"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("cannot write the trace"), "{stderr}");
    // Refused before any run: far quicker than the experiment.
    assert!(t0.elapsed() < Duration::from_secs(3));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn an_out_folder_that_cannot_be_made_fails_before_the_first_run() {
    let (code, stderr) = limited(&[
        "run",
        "tests/data/resume/small.toml",
        "--out",
        "/proc/amrlab-out",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("cannot write to the out folder /proc/amrlab-out"),
        "{stderr}"
    );
}

mod runner_panic {
    use amrlab::tui::TuiError;
    use amrlab_engine::experiment::spec;
    use amrlab_engine::plan::registry::kind;
    use amrlab_engine::plan::{Episode, GridWorld, Plan, Planner, PlannerParams};
    use std::ops::ControlFlow;

    #[derive(Debug, Clone, PartialEq, Default, serde::Deserialize, serde::Serialize)]
    #[serde(deny_unknown_fields, default)]
    struct BoomParams {}

    struct Boom;

    impl Planner for Boom {
        fn learn(
            &mut self,
            _: &GridWorld,
            _: &mut amrlab_engine::Rng,
            _: &mut dyn FnMut(Episode) -> ControlFlow<()>,
        ) -> Plan {
            panic!("boom in the planner")
        }
    }

    impl PlannerParams for BoomParams {
        fn build(&self, _: bool) -> Box<dyn Planner> {
            Box::new(Boom)
        }
    }

    /// The scripted console fails (exit 1) when its runner panics, instead of printing the
    /// last screen as if the run had ended.
    #[test]
    fn the_scripted_console_fails_when_the_runner_panics() {
        let reg = amrlab_engine::experiment::kinds::Kinds::builtin()
            .with_planner(kind::<BoomParams>("boom", "Boom", "panics"));
        let text = "name = \"b\"\nmap = \"../../../../maps/fig1-20x20.map\"\nstart = [1, 18]\ngoal = [18, 1]\n[[planner]]\nkind = \"boom\"\n";
        let file = std::path::Path::new("tests/fuzz/corpus/experiment/boom.toml");
        let exp = spec::parse_with(&reg, file, text).unwrap();
        let script = amrlab::tui::script::parse("wait 20\n").unwrap();
        match amrlab::tui::play(exp, &script) {
            Err(e @ TuiError::Failed(_)) => {
                assert_eq!(e.exit_code(), 1);
                assert!(e.to_string().contains("boom in the planner"), "{e}");
            }
            other => panic!("expected a failure, got {other:?}"),
        }
    }
}

/// Each key in its range, the product over budget: refused before anything is allocated,
/// with the figure.
#[test]
fn experiments_over_budget_are_refused_with_the_figure() {
    let dir = tempfile::tempdir().unwrap();
    let exp = |name: &str, map: &Path, goal: u32, tail: &str| {
        let f = dir.path().join(name);
        std::fs::write(
            &f,
            format!(
                "name = \"big\"\nmap = \"{}\"\nstart = [0, 0]\ngoal = [{goal}, {goal}]\n{tail}",
                map.display()
            ),
        )
        .unwrap();
        f.to_str().unwrap().to_string()
    };
    let m512 = std::fs::canonicalize("maps/movingai/random512-10-0.map").unwrap();
    let images = exp(
        "images.toml",
        &m512,
        511,
        "[[planner]]\nkind = \"astar\"\n[execution.follow]\npx_per_cell = 100\n",
    );
    // 5.3 GB for one job: `check` passes, two jobs at once do not.
    let (code, stderr) = limited(&["check", &images]);
    assert_eq!(code, 0, "{stderr}");
    refused(
        &["run", &images, "--threads", "2"],
        &[
            "this experiment would need 10.6 GB (2 jobs at once x 5.3 GB each",
            "the limit is 8.0 GB",
            "fewer --threads",
        ],
    );
    let m1024 = dir.path().join("free1024.map");
    let rows = format!("{}\n", ".".repeat(1024)).repeat(1024);
    std::fs::write(
        &m1024,
        format!("type octile\nheight 1024\nwidth 1024\nmap\n{rows}"),
    )
    .unwrap();
    let huge = exp(
        "huge.toml",
        &m1024,
        1023,
        "[[planner]]\nkind = \"astar\"\n[execution.follow]\npx_per_cell = 100\n",
    );
    refused(
        &["check", &huge],
        &[
            ":7:2: field `execution`",
            "would need 21.1 GB (1 job at once",
        ],
    );
    let steps = exp(
        "steps.toml",
        &m512,
        511,
        "[[planner]]\nkind = \"ql\"\nmax_episodes = 1000000\n",
    );
    refused(
        &["check", &steps],
        &[
            ":5:1: field `planner`",
            "1.049e12 learning steps per run",
            "the limit is 1e10",
        ],
    );
}
