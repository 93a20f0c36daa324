//! Out folders that reproduce themselves and are ours alone: the experiment as run kept
//! beside its results (run again from the copy: the same results), a finished folder of
//! another experiment refused, files that follow the umask; and the reproducers of
//! folders that were not ours: a planted commit journal, two writers at once, a merge onto
//! a foreign log or onto its own input, tampered records, a file-size limit.

use crate::common::amrlab;
use crate::mask;

use std::os::unix::fs::{PermissionsExt, symlink};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_amrlab");
const SMALL: &str = "tests/data/resume/small.toml";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file under `dir` and its bytes, sorted (the lock file aside: its pid is whoever
/// held it last).
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let m = std::fs::symlink_metadata(&p).unwrap();
            if m.is_dir() {
                stack.push(p);
            } else if !p.ends_with(".amrlab-lock") {
                let bytes = if m.file_type().is_symlink() {
                    std::fs::read_link(&p)
                        .unwrap()
                        .into_os_string()
                        .into_encoded_bytes()
                } else {
                    std::fs::read(&p).unwrap()
                };
                out.push((p, bytes));
            }
        }
    }
    out.sort();
    out
}

/// Run the binary under umask 022.
fn run_umask(args: &[&str]) -> (i32, String) {
    let mut cmd = Command::new(BIN);
    cmd.args(args);
    // SAFETY: umask is async-signal-safe and touches only the child.
    unsafe {
        cmd.pre_exec(|| {
            libc::umask(0o022);
            Ok(())
        });
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_folder_runs_again_from_its_copy_and_refuses_another_experiment() {
    let tmp = tempfile::tempdir().unwrap();
    let (d, e) = (tmp.path().join("d"), tmp.path().join("e"));
    let (code, err) = run_umask(&[
        "run",
        "experiments/fig1.toml",
        "--runs",
        "3",
        "--seed",
        "7",
        "--out",
        s(&d),
    ]);
    assert_eq!(code, 0, "{err}");
    for (p, _) in snapshot(&d) {
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644, "{}", p.display());
    }
    assert_eq!(
        std::fs::metadata(d.join("maps"))
            .unwrap()
            .permissions()
            .mode()
            & 0o777,
        0o755
    );
    // The copy runs the same experiment: --runs 3 --seed 7 are written into it.
    let copy = d.join("experiment.toml");
    let (code, _, err) = amrlab(&["run", s(&copy), "--out", s(&e)]);
    assert_eq!(code, 0, "{err}");
    mask::assert_same(
        &mask::results_under(&e),
        &mask::results_under(&d),
        "copy vs original",
    );
    let json = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap()
    };
    let (jd, je) = (json(&d), json(&e));
    assert_eq!(
        jd["provenance"]["fingerprint"],
        je["provenance"]["fingerprint"]
    );
    assert_eq!(jd["runs"], 3);
    assert_eq!(jd["seed"], 7);
    assert!(jd["parameters"]["robot"]["backend"] == "sim");
    let commit = &jd["provenance"]["source_commit"];
    assert!(
        commit.is_null() || commit.as_str().unwrap().len() == 40,
        "{commit}"
    );

    // The same experiment again: already complete, nothing touched.
    let before = snapshot(&d);
    for exp in [s(&copy), "experiments/fig1.toml"] {
        let mut args = vec!["run", exp, "--out", s(&d)];
        if exp.starts_with("experiments") {
            args.extend(["--runs", "3", "--seed", "7"]);
        }
        let (code, stdout, err) = amrlab(&args);
        assert_eq!(code, 0, "{err}");
        assert!(err.contains("already complete"), "{err}");
        assert!(
            stdout.contains("Path length"),
            "the tables are printed: {stdout}"
        );
        assert_eq!(snapshot(&d), before);
    }
    // Another: refused, naming both fingerprints; --force replaces it.
    let fp = jd["provenance"]["fingerprint"]
        .as_str()
        .unwrap()
        .to_string();
    let (code, _, err) = amrlab(&[
        "run",
        "experiments/fig1.toml",
        "--runs",
        "2",
        "--out",
        s(&d),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("fingerprint {fp}")) && err.contains("--force"),
        "{err}"
    );
    assert_eq!(snapshot(&d), before);
    let (code, _, err) = amrlab(&[
        "run",
        "experiments/fig1.toml",
        "--runs",
        "2",
        "--out",
        s(&d),
        "--force",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&d)["runs"], 2);
}

