//! `amrlab run` end to end: the JSON contract, the files of `--out`, and determinism.

use crate::common;
use common::amrlab;
use serde_json::Value;

/// Drop every key whose name contains `time`, and the command line: the only values
/// allowed to differ.
fn strip_time(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|k, _| !k.contains("time") && k != "command_line");
            m.values_mut().for_each(strip_time);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_time),
        _ => {}
    }
}

fn json_run(extra: &[&str]) -> Value {
    let mut args = vec![
        "run",
        "experiments/fig1.toml",
        "--runs",
        "3",
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = amrlab(&args);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(&stdout).expect("stdout is one JSON object")
}

#[test]
fn json_contract() {
    let v = json_run(&[]);
    assert_eq!(v["experiment"], "fig1");
    assert_eq!(v["seed"], 1);
    assert_eq!(v["runs"], 3);
    let planners = v["planners"].as_array().unwrap();
    assert_eq!(planners.len(), 2);
    assert_eq!(planners[0]["name"], "QL");
    assert_eq!(planners[0]["kind"], "ql");
    assert_eq!(planners[1]["kind"], "astar");
    for p in planners {
        let planning = &p["planning"];
        assert!(planning["success_rate"].is_number());
        for key in ["path_length", "planning_time_s", "episodes", "turns"] {
            for s in ["mean", "std", "min", "max"] {
                assert!(planning[key][s].is_number(), "{key}.{s} in {planning}");
            }
        }
    }
    // A* is the optimum: its length is the experiment's optimal length.
    let opt = v["optimal_length"].as_f64().unwrap();
    assert!(
        (planners[1]["planning"]["path_length"]["mean"]
            .as_f64()
            .unwrap()
            - opt)
            .abs()
            < 1e-9
    );
    assert!(
        planners[0]["planning"]["path_length"]["min"]
            .as_f64()
            .unwrap()
            >= opt - 1e-9
    );
}

#[test]
fn same_seed_same_results_any_thread_count() {
    let mut a = json_run(&["--threads", "1"]);
    let mut b = json_run(&["--threads", "2"]);
    let mut c = json_run(&["--threads", "2"]);
    strip_time(&mut a);
    strip_time(&mut b);
    strip_time(&mut c);
    assert_eq!(a, b);
    assert_eq!(b, c);
    let mut d = json_run(&["--seed", "2"]);
    strip_time(&mut d);
    assert_ne!(a, d, "another seed gives other runs");
}

#[test]
fn out_takes_a_folder_relative_to_the_working_directory() {
    // `--out results`, as a user types it.
    let dir = tempfile::tempdir().unwrap();
    let exp = std::fs::canonicalize("experiments/fig1.toml").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .current_dir(dir.path())
        .args(["run", exp.to_str().unwrap(), "--runs", "2", "--out", "res"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let mut names: Vec<String> = std::fs::read_dir(dir.path().join("res"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".amrlab-lock",
            "curves.csv",
            "experiment.toml",
            "index.json",
            "map.map",
            "maps",
            "paths.csv",
            "replay.jsonl",
            "results.csv",
            "results.json",
            "runs.jsonl"
        ]
    );
}

#[test]
fn out_writes_csv_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let (code, stdout, stderr) = amrlab(&[
        "run",
        "experiments/fig1.toml",
        "--runs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("Planning time (CPU ms of learning)")
            && stdout.contains("Path length")
            && stdout.contains("Success rate")
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "experiment,seed,planner,kind,run,learning_seed,planning_success,path_length,planning_time_s,decision_time_s,episodes,turns,planning_collisions,planning_failure,execution_success,time_taken_s,distance_m,distance_px,mean_deviation_m,max_deviation_m,min_clearance_m,execution_collisions,ticks,avoid_ticks,decisions_normal,decisions_escape,decisions_distortion,decisions_optimization,decisions_wait,execution_decision_wall_time_s,execution_wall_time_s,execution_failure"
    );
    assert_eq!(lines.count(), 4, "2 planners x 2 runs");
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let runs: usize = json["planners"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["runs"].as_array().unwrap().len())
        .sum();
    assert_eq!(runs, 4);
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(
        leftovers.len(),
        11,
        "the run log, the replay, the five results files, the index, the experiment and its map, the lock, no temporary files: {leftovers:?}"
    );
    let map = std::fs::read_to_string(out.join("map.map")).unwrap();
    assert_eq!(
        amrlab_engine::grid::parse_map(&map).unwrap(),
        amrlab_engine::grid::read_map(std::path::Path::new("maps/fig1-20x20.map")).unwrap(),
        "map.map is the grid the planners saw"
    );
}

#[test]
fn csv_on_stdout_matches_the_file_form() {
    let (code, stdout, _) = amrlab(&[
        "run",
        "experiments/fig1.toml",
        "--runs",
        "1",
        "--format",
        "csv",
    ]);
    assert_eq!(code, 0);
    assert!(stdout.starts_with("experiment,seed,planner,kind,run,learning_seed,planning_success"));
    assert_eq!(stdout.lines().count(), 3);
}

#[test]
fn dynamic_map_with_execution_is_deterministic() {
    let run = |threads: &str| {
        let (code, stdout, stderr) = amrlab(&[
            "run",
            "experiments/paper-dynamic.toml",
            "--runs",
            "3",
            "--format",
            "json",
            "--threads",
            threads,
        ]);
        assert_eq!(code, 0, "{stderr}");
        let mut v: Value = serde_json::from_str(&stdout).unwrap();
        strip_time(&mut v);
        v
    };
    let a = run("1");
    assert_eq!(a, run("2"));
    assert_eq!(a["dynamic"], true);
    let doql = &a["planners"][1];
    assert_eq!(doql["name"], "DOQL");
    assert!(
        doql["execution"]["distance_m"]["mean"].is_number(),
        "{doql}"
    );
    assert!(
        doql["execution"]["min_clearance_m"]["min"].is_number(),
        "{doql}"
    );
}

/// The paper experiments' files: execution columns in the CSV, runs from 1, the version,
/// the hashes and the paper's values in the JSON, and no execution value reported as 0
/// that was not measured.
#[test]
fn paper_experiments_write_tidy_files_with_the_paper_beside() {
    for (file, table) in [
        ("experiments/paper-static.toml", 6),
        ("experiments/paper-dynamic.toml", 13),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("res");
        let (code, stdout, stderr) =
            amrlab(&["run", file, "--runs", "2", "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{stderr}");
        assert!(
            stdout.contains(&format!("[paper Table {table}]")),
            "{stdout}"
        );
        assert!(!stdout.contains("seed Table"), "{stdout}");
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        let mut rd = csv::Reader::from_reader(csv.as_bytes());
        let header = rd.headers().unwrap().clone();
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let rows: Vec<csv::StringRecord> = rd.records().map(Result::unwrap).collect();
        assert_eq!(&rows[0][col("run")], "1", "runs count from 1");
        for r in &rows {
            assert!(!r[col("execution_success")].is_empty(), "{r:?}");
            if &r[col("execution_success")] == "true" {
                assert!(r[col("time_taken_s")].parse::<f64>().unwrap() > 0.0);
                assert!(r[col("distance_m")].parse::<f64>().unwrap() > 0.0);
            }
        }
        let json: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap())
                .unwrap();
        assert_eq!(json["amrlab_version"], env!("CARGO_PKG_VERSION"));
        let sha = json["map_sha256"].as_str().unwrap();
        assert_eq!(sha.len(), 64);
        assert_eq!(json["map"]["sha256"], sha);
        let prov = &json["provenance"];
        assert_eq!(prov["fingerprint"].as_str().unwrap().len(), 32);
        assert_eq!(prov["command_line"][1], "run");
        let ql = &json["planners"][0];
        assert_eq!(ql["runs"][0]["run"], 1);
        assert_eq!(
            ql["params"]["alpha"], 0.1,
            "resolved parameters: {}",
            ql["params"]
        );
        let paper = &ql["paper"]["execution"]["time_taken_s"];
        assert_eq!(paper["table"], table);
        assert!(paper["value"].as_f64().unwrap() > 100.0, "{paper}");
        assert!(paper["improvement_pct"].is_number());
    }
}

/// An execution that did not drive measures nothing: nulls in JSON, empty in CSV, `n/a`
/// in the tables, never 0.
#[test]
fn executions_that_did_not_drive_are_not_zeros() {
    let dir = tempfile::tempdir().unwrap();
    let exp = dir.path().join("wall.toml");
    // QL with 1 episode of 1 step cannot reach the goal: no plan, so no execution.
    let text = std::fs::read_to_string("experiments/fig1.toml")
        .unwrap()
        .replace("../maps/", &format!("{}/maps/", env!("CARGO_MANIFEST_DIR")))
        .replace(
            "kind = \"ql\"",
            "kind = \"ql\"\nmax_episodes = 1\nmax_steps = 1",
        );
    std::fs::write(&exp, format!("{text}\n[execution]\n")).unwrap();
    let (code, stdout, stderr) = amrlab(&["run", exp.to_str().unwrap(), "--runs", "1"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("Failed executions (1 of 2 runs)"),
        "{stdout}"
    );
    assert!(stdout.contains("QL run 1: no plan"), "{stdout}");
    let (_, csv, _) = amrlab(&[
        "run",
        exp.to_str().unwrap(),
        "--runs",
        "1",
        "--format",
        "csv",
    ]);
    let mut rd = csv::Reader::from_reader(csv.as_bytes());
    let header = rd.headers().unwrap().clone();
    let ql = rd.records().next().unwrap().unwrap();
    for key in [
        "path_length",
        "time_taken_s",
        "distance_m",
        "mean_deviation_m",
    ] {
        let i = header.iter().position(|h| h == key).unwrap();
        assert_eq!(&ql[i], "", "{key} was not measured");
    }
    let (_, json, _) = amrlab(&[
        "run",
        exp.to_str().unwrap(),
        "--runs",
        "1",
        "--format",
        "json",
    ]);
    let v: Value = serde_json::from_str(&json).unwrap();
    let e = &v["planners"][0]["runs"][0]["execution"];
    assert!(
        e["time_taken_s"].is_null() && e["distance_m"].is_null(),
        "{e}"
    );
    // Every run is counted as executed; none of them drove.
    assert_eq!(v["planners"][0]["execution"]["executed"], 1);
    assert_eq!(v["planners"][0]["execution"]["drove"], 0);
    assert!(v["planners"][0]["execution"]["time_taken_s"]["mean"].is_null());
}

#[test]
fn a_bad_port_is_bad_input_before_any_planning() {
    let (code, stdout, stderr) = amrlab(&[
        "run",
        "experiments/paper-static.toml",
        "--port",
        "/dev/nonexistent-amrlab",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stdout.is_empty(), "nothing planned: {stdout}");
    assert!(
        stderr.contains("--port /dev/nonexistent-amrlab"),
        "{stderr}"
    );
    assert!(stderr.contains("amrlab ports"), "{stderr}");
}
