//! The scenario runner on the bundled Moving AI files: A* must match every stored optimum
//! (all rows of the small maps, evenly spaced samples of the 512x512 ones; the full check
//! is `cargo run --release --example scen_check`).

use crate::common;
use amrlab_engine::experiment::scen::{
    ScenOptions, ScenPlanner, ScenReport, run_problems, run_scenario,
};
use amrlab_engine::grid::{Selection, read_scen};
use common::amrlab;
use std::path::{Path, PathBuf};

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("maps/movingai")
        .join(name)
}

fn opts(planner: ScenPlanner, selection: Selection, seed: u64) -> ScenOptions {
    ScenOptions {
        selection,
        seed,
        ..ScenOptions::new(planner)
    }
}

fn assert_all_optimal(r: &ScenReport, problems: usize) {
    assert_eq!(r.problems, problems, "{}", r.table());
    assert_eq!(r.solved, problems, "{}", r.table());
    assert_eq!(r.mismatches, 0, "{}", r.table());
    assert!(r.mismatch_list.is_empty());
    let ratio = r.mean_length_ratio.expect("solved problems have a ratio");
    assert!((ratio - 1.0).abs() < 1e-6, "{ratio}");
}

#[test]
fn astar_matches_every_arena_problem() {
    let mut calls = 0;
    let r = run_scenario(
        &bundled("arena.map.scen"),
        &opts(ScenPlanner::astar(), Selection::All, 0),
        &mut |done, total| {
            calls += 1;
            assert_eq!((done, total), (calls, 160));
        },
    )
    .unwrap();
    assert_all_optimal(&r, 160);
    assert_eq!(calls, 160);
}

#[test]
fn astar_matches_every_arena2_problem() {
    let r = run_scenario(
        &bundled("arena2.map.scen"),
        &opts(ScenPlanner::astar(), Selection::All, 0),
        &mut |_, _| {},
    )
    .unwrap();
    assert_all_optimal(&r, 910);
}

/// 100 evenly spaced rows, plus every start == goal row (length 0, ratio 1).
fn astar_sample_of(name: &str, rows: usize, same_cell_rows: usize) {
    let path = bundled(name);
    let scen = read_scen(&path).unwrap();
    assert_eq!(scen.problems.len(), rows);
    let grid = scen.load_map().unwrap();
    let mut indices: Vec<usize> = (0..100).map(|k| k * rows / 100).collect();
    let same: Vec<usize> = (0..rows)
        .filter(|&i| scen.problems[i].start == scen.problems[i].goal)
        .collect();
    assert_eq!(same.len(), same_cell_rows, "{name}");
    indices.extend(&same);
    let r = run_problems(
        name,
        &scen,
        grid,
        &indices,
        ScenPlanner::astar(),
        0,
        &mut |_, _| {},
    );
    assert_all_optimal(&r, 100 + same_cell_rows);
}

#[test]
fn astar_matches_a_sample_of_8room() {
    astar_sample_of("8room_000.map.scen", 2140, 1);
}

#[test]
fn astar_matches_a_sample_of_random512() {
    astar_sample_of("random512-10-0.map.scen", 1780, 3);
}

#[test]
fn astar_matches_a_sample_of_berlin_crlf() {
    astar_sample_of("Berlin_0_512.map.scen", 1870, 0);
}

#[test]
fn json_has_exactly_the_contract_keys() {
    let r = run_scenario(
        &bundled("arena.map.scen"),
        &opts(ScenPlanner::astar(), Selection::First(5), 0),
        &mut |_, _| {},
    )
    .unwrap();
    let v = serde_json::to_value(&r).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "astar_mean_time_us",
            "free_cells",
            "map_height",
            "map_width",
            "max_length_ratio",
            "mean_length_ratio",
            "mean_time_us",
            "mismatches",
            "planner",
            "problems",
            "scenario",
            "solved",
            "time_ratio_to_astar"
        ]
    );
    assert_eq!(v["planner"], "astar");
    assert_eq!(v["problems"], 5);
    assert!(v["scenario"].as_str().unwrap().ends_with("arena.map.scen"));
}

