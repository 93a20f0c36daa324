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
    assert!(stderr.contains("wrote 24 files"), "{stderr}");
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
