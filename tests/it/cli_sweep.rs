//! Sweeps: `--seeds` (tables per seed and pooled), `--shard I/N` and `amrlab merge`. The
//! merged shards give the files of the single run, timing values aside (they differ
//! between any two runs; see tests/mask).

use crate::common;
use crate::mask;

use common::amrlab;
use std::path::Path;

const EXP: &str = "experiments/fig1.toml";

fn run_into(dir: &Path, extra: &[&str]) -> String {
    let mut args = vec!["run", EXP, "--runs", "2", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = amrlab(&args);
    assert_eq!(code, 0, "{args:?}: {stderr}");
    stdout
}

#[test]
fn three_shards_merged_equal_the_single_run() {
    let tmp = tempfile::tempdir().unwrap();
    let single = tmp.path().join("single");
    let stdout = run_into(&single, &["--seeds", "1..3"]);
    for h in [
        "== seed 1 ==",
        "== seed 2 ==",
        "== seed 3 ==",
        "== pooled over seeds 1, 2, 3 (6 runs per planner) ==",
    ] {
        assert!(stdout.contains(h), "no `{h}` in:\n{stdout}");
    }
    let want = mask::results_under(&single);
    let names: Vec<&str> = want.iter().map(|(p, _)| p.as_str()).collect();
    assert_eq!(
        names,
        [
            "pooled/results.csv",
            "pooled/results.json",
            "seed-1/results.csv",
            "seed-1/results.json",
            "seed-2/results.csv",
            "seed-2/results.json",
            "seed-3/results.csv",
            "seed-3/results.json"
        ]
    );
    let mut shards = Vec::new();
    for i in 1..=3 {
        let d = tmp.path().join(format!("shard{i}"));
        let stdout = run_into(&d, &["--seeds", "1..3", "--shard", &format!("{i}/3")]);
        assert!(
            stdout.contains(&format!("SHARD {i}/3: 4 of the 4 runs")),
            "{stdout}"
        );
        assert!(!d.join("results.json").exists() && !d.join("pooled").exists());
        shards.push(d.to_str().unwrap().to_string());
    }
    let merged = tmp.path().join("merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let (code, stdout, stderr) = amrlab(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.is_empty(), "merge is quiet unless asked: {stdout}");
    assert!(stderr.contains("wrote 25 files"), "{stderr}");
    args.extend(["--format", "table"]);
    let (code, stdout, stderr) = amrlab(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("already complete"), "{stderr}");
    assert!(stdout.contains("== pooled over seeds 1, 2, 3"), "{stdout}");
    mask::assert_same(&mask::results_under(&merged), &want, "merged vs single");

    // The pooled results count every seed's runs; each seed's are a plain run of it.
    let pooled: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(single.join("pooled/results.json")).unwrap())
            .unwrap();
    assert_eq!(pooled["seeds"], serde_json::json!([1, 2, 3]));
    assert_eq!(pooled["runs"], 6);
    assert_eq!(pooled["planners"][0]["runs"].as_array().unwrap().len(), 6);
    let plain = tmp.path().join("plain");
    run_into(&plain, &["--seed", "2"]);
    // The same results of another experiment as run: only the fingerprint differs.
    let unprinted = |v: Vec<(String, String)>| -> Vec<(String, String)> {
        v.into_iter()
            .map(|(p, t)| {
                let t: Vec<&str> = t
                    .lines()
                    .filter(|l| !l.contains("\"fingerprint\""))
                    .collect();
                (p, t.join("\n"))
            })
            .collect()
    };
    let seed2 = unprinted(mask::results_under(&single.join("seed-2")));
    mask::assert_same(
        &unprinted(mask::results_under(&plain)),
        &seed2,
        "seed 2 of the sweep vs --seed 2",
    );

    // A shard missing: refused, naming what is missing.
    let (code, _, stderr) = amrlab(&[
        "merge",
        &shards[0],
        &shards[2],
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("4 of 12 runs are missing"), "{stderr}");
    // A shard given twice: refused.
    let (code, _, stderr) = amrlab(&[
        "merge",
        &shards[0],
        &shards[0],
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("is in both"), "{stderr}");
}

#[test]
fn merge_refuses_runs_of_another_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    run_into(&a, &["--seeds", "1..2", "--shard", "1/2"]);
    run_into(&b, &["--seeds", "1..3", "--shard", "2/2"]);
    let (code, _, stderr) = amrlab(&[
        "merge",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        tmp.path().join("m").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("not of the same sweep") && stderr.contains("seeds"),
        "{stderr}"
    );
}

#[test]
fn sweep_options_are_checked_before_anything_runs() {
    for (args, want) in [
        (vec!["--seeds", "3..1"], "expected a range"),
        (
            vec!["--seeds", "1..2", "--seed", "4"],
            "cannot be used with",
        ),
        (vec!["--shard", "4/3"], "expected I/N"),
        (vec!["--shard", "1/3"], "give it --out DIR"),
        (vec!["--runs", "4294967295"], "4294967295"),
        (vec!["--threads", "100000"], "100000"),
        (
            vec!["--runs", "100000", "--seeds", "1..2"],
            "more than 100000 runs",
        ),
    ] {
        let mut all = vec!["run", EXP];
        all.extend(args.iter().copied());
        let (code, stdout, stderr) = amrlab(&all);
        assert_eq!(code, 2, "{all:?}: {stderr}");
        assert!(stdout.is_empty(), "{all:?}");
        assert!(stderr.contains(want), "{all:?}: {stderr}");
    }
}

/// The rows of a CSV as maps of column to value.
fn rows(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|row| {
            head.iter()
                .cloned()
                .zip(row.unwrap().iter().map(str::to_string))
                .collect()
        })
        .collect()
}

#[test]
fn pooled_rows_keep_their_seed_and_run() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("s");
    run_into(&d, &["--seeds", "1..4"]);
    let pooled = rows(&std::fs::read_to_string(d.join("pooled/results.csv")).unwrap());
    for planner in ["QL", "A*"] {
        let mut seen: Vec<(u64, u32)> = pooled
            .iter()
            .filter(|r| r["planner"] == planner)
            .map(|r| (r["seed"].parse().unwrap(), r["run"].parse().unwrap()))
            .collect();
        seen.sort();
        let want: Vec<(u64, u32)> = (1..=4).flat_map(|s| (1..=2).map(move |r| (s, r))).collect();
        assert_eq!(seen, want, "{planner}");
    }
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("index.json")).unwrap()).unwrap();
    let folders: Vec<&str> = index["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["folder"].as_str().unwrap())
        .collect();
    assert_eq!(folders, ["seed-1", "seed-2", "seed-3", "seed-4", "pooled"]);
    assert_eq!(index["results"][4]["pooled"], true);
}