#[test]
fn ql_is_seeded_per_problem_and_never_beats_the_optimum() {
    let run = |seed| {
        run_scenario(
            &bundled("arena.map.scen"),
            &opts(ScenPlanner::of("ql").unwrap(), Selection::First(4), seed),
            &mut |_, _| {},
        )
        .unwrap()
    };
    let (a, b) = (run(7), run(7));
    assert_eq!(a.problems, 4);
    assert!(a.solved >= 1, "{}", a.table());
    // Identical apart from time.
    assert_eq!(
        (
            a.solved,
            a.mismatches,
            a.mean_length_ratio,
            &a.mismatch_list
        ),
        (
            b.solved,
            b.mismatches,
            b.mean_length_ratio,
            &b.mismatch_list
        )
    );
    assert!(a.mean_length_ratio.unwrap() >= 1.0 - 1e-9);
    assert!(a.mismatch_list.iter().all(|m| m.found > m.optimal));
    // A problem gets the same result alone as in the file (its own RNG stream).
    let scen = read_scen(&bundled("arena.map.scen")).unwrap();
    let grid = scen.load_map().unwrap();
    let alone = run_problems(
        "x",
        &scen,
        grid,
        &[3],
        ScenPlanner::of("ql").unwrap(),
        7,
        &mut |_, _| {},
    );
    let in_file = a.mismatch_list.iter().filter(|m| m.index == 3).count();
    assert_eq!(alone.mismatch_list.len(), in_file);
}

#[test]
fn table_lists_the_first_mismatches() {
    let r = run_scenario(
        &bundled("arena.map.scen"),
        &opts(ScenPlanner::astar(), Selection::First(2), 0),
        &mut |_, _| {},
    )
    .unwrap();
    let t = r.table();
    let value = |key: &str| {
        let line = t.lines().find(|l| l.starts_with(key)).unwrap_or_default();
        line.split_whitespace()
            .last()
            .unwrap_or_default()
            .to_string()
    };
    assert_eq!(
        (value("problems"), value("mismatches")),
        ("2".into(), "0".into()),
        "{t}"
    );
    assert!(!t.contains("first"), "{t}");
    let mut bad = r.clone();
    bad.mismatch_list = (0..12)
        .map(|i| amrlab_engine::experiment::scen::Mismatch {
            index: i,
            found: 2.5,
            optimal: 2.0,
        })
        .collect();
    bad.mismatches = 12;
    let t = bad.table();
    assert!(t.contains("first 10 of 12 mismatches"), "{t}");
    assert_eq!(t.matches("2.50000").count(), 10, "{t}");
}

#[test]
fn a_missing_file_is_an_error_not_a_panic() {
    let e = run_scenario(
        Path::new("no/such.scen"),
        &ScenOptions::new(ScenPlanner::astar()),
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("no/such.scen"), "{e}");
}

#[test]
fn a_sample_spans_every_bucket_and_limit_takes_the_shortest() {
    let path = bundled("arena2.map.scen");
    let sample = run_scenario(
        &path,
        &opts(ScenPlanner::astar(), Selection::Sample(16), 0),
        &mut |_, _| {},
    )
    .unwrap();
    let first = run_scenario(
        &path,
        &opts(ScenPlanner::astar(), Selection::First(16), 0),
        &mut |_, _| {},
    )
    .unwrap();
    assert_all_optimal(&sample, 16);
    assert_all_optimal(&first, 16);
    let buckets = |r: &ScenReport| r.rows.iter().map(|p| p.bucket).collect::<Vec<_>>();
    let (bs, bf) = (buckets(&sample), buckets(&first));
    // arena2's buckets run 0 ..= 90; its first 16 rows are all in bucket 0 and 1.
    assert_eq!((bs[0], *bs.last().unwrap()), (0, 90), "{bs:?}");
    assert!(bs.windows(2).all(|w| w[0] <= w[1]));
    assert!(bf.iter().all(|&b| b <= 1), "{bf:?}");
    let longest = |r: &ScenReport| r.rows.iter().map(|p| p.optimum).fold(0.0, f64::max);
    assert!(longest(&sample) > 10.0 * longest(&first));
    assert_eq!(sample.rows.last().map(|p| p.index), Some(909));
}

