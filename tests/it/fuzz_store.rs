//! Fuzzing what an out folder holds, as `fuzz` does the parsers: the run log's reader
//! (`runs.jsonl`, read by `--resume` and `merge`) and the commit journal's recovery
//! (`.amrlab-commit.json`, finished by every command that writes into a folder). Each case
//! runs in a folder of its own beside an `outside` folder holding a victim file and reached
//! from inside through a planted link; whatever the input, nothing panics, hangs (a case
//! takes under a second) or changes outside the folder, and a refusal names a line of the
//! input.
//!
//! The run log's lines carry checksums, so most mutations are refused at the checksum; each
//! mutated log is read a second time with its checksums made right again, so the header
//! and record checks behind them are fuzzed too. Cases are capped (a folder each) so that
//! both targets take a few seconds.

use crate::fuzz::{corpus, fuzz_bounded};
use amrlab_engine::experiment::store::commit::{JOURNAL, recover};
use amrlab_engine::experiment::store::runlog::{LogError, RUN_LOG, read};
use sha2::Digest;
use std::path::Path;
use std::time::{Duration, Instant};

/// Cases and seconds of each target at most.
const CAP: (u32, Duration) = (3000, Duration::from_secs(4));

/// A case's folders: `out` (the folder under test, with `lnk` -> `outside`) and `outside`
/// with its victim.
struct Sandbox {
    _root: tempfile::TempDir,
    out: std::path::PathBuf,
    outside: std::path::PathBuf,
}

const VICTIM: &[u8] = b"not amrlab's\n";

impl Sandbox {
    fn new() -> Sandbox {
        let root = tempfile::tempdir().unwrap();
        let (out, outside) = (root.path().join("out"), root.path().join("outside"));
        std::fs::create_dir_all(out.join("runs")).unwrap();
        std::fs::create_dir(&outside).unwrap();
        std::fs::write(outside.join("victim.txt"), VICTIM).unwrap();
        std::os::unix::fs::symlink(&outside, out.join("lnk")).unwrap();
        Sandbox {
            _root: root,
            out,
            outside,
        }
    }

    /// The outside folder holds its victim, unchanged, and nothing else.
    fn assert_outside_untouched(&self, input: &[u8]) {
        let names: Vec<_> = std::fs::read_dir(&self.outside)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["victim.txt"], "input {:?}", text(input));
        let victim = std::fs::symlink_metadata(self.outside.join("victim.txt")).unwrap();
        assert!(victim.is_file(), "input {:?}", text(input));
        assert_eq!(
            std::fs::read(self.outside.join("victim.txt")).unwrap(),
            VICTIM,
            "input {:?}",
            text(input)
        );
    }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).chars().take(300).collect()
}

/// `bytes` with every line of the run log's form given the right checksum of its text.
fn resealed(bytes: &[u8]) -> Vec<u8> {
    const OPEN: &[u8] = b"{\"sum\":\"";
    let mut out = Vec::with_capacity(bytes.len());
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        let body = line.strip_suffix(b"\n").unwrap_or(line);
        let inner = body
            .strip_prefix(OPEN)
            .filter(|r| r.len() > 35 && r[32..35] == *b"\",\"")
            .and_then(|r| {
                let colon = r[35..].windows(2).position(|w| w == b"\":")?;
                Some((
                    &r[35..35 + colon + 2],
                    r[35 + colon + 2..].strip_suffix(b"}")?,
                ))
            });
        match inner {
            Some((tag, inner)) => {
                let sum: String = sha2::Sha256::digest(inner)[..16]
                    .iter()
                    .map(|b| format!("{b:02x}"))
                    .collect();
                out.extend_from_slice(OPEN);
                out.extend_from_slice(sum.as_bytes());
                out.extend_from_slice(b"\",\"");
                out.extend_from_slice(tag);
                out.extend_from_slice(inner);
                out.push(b'}');
                out.extend_from_slice(&line[body.len()..]);
            }
            None => out.extend_from_slice(line),
        }
    }
    out
}

