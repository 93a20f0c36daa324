//! Fuzzing that keeps running: mutational and schema-aware inputs for the six
//! parsers a user or a serial line can feed, seeded from the kept corpus in
//! `tests/fuzz/corpus/` (every reproducer of a past crash among it), with proptest's runner (its
//! shrinking finds the smallest failing input; cargo-fuzz needs a nightly toolchain).
//!
//! Each target checks more than "no panic": faults carry a short message and a line in the
//! text, a parsed map writes back to itself, a decoded frame encodes back to its bytes.
//!
//! Budget: `AMRLAB_FUZZ_CASES` inputs per target (default 20000) and at most
//! `AMRLAB_FUZZ_SECONDS` per target (default 15); `cargo test` runs it so, and a longer run
//! is `AMRLAB_FUZZ_CASES=1000000 AMRLAB_FUZZ_SECONDS=600 cargo test --release --test it fuzz::
//! -- --nocapture` (figures in the README's testing section). Every corpus file is also
//! replayed as it is.

use crate::link_support;

use amrlab::tui::script;
use amrlab_engine::experiment::bounds::TOP;
use amrlab_engine::experiment::spec;
use amrlab_engine::grid::{parse_map, parse_scen, write_map};
use amrlab_engine::link::protocol::{LineReader, MAX_LINE, decode};
use amrlab_engine::link::{Emulator, EmulatorOptions};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const CORPUS: &str = "tests/fuzz/corpus";

/// Values that broke or strain parsers: signs, NaN and infinities, integer edges, tiny and
/// huge floats, wrong types.
const EXTREMES: &[&str] = &[
    "0",
    "-1",
    "1",
    "0.5",
    "1.5",
    "-0.0",
    "1e300",
    "-1e300",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "65535",
    "4294967295",
    "4294967296",
    "4294967297",
    "2000000000",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "6148914691236517206",
    "\"x\"",
    "[]",
    "true",
];

/// One change to a seed input.
#[derive(Debug, Clone)]
enum Mutation {
    /// Overwrite a byte.
    Byte(usize, u8),
    /// Insert bytes.
    Insert(usize, Vec<u8>),
    /// Delete a run of bytes.
    Delete(usize, usize),
    /// Replace the k-th number of the text by an extreme value.
    Number(usize, usize),
    /// Insert a line `key = value` of the schema (a known key, an extreme value).
    Line(usize, usize, usize),
    /// Copy a run of the input elsewhere in it.
    Splice(usize, usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    // Weighted toward the schema-aware changes: most inputs should get past the syntax.
    prop_oneof![
        1 => (any::<usize>(), any::<u8>()).prop_map(|(at, b)| Mutation::Byte(at, b)),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, b)| Mutation::Insert(at, b)),
        1 => (any::<usize>(), 1..32usize).prop_map(|(at, n)| Mutation::Delete(at, n)),
        4 => (any::<usize>(), 0..EXTREMES.len()).prop_map(|(k, v)| Mutation::Number(k, v)),
        3 => (any::<usize>(), any::<usize>(), 0..EXTREMES.len())
            .prop_map(|(at, k, v)| Mutation::Line(at, k, v)),
        1 => (any::<usize>(), any::<usize>(), 1..64usize)
            .prop_map(|(from, to, n)| Mutation::Splice(from, to, n)),
    ]
}

/// Every dotted key of the experiment schema that has a range.
fn schema_keys() -> Vec<String> {
    let mut keys: Vec<String> = TOP.flatten("").into_iter().map(|(k, _)| k).collect();
    keys.extend(
        [
            "name",
            "map",
            "start",
            "goal",
            "seed",
            "reference",
            "corner_rule",
        ]
        .map(String::from),
    );
    keys
}