#[test]
fn csv_has_one_row_per_problem() {
    let r = run_scenario(
        &bundled("arena.map.scen"),
        &opts(ScenPlanner::of("dmmtql").unwrap(), Selection::Sample(5), 1),
        &mut |_, _| {},
    )
    .unwrap();
    let mut out = Vec::new();
    r.write_csv(&mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "index,bucket,start_x,start_y,goal_x,goal_y,optimum,length,ratio,time_us,\
             astar_time_us,solved"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 5);
    for (row, p) in rows.iter().zip(&r.rows) {
        assert_eq!(row.len(), 12);
        assert_eq!(row[0], p.index.to_string());
        assert_eq!(row[11], "true");
        let (opt, len, ratio): (f64, f64, f64) = (
            row[6].parse().unwrap(),
            row[7].parse().unwrap(),
            row[8].parse().unwrap(),
        );
        assert!(
            len >= opt - 1e-4 && (ratio - len / opt).abs() < 1e-9,
            "{row:?}"
        );
        assert!(row[9].parse::<f64>().unwrap() > 0.0);
    }
    // An empty run still has its header.
    let mut none = r.clone();
    none.rows.clear();
    let mut out = Vec::new();
    none.write_csv(&mut out).unwrap();
    assert_eq!(String::from_utf8(out).unwrap().lines().count(), 1);
}

#[test]
fn the_map_can_live_elsewhere() {
    // The scenario names `arena.map`; copy only the .scen to a folder without it.
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("arena.map.scen");
    std::fs::copy(bundled("arena.map.scen"), &scen).unwrap();
    let beside = ScenOptions {
        selection: Selection::First(3),
        ..ScenOptions::new(ScenPlanner::astar())
    };
    let e = run_scenario(&scen, &beside, &mut |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("arena.map"), "{e}");
    let elsewhere = ScenOptions {
        map: Some(bundled("arena.map")),
        ..beside
    };
    let r = run_scenario(&scen, &elsewhere, &mut |_, _| {}).unwrap();
    assert_all_optimal(&r, 3);
    // A map of another size is refused with both sizes named.
    let wrong = ScenOptions {
        map: Some(bundled("arena2.map")),
        ..elsewhere
    };
    let e = run_scenario(&scen, &wrong, &mut |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("281x209"), "{e}");
}

#[test]
fn the_command_samples_writes_csv_and_refuses_bad_options() {
    let (code, out, err) = amrlab(&[
        "scen",
        "maps/movingai/arena2.map.scen",
        "--sample",
        "4",
        "--format",
        "csv",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 5, "{out}");
    assert!(lines[0].starts_with("index,bucket,"), "{out}");
    // Rows 0, 303, 606 and 909 of 910: the first and last included.
    let index: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(index, ["0", "303", "606", "909"]);
    // --limit and --sample together: a usage error, exit 2.
    let (code, _, err) = amrlab(&[
        "scen",
        "maps/movingai/arena2.map.scen",
        "--sample",
        "4",
        "--limit",
        "4",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--limit") && err.contains("--sample"), "{err}");
    // A map that does not exist: bad input, exit 2, named.
    let (code, _, err) = amrlab(&[
        "scen",
        "maps/movingai/arena2.map.scen",
        "--map",
        "no/such.map",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no/such.map"), "{err}");
}
