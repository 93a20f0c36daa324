//! `amrlab replay` end to end: an out folder written by `amrlab run --out` (and by
//! shards merged) replayed through the binary, a run picked, ticks scrubbed, two planners
//! compared; its errors name what is there. The screens themselves are snapshotted over a
//! fixture recording (`tui_snapshots`).

use super::common::amrlab;
use std::path::Path;

fn run_out(dir: &Path, extra: &[&str]) {
    let d = dir.display().to_string();
    let mut args = vec![
        "run",
        "experiments/paper-dynamic.toml",
        "--runs",
        "2",
        "--out",
        &d,
    ];
    args.extend(extra);
    let (code, _, err) = amrlab(&args);
    assert_eq!(code, 0, "{err}");
}

/// Play `keys` on the replay of `dir` with `options`; the last screen as text.
fn replay(dir: &Path, options: &[&str], keys: &str) -> (i32, String, String) {
    let tmp = tempfile::tempdir().unwrap();
    let script = tmp.path().join("keys.txt");
    let out = tmp.path().join("screen.txt");
    std::fs::write(&script, format!("size 120x35\n{keys}")).unwrap();
    let d = dir.display().to_string();
    let (s, o) = (script.display().to_string(), out.display().to_string());
    let mut args = vec!["replay", d.as_str()];
    args.extend(options);
    args.extend(["--script", s.as_str(), "--screen-dump", o.as_str()]);
    let (code, _, err) = amrlab(&args);
    (code, std::fs::read_to_string(&out).unwrap_or_default(), err)
}

#[test]
fn a_run_folder_replays_picked_scrubbed_and_compared() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("pd");
    run_out(&d, &[]);
    let (code, screen, err) = replay(&d, &["--planner", "DOQL", "--run", "2", "--tick", "40"], "");
    assert_eq!(code, 0, "{err}");
    assert!(
        screen.contains("DOQL run 2 · seed 1 · t 2.00 s"),
        "{screen}"
    );
    assert!(screen.contains("tick 40/"), "{screen}");
    // One second on is 20 ticks of 50 ms; `c` puts QL's run 2 beside it, at the same tick.
    let (_, screen, _) = replay(
        &d,
        &["--planner", "DOQL", "--run", "2", "--tick", "40"],
        "]\nc\n",
    );
    assert!(screen.contains("DOQL run 2 · seed 1"), "{screen}");
    assert!(screen.contains("QL run 2 · seed 1"), "{screen}");
    assert!(
        screen.contains("tick 0/"),
        "a new comparison starts at its first tick: {screen}"
    );
    let (_, screen, _) = replay(&d, &["--compare", "DOQL"], "]\n]\n");
    assert!(screen.contains("QL run 1 · seed 1 · t 2.00 s"), "{screen}");
    assert!(
        screen.contains("DOQL run 1 · seed 1 · t 2.00 s"),
        "{screen}"
    );
    // Playing: `wait N` plays N ticks; it stops at the end.
    let (_, screen, _) = replay(&d, &[], "space\nwait 100000\n");
    assert!(
        screen.contains("‖ paused") && screen.contains("(end)"),
        "{screen}"
    );
}

#[test]
fn replay_errors_say_what_is_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("pd");
    run_out(&d, &[]);
    for (options, says) in [
        (
            &["--planner", "DQL"][..],
            "no planner `DQL` in the recording; it has QL, DOQL",
        ),
        (
            &["--run", "9"][..],
            "run 9 of QL is not recorded (seed 1: runs 1..=2)",
        ),
        (
            &["--seed", "7"][..],
            "no run of seed 7 is recorded; the seeds are 1",
        ),
        (
            &["--compare", "QL"][..],
            "--compare QL: the run shown is QL's",
        ),
    ] {
        let (code, _, err) = replay(&d, options, "");
        assert_eq!(code, 2, "{options:?}: {err}");
        assert!(err.contains(says), "{options:?}: {err}");
    }
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let (code, _, err) = replay(&empty, &[], "");
    assert_eq!(code, 2);
    assert!(err.contains("holds no replay.jsonl"), "{err}");
    let (code, _, err) = replay(&d, &[], "runs 3\n");
    assert_eq!(code, 2);
    assert!(err.contains("cannot set `runs`"), "{err}");
}

/// A sweep's seed folder replays that seed; shards merged give the single run's bytes.
#[test]
fn sweeps_and_shards_replay_the_same_recording() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    run_out(&whole, &["--seeds", "1..2"]);
    let (code, screen, err) = replay(&whole.join("seed-2"), &[], "");
    assert_eq!(code, 0, "{err}");
    assert!(screen.contains("QL run 1 · seed 2"), "{screen}");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    run_out(&a, &["--seeds", "1..2", "--shard", "1/2"]);
    run_out(&b, &["--seeds", "1..2", "--shard", "2/2"]);
    let merged = tmp.path().join("merged");
    let (code, _, err) = amrlab(&[
        "merge",
        &b.display().to_string(),
        &a.display().to_string(),
        "--out",
        &merged.display().to_string(),
    ]);
    assert_eq!(code, 0, "{err}");
    let bytes = |d: &Path| std::fs::read(d.join("replay.jsonl")).expect("a recording");
    assert_eq!(
        bytes(&merged),
        bytes(&whole),
        "merged shards record what one run records"
    );
    // Four threads finish runs in another order: the finished file is the same.
    let threads = tmp.path().join("threads");
    run_out(&threads, &["--seeds", "1..2", "--threads", "4"]);
    assert_eq!(bytes(&threads), bytes(&whole));
}

#[test]
fn an_svg_screen_dump_is_a_picture_of_the_screen() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("pd");
    run_out(&d, &[]);
    let svg = tmp.path().join("screen.svg");
    let (code, _, err) = amrlab(&[
        "replay",
        &d.display().to_string(),
        "--tick",
        "30",
        "--screen-dump",
        &svg.display().to_string(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
        "{text}"
    );
    assert!(
        text.contains(">QL</tspan>") || text.contains("QL run 1"),
        "{text}"
    );
}