/// The byte ranges of the numbers in `text` (digits with their sign, point and exponent).
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if text[i].is_ascii_digit() {
            let start = if i > 0 && text[i - 1] == b'-' {
                i - 1
            } else {
                i
            };
            let mut j = i;
            while j < text.len()
                && (text[j].is_ascii_alphanumeric() || matches!(text[j], b'.' | b'_' | b'+' | b'-'))
            {
                j += 1;
            }
            out.push((start, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn apply(seed: &[u8], muts: &[Mutation], keys: &[String]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for m in muts {
        let at = |p: usize, v: &Vec<u8>| if v.is_empty() { 0 } else { p % (v.len() + 1) };
        match m {
            Mutation::Byte(p, b) if !v.is_empty() => {
                let p = p % v.len();
                v[p] = *b;
            }
            Mutation::Byte(..) => {}
            Mutation::Insert(p, b) => {
                let p = at(*p, &v);
                v.splice(p..p, b.iter().copied());
            }
            Mutation::Delete(p, n) => {
                let p = at(*p, &v);
                let end = (p + n).min(v.len());
                v.drain(p..end);
            }
            Mutation::Number(k, x) => {
                let nums = numbers(&v);
                if let Some(&(s, e)) = nums.get(k % nums.len().max(1)) {
                    v.splice(s..e, EXTREMES[*x].bytes());
                }
            }
            Mutation::Line(p, k, x) => {
                let p = at(*p, &v);
                // At a line start, so it reads as a key of the table it lands in.
                let p = v[..p]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |i| i + 1);
                let key = &keys[k % keys.len()];
                let line = format!("{key} = {}\n", EXTREMES[*x]);
                v.splice(p..p, line.bytes());
            }
            Mutation::Splice(from, to, n) if !v.is_empty() => {
                let from = from % v.len();
                let end = (from + n).min(v.len());
                let chunk: Vec<u8> = v[from..end].to_vec();
                let to = at(*to, &v);
                v.splice(to..to, chunk);
            }
            Mutation::Splice(..) => {}
        }
    }
    v
}

/// The seed inputs of a target: every file of its corpus folder (and of `extra`).
fn corpus(dir: &str, extra: &[&str]) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for d in std::iter::once(format!("{CORPUS}/{dir}")).chain(extra.iter().map(|s| s.to_string())) {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        for p in files {
            let bytes = std::fs::read(&p).unwrap();
            out.push((p, bytes));
        }
    }
    assert!(!out.is_empty(), "no corpus in {dir}");
    out
}

fn budget() -> (u32, Duration) {
    let var = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    (
        var("AMRLAB_FUZZ_CASES", 20_000) as u32,
        Duration::from_secs(var("AMRLAB_FUZZ_SECONDS", 15)),
    )
}

/// Replay every seed, then run mutated seeds through `check` (true: the input was
/// accepted) in batches of seeded cases until the case or the time budget is spent; print
/// the figures.
fn fuzz(target: &str, seeds: &[(PathBuf, Vec<u8>)], check: impl Fn(&Path, &[u8]) -> bool) {
    for (path, bytes) in seeds {
        check(path, bytes);
    }
    let accepted = std::cell::Cell::new(0u32);
    let keys = schema_keys();
    let (cases, limit) = budget();
    let strategy = (0..seeds.len(), prop::collection::vec(mutation(), 1..4));
    let t0 = Instant::now();
    let mut done = 0u32;
    let mut batch = 0u64;
    while done < cases && t0.elapsed() < limit {
        let n = (cases - done).min(250);
        let mut seed = [0u8; 32];
        seed[..8].copy_from_slice(&batch.to_le_bytes());
        seed[8..16].copy_from_slice(&(target.len() as u64).to_le_bytes());
        let config = Config {
            cases: n,
            failure_persistence: None,
            ..Config::default()
        };
        let mut runner =
            TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
        let result = runner.run(&strategy, |(i, muts)| {
            let (path, bytes) = &seeds[i];
            if check(path, &apply(bytes, &muts, &keys)) {
                accepted.set(accepted.get() + 1);
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("fuzz {target} (batch {batch}): {e}");
        }
        done += n;
        batch += 1;
    }
    let figures = format!(
        "fuzz {target}: {done} executions in {:.1} s ({} accepted), corpus {} files",
        t0.elapsed().as_secs_f64(),
        accepted.get(),
        seeds.len()
    );
    eprintln!("{figures}");
    // Kept for `.ci/run`, which prints them without running the targets a second time.
    let file = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fuzz-{target}.txt"));
    let _ = std::fs::write(file, figures + "\n");
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Lines in `t`, for checking that a fault points inside the text.
fn line_count(t: &str) -> usize {
    t.split('\n').count()
}

#[test]
fn fuzz_experiment_parser() {
    let seeds = corpus("experiment", &["experiments", "tests/data/bad"]);
    let seeds: Vec<_> = seeds
        .into_iter()
        .filter(|(p, _)| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    fuzz("experiment", &seeds, |path, bytes| {
        let t = text(bytes);
        match spec::parse(path, &t) {
            Ok(exp) => {
                assert!((1..=100_000).contains(&exp.runs));
                assert!(!exp.planners.is_empty());
                true
            }
            Err(e) => {
                assert!(
                    e.message.chars().count() <= 500,
                    "a long message: {}",
                    e.message.len()
                );
                assert!(
                    e.line <= line_count(&t),
                    "line {} of {}",
                    e.line,
                    line_count(&t)
                );
                false
            }
        }
    });
}

#[test]
fn fuzz_map_parser() {
    let seeds = corpus("map", &["maps", "tests/data/bad"]);
    let seeds: Vec<_> = seeds
        .into_iter()
        .filter(|(p, _)| p.extension().is_some_and(|e| e == "map"))
        .collect();
    fuzz("map", &seeds, |_, bytes| {
        let t = text(bytes);
        match parse_map(&t) {
            Ok(g) => {
                assert_eq!(
                    parse_map(&write_map(&g)).unwrap(),
                    g,
                    "a map writes back to itself"
                );
                true
            }
            Err(e) => {
                // A missing row or header line is pointed at just past the end.
                assert!(
                    e.line <= line_count(&t) + 1,
                    "line {} of {}",
                    e.line,
                    line_count(&t)
                );
                assert!(e.message.chars().count() <= 300);
                false
            }
        }
    });
}

#[test]
fn fuzz_scen_parser() {
    let seeds = corpus("scen", &[]);
    let seeds: Vec<_> = seeds
        .into_iter()
        .filter(|(p, _)| p.extension().is_some_and(|e| e == "scen"))
        .collect();
    fuzz("scen", &seeds, |path, bytes| {
        let t = text(bytes);
        match parse_scen(&t, path) {
            Ok(s) => {
                assert!(s.problems.len() <= line_count(&t));
                true
            }
            Err(_) => false,
        }
    });
}

#[test]
fn fuzz_console_script_parser() {
    let seeds = corpus("script", &[]);
    fuzz("script", &seeds, |_, bytes| {
        match script::parse(&text(bytes)) {
            Ok(s) => {
                assert!(script::SIZES.0.contains(&s.size.0) && script::SIZES.1.contains(&s.size.1));
                true
            }
            Err(e) => {
                assert!(e.chars().count() <= 400, "a long message: {}", e.len());
                false
            }
        }
    });
}

/// Valid frames of every message type, from the encoder, and the corpus lines.
fn link_seeds() -> Vec<(PathBuf, Vec<u8>)> {
    use amrlab_engine::link::protocol::{ErrorCode, Heartbeat, Message, Rgb, Telemetry, WireFrame};
    let msgs = [
        Message::Motors {
            robot: 0,
            left: -255,
            right: 255,
        },
        Message::StopAll,
        Message::Led {
            robot: 1,
            r: 255,
            g: 0,
            b: 9,
        },
        Message::Markers {
            robot: 2,
            front: Rgb::new(1, 2, 3),
            rear: Rgb::new(255, 255, 255),
        },
        Message::Band { band: 83 },
        Message::Ping,
        Message::Tick { dt_us: 50_000 },
        Message::Place {
            robot: 0,
            x_um: -2_000_000_000,
            y_um: 5,
            heading_urad: 3_141_593,
        },
        Message::Ack,
        Message::Pong {
            uptime_ms: u32::MAX,
            radio_group: 7,
            radio_band: 76,
        },
        Message::Telemetry(Telemetry {
            robot: 0,
            robots: 3,
            x_um: 1,
            y_um: -1,
            heading_urad: -3_141_593,
            time_us: u64::MAX,
        }),
        Message::Heartbeat(Heartbeat {
            robot: 1,
            seq: 65535,
            battery_mv: 0,
            car: None,
        }),
        Message::Heartbeat(Heartbeat {
            robot: 7,
            seq: 0,
            battery_mv: 0,
            car: Some(amrlab_engine::link::protocol::CarIdentity {
                serial: u32::MAX,
                version: 255,
                markers_crc: 255,
            }),
        }),
        Message::Error {
            code: ErrorCode::BAD_FRAME,
        },
    ];
    let mut out: Vec<(PathBuf, Vec<u8>)> = msgs
        .iter()
        .enumerate()
        .map(|(i, m)| {
            (
                PathBuf::from("encoder"),
                WireFrame::new(i as u16, *m).encode().as_bytes().to_vec(),
            )
        })
        .collect();
    out.extend(corpus("link", &[]));
    out
}

#[test]
fn fuzz_link_decoder_host_side() {
    fuzz("link-host", &link_seeds(), |_, bytes| {
        let mut reader = LineReader::new();
        let mut any = false;
        reader.feed(bytes, |frame| {
            if let Ok(f) = frame {
                any = true;
                let again = f.encode();
                assert_eq!(
                    decode(&again.as_bytes()[..again.as_bytes().len() - 1]),
                    Ok(f)
                );
            }
        });
        reader.feed_raw(bytes, |line| {
            if let Ok(l) = line {
                assert!(l.len() <= MAX_LINE);
            }
        });
        any
    });
}

#[test]
fn fuzz_link_decoder_emulator_side() {
    let world = link_support::PointWorld::new(3);
    let link = link_support::link_path("fuzz");
    let emu = std::sync::Mutex::new(
        Emulator::start(EmulatorOptions::new(&link), Box::new(world)).unwrap(),
    );
    fuzz("link-emulator", &link_seeds(), |_, bytes| {
        let mut emu = emu.lock().unwrap_or_else(|p| p.into_inner());
        let mut any = false;
        for line in bytes.split(|&b| b == b'\n') {
            any |= decode(line).is_ok();
            emu.on_raw_line(line).unwrap();
        }
        any
    });
}