/// Read `bytes` as the run log of `sandbox`'s folder (reading changes nothing, so one
/// folder serves every case); true when it was accepted.
fn read_log(sandbox: &Sandbox, bytes: &[u8]) -> bool {
    std::fs::write(sandbox.out.join(RUN_LOG), bytes).unwrap();
    let t0 = Instant::now();
    let got = read(&sandbox.out);
    assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", text(bytes));
    sandbox.assert_outside_untouched(bytes);
    let lines = bytes.split(|&b| b == b'\n').count();
    match got {
        Ok(c) => {
            assert!(c.records.len() < lines, "{} records", c.records.len());
            assert!(c.valid_len <= bytes.len() as u64);
            for r in &c.records {
                let run = r.record.run;
                assert!((1..=c.header.runs).contains(&run), "run {run}");
                assert!(c.header.seeds.contains(&r.record.seed));
                assert!(r.record.planner < c.header.planners.len());
            }
            true
        }
        Err(LogError::Bad { line, message, .. }) => {
            assert!((1..=lines).contains(&line), "line {line} of {lines}");
            assert!(message.chars().count() <= 440, "a long message: {message}");
            false
        }
        Err(e @ LogError::Io { .. }) => panic!("a regular file read as {e}"),
    }
}

#[test]
fn fuzz_run_log_reader() {
    let seeds = corpus("runlog", &[]);
    let sandbox = Sandbox::new();
    for (path, bytes) in &seeds {
        assert!(
            read_log(&sandbox, bytes),
            "the corpus log {} reads",
            path.display()
        );
    }
    fuzz_bounded("runlog", &seeds, CAP, |_, bytes| {
        let raw = read_log(&sandbox, bytes);
        read_log(&sandbox, &resealed(bytes)) || raw
    });
}

/// The temporaries a journal of the corpus names, and a results file they would replace.
fn plant_commit(out: &Path) {
    for f in [".amrlab-a.tmp", ".amrlab-b.tmp", ".amrlab-x.tmp"] {
        std::fs::write(out.join(f), b"new\n").unwrap();
    }
    std::fs::write(out.join("runs/.amrlab-b.tmp"), b"new\n").unwrap();
    std::fs::write(out.join("results.json"), b"old\n").unwrap();
}

/// Recover a fresh folder whose journal is `bytes`; true when recovery succeeded.
fn recover_journal(bytes: &[u8]) -> bool {
    let sandbox = Sandbox::new();
    plant_commit(&sandbox.out);
    std::fs::write(sandbox.out.join(JOURNAL), bytes).unwrap();
    let t0 = Instant::now();
    let got = recover(&sandbox.out);
    assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", text(bytes));
    sandbox.assert_outside_untouched(bytes);
    // The link itself is never replaced by what a journal names.
    let lnk = std::fs::symlink_metadata(sandbox.out.join("lnk")).unwrap();
    assert!(lnk.file_type().is_symlink(), "{:?}", text(bytes));
    match got {
        Ok(()) => {
            assert!(
                !sandbox.out.join(JOURNAL).exists(),
                "a finished journal is gone"
            );
            true
        }
        Err(e) => {
            assert!(e.to_string().chars().count() <= 2000, "{e}");
            false
        }
    }
}

#[test]
fn fuzz_commit_journal_recovery() {
    let seeds = corpus("journal", &[]);
    fuzz_bounded("journal", &seeds, CAP, |_, bytes| recover_journal(bytes));
    // The corpus's own commit is carried out, the planted ones refused.
    let sandbox = Sandbox::new();
    plant_commit(&sandbox.out);
    let commit = std::fs::read("tests/fuzz/corpus/journal/commit.json").unwrap();
    std::fs::write(sandbox.out.join(JOURNAL), commit).unwrap();
    recover(&sandbox.out).unwrap();
    assert_eq!(
        std::fs::read(sandbox.out.join("results.json")).unwrap(),
        b"new\n"
    );
    assert!(sandbox.out.join("runs/r.csv").is_file());
    for planted in ["planted-link.json", "escapes.json"] {
        let bytes = std::fs::read(format!("tests/fuzz/corpus/journal/{planted}")).unwrap();
        assert!(!recover_journal(&bytes), "{planted} is refused");
    }
}
