//! A symbolic link planted at every name amrlab writes to, or at the names its temporary
//! files used to have (`.results.csv.<pid>.tmp`), leaves the link's target untouched: the
//! files are written through unpredictable `O_EXCL` temporaries and renamed over the
//! links.

use crate::common;

use std::os::unix::fs::symlink;
use std::path::Path;

fn plant(at: &Path, victim: &Path) {
    symlink(victim, at).unwrap();
}

fn is_file(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_file())
}

#[test]
fn planted_links_leave_their_targets_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    let victim = tmp.path().join("victim");
    std::fs::write(&victim, "keep").unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    for name in [
        "runs.jsonl",
        "results.csv",
        "results.json",
        ".amrlab-commit.json",
        "trace.csv",
    ] {
        plant(&out.join(name), &victim);
    }
    // The old scheme named temporaries by the writer's pid: cover the pids the child may get.
    let me = std::process::id();
    for pid in me..me + 3000 {
        for name in ["results.csv", "results.json", "trace.csv", "runs.jsonl"] {
            plant(&out.join(format!(".{name}.{pid}.tmp")), &victim);
        }
    }
    let trace = out.join("trace.csv");
    let (code, _, stderr) = common::amrlab(&[
        "run",
        "tests/data/resume/small.toml",
        "--runs",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    for name in ["runs.jsonl", "results.csv", "results.json", "trace.csv"] {
        assert!(is_file(&out.join(name)), "{name} is a file of its own now");
    }
    assert!(!out.join(".amrlab-commit.json").exists());

    // The console's screen dump, likewise.
    let dump = out.join("screen.txt");
    plant(&dump, &victim);
    let script = tmp.path().join("s.txt");
    std::fs::write(&script, "size 80x24\nwait 3\n").unwrap();
    let (code, _, stderr) = common::amrlab(&[
        "tui",
        "experiments/fig1.toml",
        "--script",
        script.to_str().unwrap(),
        "--screen-dump",
        dump.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    assert!(is_file(&dump));
}

#[test]
fn a_linked_subfolder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    plant(&out.join("seed-1"), &elsewhere);
    let (code, _, stderr) = common::amrlab(&[
        "run",
        "experiments/fig1.toml",
        "--runs",
        "1",
        "--seeds",
        "1..2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("is a symbolic link"), "{stderr}");
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
}
