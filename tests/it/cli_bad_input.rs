//! Every malformed experiment or map file gives exit code 2 and a message naming the file,
//! the line and the field, never a panic.

use crate::common;
use common::amrlab;

/// (file in tests/data/bad, line:column it must point at, the field it must name)
const EXPERIMENTS: &[(&str, &str, &str)] = &[
    ("unknown-top-key.toml", ":6:1:", "`rusn`"),
    ("unknown-planner-key.toml", ":9:1:", "alpah"),
    ("runs-wrong-type.toml", ":5:8:", "`runs`"),
    ("runs-zero.toml", ":5:8:", "`runs`"),
    ("start-off-map.toml", ":3:9:", "`start`"),
    ("start-on-obstacle.toml", ":3:9:", "`start`"),
    ("goal-on-obstacle.toml", ":4:8:", "`goal`"),
    ("goal-negative.toml", ":4:8:", "`goal`"),
    ("goal-three-numbers.toml", ":4:8:", "`goal`"),
    ("goal-unreachable.toml", ":4:8:", "`goal`"),
    ("map-missing.toml", ":2:7:", "`map`"),
    ("map-bad-terrain.toml", ":2:7:", "bad-terrain.map:6:3:"),
    ("map-short-row.toml", ":2:7:", "short-row.map:7:5:"),
    ("planner-unknown-kind.toml", ":7:8:", "`planner.kind`"),
    ("planner-param-wrong-type.toml", ":9:1:", "`planner.alpha`"),
    ("planner-duplicate-name.toml", ":10:1:", "`planner.name`"),
    ("reference-unknown.toml", ":6:13:", "`reference`"),
    ("no-planner.toml", ":1:1:", "`planner`"),
    ("syntax-error.toml", ":4:1:", "comma"),
    ("name-missing.toml", ":1:1:", "`name`"),
    ("cell-size-negative.toml", ":6:15:", "`cell_size_m`"),
    ("astar-with-params.toml", ":8:1:", "`planner.astar`"),
];

#[test]
fn bad_experiments_exit_2_with_line_and_field() {
    assert!(EXPERIMENTS.len() >= 15);
    for (file, at, field) in EXPERIMENTS {
        let path = format!("tests/data/bad/{file}");
        for cmd in ["check", "run"] {
            let (code, stdout, stderr) = amrlab(&[cmd, &path]);
            assert_eq!(code, 2, "{cmd} {file}: exit {code}\n{stderr}");
            assert!(stdout.is_empty(), "{cmd} {file} printed results: {stdout}");
            assert!(
                stderr.contains(&format!("{path}{at}")),
                "{file}: no `{at}` in: {stderr}"
            );
            assert!(stderr.contains(field), "{file}: no `{field}` in: {stderr}");
            assert!(!stderr.contains("panicked"), "{file}: {stderr}");
        }
    }
}

#[test]
fn bad_maps_exit_2_with_line() {
    for (file, at) in [
        ("bad-terrain.map", ":6:3:"),
        ("short-row.map", ":7:5:"),
        ("map-too-few-rows.map", ":7:1:"),
        ("map-bad-height.map", ":2:"),
        ("map-no-type.map", ":1:1:"),
    ] {
        let path = format!("tests/data/bad/{file}");
        let (code, _, stderr) = amrlab(&["map", "show", &path]);
        assert_eq!(code, 2, "{file}: {stderr}");
        assert!(
            stderr.contains(&format!("{path}{at}")),
            "{file}: no `{at}` in: {stderr}"
        );
    }
}

#[test]
fn missing_experiment_file_is_bad_input() {
    let (code, _, stderr) = amrlab(&["run", "tests/data/bad/no-such-file.toml"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("no-such-file.toml") && stderr.contains("cannot read"),
        "{stderr}"
    );
}

#[test]
fn bad_cli_values_are_usage_errors() {
    let (code, _, stderr) = amrlab(&["map", "show", "maps/fig1-20x20.map", "--start", "3"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("X,Y"), "{stderr}");
    let (code, _, stderr) = amrlab(&["map", "show", "maps/fig1-20x20.map", "--goal", "3,3"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("obstacle"), "{stderr}");
    let (code, _, _) = amrlab(&["run", "experiments/fig1.toml", "--runs", "0"]);
    assert_eq!(code, 2);
}
