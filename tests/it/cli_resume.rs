//! Nothing lost: a 30-run experiment (60 jobs, each executed on the simulated robots) is
//! killed with SIGINT or SIGKILL at 20 random points, then continued with `--resume`.
//! Every time the final files equal an uninterrupted run's in every value but the timing
//! keys (CPU and wall times, which differ between any two runs), and are byte for byte
//! what `amrlab merge` computes from the run log: the files are a function of the records,
//! and no record is lost or duplicated (a duplicated record fails the run log's reading).

use crate::mask;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const EXP: &str = "tests/data/resume/small.toml";
const BIN: &str = env!("CARGO_BIN_EXE_amrlab");

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(BIN).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The records in a run log (its lines after the header).
fn logged(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .map_or(0, |t| t.lines().count().saturating_sub(1))
}

/// A small portable generator for the kill points (the trials are the same every time).
fn lcg(state: &mut u64) -> u64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    *state >> 33
}

#[test]
fn killed_at_random_points_then_resumed_equals_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let t0 = Instant::now();
    let (code, err) = run(&[
        "run",
        EXP,
        "--threads",
        "2",
        "--out",
        whole.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    // The kill points spread over the run, its start and (on a slower trial) its final
    // write included.
    let span_ms = (t0.elapsed().as_millis() as u64).max(50) * 9 / 10;
    let want = mask::results_under(&whole);
    assert_eq!(want.len(), 2, "results.csv and results.json");
    assert_eq!(logged(&whole), 60);

    let mut state = 12_345;
    let mut interrupted = 0;
    for trial in 0..20 {
        let dir = tmp.path().join(format!("t{trial}"));
        let d = dir.to_str().unwrap();
        let sig = if trial % 2 == 0 {
            libc::SIGINT
        } else {
            libc::SIGKILL
        };
        let delay = lcg(&mut state) % span_ms;
        let mut child = Command::new(BIN)
            .args(["run", EXP, "--threads", "2", "--out", d])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay));
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(child.id() as i32, sig) };
        let status = child.wait().unwrap();
        let before = logged(&dir);
        assert!(before <= 60, "trial {trial}: {before} records");
        use std::os::unix::process::ExitStatusExt;
        match (sig, status.code(), status.signal()) {
            // Finished before the signal came.
            (_, Some(0), _) => {}
            // Stopped: what finished is written, marked incomplete.
            (libc::SIGINT, Some(130), _) => {
                interrupted += 1;
                let json = std::fs::read_to_string(dir.join("results.json")).unwrap();
                let v: serde_json::Value = serde_json::from_str(&json).unwrap();
                assert_eq!(v["complete"], false, "trial {trial}");
            }
            // Before the handlers were installed, or killed.
            (_, None, Some(s)) if s == sig => interrupted += 1,
            other => panic!("trial {trial} (signal {sig} after {delay} ms): {other:?}"),
        }
        let (code, err) = run(&["run", EXP, "--threads", "2", "--resume", d]);
        assert_eq!(
            code, 0,
            "trial {trial} (signal {sig} after {delay} ms): {err}"
        );
        assert_eq!(logged(&dir), 60, "trial {trial}: every run once");
        mask::assert_same(
            &mask::results_under(&dir),
            &want,
            &format!("trial {trial} (signal {sig} after {delay} ms, {before} runs logged)"),
        );
        let leftovers: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.') && n != ".amrlab-lock")
            .collect();
        assert!(leftovers.is_empty(), "trial {trial}: {leftovers:?}");
        // The final files are exactly what the records give.
        let merged = tmp.path().join(format!("m{trial}"));
        let (code, err) = run(&["merge", d, "--out", merged.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        assert!(
            mask::raw_results_under(&merged) == mask::raw_results_under(&dir),
            "trial {trial}: merge of the run log gives other bytes"
        );
    }
    // Not a vacuous test: the machine's load moves the kill points, but many cut a run.
    assert!(
        interrupted >= 8,
        "kills that landed inside the run: {interrupted} of 20"
    );
}

#[test]
fn resume_refuses_a_run_log_of_another_run() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("r");
    let d = d.to_str().unwrap();
    let (code, err) = run(&["run", EXP, "--runs", "2", "--out", d]);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(&["run", EXP, "--runs", "3", "--resume", d]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("2 vs 3 runs"), "{err}");
    let (code, err) = run(&["run", EXP, "--runs", "2", "--seed", "9", "--resume", d]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--seed 5 vs --seed 9"), "{err}");
}

#[test]
fn a_fresh_run_keeps_an_unfinished_run_log() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("r");
    let (code, err) = run(&["run", EXP, "--runs", "2", "--out", d.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    // Drop the last record, as a kill would have.
    let log = d.join("runs.jsonl");
    let text = std::fs::read_to_string(&log).unwrap();
    let kept: Vec<&str> = text.lines().collect();
    std::fs::write(&log, kept[..kept.len() - 1].join("\n") + "\n").unwrap();
    let (code, err) = run(&["run", EXP, "--runs", "2", "--out", d.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("unfinished run") && err.contains("--resume"),
        "{err}"
    );
    // A line cut short by a crash is dropped and its run made again.
    std::fs::write(&log, &text.as_bytes()[..text.len() - 20]).unwrap();
    let (code, err) = run(&["run", EXP, "--runs", "2", "--resume", d.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(logged(&d), 4);
}

#[test]
fn ctrl_c_without_an_out_folder_prints_the_finished_runs_marked_incomplete() {
    let child = Command::new(BIN)
        .args(["run", EXP, "--threads", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stdout.starts_with("INCOMPLETE: "), "{stdout}");
    assert!(stdout.contains("Path length"), "{stdout}");
    assert!(stderr.contains("interrupted by SIGINT"), "{stderr}");
}