/// With robots driving among patrols: the copy carries `[execution]` and `[robot]` as
/// resolved, so the executions (simulated time, distance, deviations, failures) come out
/// the same from it too, and results.json names every execution parameter.
#[test]
fn a_folder_with_executions_runs_again_from_its_copy() {
    let tmp = tempfile::tempdir().unwrap();
    let (d, e) = (tmp.path().join("d"), tmp.path().join("e"));
    let (code, err) = run_umask(&[
        "run",
        "experiments/paper-dynamic.toml",
        "--runs",
        "2",
        "--seed",
        "3",
        "--out",
        s(&d),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = amrlab(&["run", s(&d.join("experiment.toml")), "--out", s(&e)]);
    assert_eq!(code, 0, "{err}");
    mask::assert_same(
        &mask::results_under(&e),
        &mask::results_under(&d),
        "copy vs original",
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("results.json")).unwrap()).unwrap();
    let exec = &json["parameters"]["execution"];
    for key in [
        "control_rate_hz",
        "time_limit_s",
        "follow",
        "recovery",
        "max_wait_s",
    ] {
        assert!(
            exec.to_string().contains(&format!("\"{key}\"")),
            "{key}: {exec}"
        );
    }
    assert_eq!(json["parameters"]["robot"]["backend"], "sim");
    let driven = json["planners"][0]["runs"][0]["execution"]["time_taken_s"].as_f64();
    assert!(driven.is_some_and(|t| t > 0.0), "the robot drove");
}

#[test]
fn a_planted_journal_moves_nothing_outside_the_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::fs::write(elsewhere.join("victim.txt"), "keep").unwrap();
    let shard = tmp.path().join("shard");
    let (code, _, err) = amrlab(&["run", SMALL, "--runs", "2", "--out", s(&shard)]);
    assert_eq!(code, 0, "{err}");
    let d = tmp.path().join("d");
    std::fs::create_dir(&d).unwrap();
    let plant = |d: &Path| {
        symlink(&elsewhere, d.join("lnk")).unwrap();
        std::fs::write(d.join(".amrlab-x.tmp"), "planted").unwrap();
        std::fs::write(
            d.join(".amrlab-commit.json"),
            r#"{"renames":[[".amrlab-x.tmp","lnk/victim.txt"]]}"#,
        )
        .unwrap();
    };
    plant(&d);
    let want = snapshot(&elsewhere);
    for args in [
        vec!["run", SMALL, "--runs", "2", "--out", s(&d)],
        vec!["run", SMALL, "--runs", "2", "--resume", s(&d)],
        vec!["merge", s(&shard), "--out", s(&d)],
    ] {
        let (code, _, err) = amrlab(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("lnk/victim.txt"), "{args:?}: {err}");
        assert_eq!(snapshot(&elsewhere), want, "{args:?}");
    }
    // In a folder with a finished run log, likewise.
    plant(&shard);
    let (code, _, err) = amrlab(&["run", SMALL, "--runs", "2", "--resume", s(&shard)]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(snapshot(&elsewhere), want);
}

/// The pid in `dir`'s lock file, once a process has written it.
fn holder(dir: &Path) -> Option<u32> {
    std::fs::read_to_string(dir.join(".amrlab-lock"))
        .ok()?
        .trim()
        .parse()
        .ok()
}

#[test]
fn a_second_writer_is_refused_while_the_first_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    let args = [
        "run",
        SMALL,
        "--runs",
        "150",
        "--threads",
        "1",
        "--resume",
        s(&d),
    ];
    let mut first = Command::new(BIN)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while holder(&d) != Some(first.id()) {
        assert!(
            t0.elapsed().as_secs() < 20,
            "the first run never locked {}",
            d.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // A requeued job's resume, a fresh run and a merge into the folder: all refused.
    let shard = tmp.path().join("shard");
    let (code, _, err) = amrlab(&["run", SMALL, "--runs", "2", "--out", s(&shard)]);
    assert_eq!(code, 0, "{err}");
    for a in [
        args.to_vec(),
        vec!["run", SMALL, "--runs", "150", "--out", s(&d)],
        vec!["merge", s(&shard), "--out", s(&d)],
        vec!["merge", s(&d), "--out", s(&tmp.path().join("m"))],
    ] {
        let (code, _, err) = amrlab(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert!(
            err.contains(&format!("in use by another amrlab (pid {})", first.id())),
            "{a:?}: {err}"
        );
    }
    // SIGTERM stops the first; its records are whole and each once, and a resume ends it.
    // SAFETY: a pid of our own child.
    unsafe { libc::kill(first.id() as i32, libc::SIGTERM) };
    first.wait().unwrap();
    let (code, _, err) = amrlab(&args);
    assert_eq!(code, 0, "{err}");
    let log = std::fs::read_to_string(d.join("runs.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 1 + 300, "every run once, none torn");
}

#[test]
fn merge_refuses_a_foreign_log_and_its_own_inputs() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (dir, sh) in [(&a, "1/2"), (&b, "2/2")] {
        let (code, _, err) = amrlab(&["run", SMALL, "--runs", "2", "--shard", sh, "--out", s(dir)]);
        assert_eq!(code, 0, "{err}");
    }
    // Another experiment's unfinished run: its log cut to its header and one record.
    let foreign = tmp.path().join("foreign");
    let (code, _, err) = amrlab(&[
        "run",
        "experiments/fig1.toml",
        "--runs",
        "3",
        "--out",
        s(&foreign),
    ]);
    assert_eq!(code, 0, "{err}");
    let log = std::fs::read_to_string(foreign.join("runs.jsonl")).unwrap();
    let cut: String = log.lines().take(2).map(|l| format!("{l}\n")).collect();
    std::fs::write(foreign.join("runs.jsonl"), &cut).unwrap();
    let before = snapshot(&foreign);
    let (code, _, err) = amrlab(&["merge", s(&a), s(&b), "--out", s(&foreign)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("unfinished run of `fig1` (1 of 6 runs)"),
        "{err}"
    );
    assert_eq!(snapshot(&foreign), before);
    // Its finished run: refused too, naming the fingerprint.
    std::fs::write(foreign.join("runs.jsonl"), &log).unwrap();
    let (code, _, err) = amrlab(&["merge", s(&a), s(&b), "--out", s(&foreign)]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("holds the finished run of `fig1` of fingerprint"),
        "{err}"
    );
    // Onto one of its inputs, by any path.
    let a_before = snapshot(&a);
    let other_path = tmp.path().join(".").join("a");
    for out in [&a, &other_path] {
        let (code, _, err) = amrlab(&["merge", s(&a), s(&b), "--out", s(out)]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("is one of the folders being merged"), "{err}");
    }
    assert_eq!(snapshot(&a), a_before);
    // It reads the shards' copy of the experiment, not the file they were run from.
    let m = tmp.path().join("m");
    let (code, _, err) = amrlab(&["merge", s(&a), s(&b), "--out", s(&m)]);
    assert_eq!(code, 0, "{err}");
    assert!(m.join("experiment.toml").is_file());
}

#[test]
fn a_tampered_record_is_refused_with_its_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    let (code, _, err) = amrlab(&["run", SMALL, "--runs", "2", "--out", s(&d)]);
    assert_eq!(code, 0, "{err}");
    let path = d.join("runs.jsonl");
    let log = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    let third = lines[2];
    let at = third.find("\"path_length\":").unwrap() + "\"path_length\":".len();
    let edited = format!(
        "{}0.5,{}",
        &third[..at],
        &third[at..].split_once(',').unwrap().1
    );
    let text: String = lines
        .iter()
        .enumerate()
        .map(|(i, l)| format!("{}\n", if i == 2 { edited.as_str() } else { l }))
        .collect();
    std::fs::write(&path, text).unwrap();
    for args in [
        vec!["run", SMALL, "--runs", "2", "--resume", s(&d)],
        vec!["merge", s(&d), "--out", s(&tmp.path().join("m"))],
    ] {
        let (code, _, err) = amrlab(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("runs.jsonl:3:") && err.contains("checksum"),
            "{err}"
        );
    }
}

#[test]
fn a_file_size_limit_ends_the_run_with_a_message() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    let mut cmd = Command::new(BIN);
    cmd.args(["run", SMALL, "--runs", "30", "--out", s(&d)]);
    // SAFETY: setrlimit is async-signal-safe and limits only the child.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: 64 << 10,
                rlim_max: 64 << 10,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            Ok(())
        });
    }
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "not killed by SIGXFSZ: {err}");
    assert!(
        err.contains("File too large") && err.contains("runs are kept"),
        "{err}"
    );
    let stray: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}