#[test]
fn a_parameter_sweep_writes_a_folder_per_variant_and_shards_merge_to_it() {
    let tmp = tempfile::tempdir().unwrap();
    let single = tmp.path().join("single");
    let set = ["--set", "planner.QL.alpha=0.1,0.5", "--seeds", "1..2"];
    let stdout = run_into(&single, &set);
    assert!(
        stdout.contains("== variant 2 (planner.QL.alpha = 0.5), pooled over seeds 1, 2"),
        "{stdout}"
    );
    for v in ["variant-1", "variant-2"] {
        for sub in ["seed-1", "seed-2", "pooled"] {
            assert!(
                single.join(v).join(sub).join("results.json").is_file(),
                "{v}/{sub}"
            );
        }
    }
    let sweep = rows(&std::fs::read_to_string(single.join("sweep.csv")).unwrap());
    assert_eq!(
        sweep.len(),
        2 * 2 * 2 * 2,
        "variants x seeds x runs x planners"
    );
    let mut alphas: Vec<&str> = sweep.iter().map(|r| r["alpha"].as_str()).collect();
    alphas.dedup();
    assert_eq!(alphas, ["0.1", "0.5"]);
    // The swept value reaches the planner. (On this map QL's greedy route and episode
    // count do not move with alpha: with no exploration and a zero table, the order of
    // the Q-values does not depend on the step size. A budget does move them.)
    let (code, stdout, stderr) = amrlab(&[
        "run",
        EXP,
        "--runs",
        "2",
        "--set",
        "planner.QL.max_episodes=2000,100",
        "--format",
        "csv",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let budget = rows(&stdout);
    let of = |v: &str, planner: &str| -> Vec<String> {
        budget
            .iter()
            .filter(|r| r["max_episodes"] == v && r["planner"] == planner)
            .map(|r| r["episodes"].clone())
            .collect()
    };
    assert_eq!(of("100", "QL"), ["100", "100"]);
    assert_ne!(of("2000", "QL"), of("100", "QL"));
    assert_eq!(
        of("2000", "A*"),
        of("100", "A*"),
        "A* has no such key: unchanged"
    );
    let v2: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(single.join("variant-2/pooled/results.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(v2["sweep"]["values"]["planner.QL.alpha"], 0.5);
    assert_eq!(v2["planners"][0]["params"]["alpha"], 0.5);

    // Sharded by 2 and merged: the same files.
    let mut shards = Vec::new();
    for i in 1..=2 {
        let d = tmp.path().join(format!("shard{i}"));
        let mut extra = set.to_vec();
        let sh = format!("{i}/2");
        extra.extend(["--shard", &sh]);
        run_into(&d, &extra);
        shards.push(d);
    }
    let merged = tmp.path().join("merged");
    let (code, _, stderr) = amrlab(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let csv_of = |d: &Path| mask::csv(&std::fs::read_to_string(d.join("sweep.csv")).unwrap());
    assert_eq!(csv_of(&merged), csv_of(&single));
    mask::assert_same(
        &mask::results_under(&merged),
        &mask::results_under(&single),
        "merged",
    );

    // The same sweep from a [sweep] table in the file: the same results.
    let exp = tmp.path().join("swept.toml");
    let text = std::fs::read_to_string(EXP).unwrap().replace(
        "../maps/",
        &format!("{}/maps/", std::env::current_dir().unwrap().display()),
    );
    std::fs::write(
        &exp,
        format!("{text}\n[sweep]\nseeds = \"1..2\"\n\"planner.QL.alpha\" = [0.1, 0.5]\n"),
    )
    .unwrap();
    let table = tmp.path().join("table");
    let (code, _, stderr) = amrlab(&[
        "run",
        exp.to_str().unwrap(),
        "--runs",
        "2",
        "--out",
        table.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(csv_of(&table), csv_of(&single));
}

#[test]
fn a_bad_sweep_key_is_refused_before_anything_runs() {
    for (set, want) in [
        ("planner.QL.alpah=0.1,0.2", "did you mean `alpha`"),
        ("planner.XX.alpha=0.1", "no planner is named `XX`"),
        ("planner.QL.alpha=7,0.1", "alpha"),
        ("runs=1,2", "cannot be swept"),
    ] {
        let (code, stdout, stderr) = amrlab(&["run", EXP, "--runs", "1", "--set", set]);
        assert_eq!(code, 2, "{set}: {stderr}");
        assert!(stdout.is_empty(), "{set}");
        assert!(stderr.contains(want), "{set}: {stderr}");
    }
}
