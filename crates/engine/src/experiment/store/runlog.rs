//! `runs.jsonl`, the run log: a header line naming the experiment and the sweep, then one
//! line per finished run, appended (and synced) as the run finishes, so a crash, a kill
//! or a full disk loses at most the runs in progress. `--resume` reads it to skip the
//! finished runs and `amrlab merge` to combine shards; the results files are computed from
//! its records alone, so a resumed or merged run writes exactly what the records say.
//!
//! A record is kept in full: the results files' own fields, plus the planner's name, the
//! planning level's cells, the learned route, the learning curve, the travelled trajectory
//! and the execution's failure as data (the files show it as a sentence).
//!
//! Every line is `{"sum":"<32 hex>","header":{...}}` or `{"sum":"<32 hex>","run":{...}}`:
//! the sum is the first 128 bits of the SHA-256 of the inner object's bytes, so an edited
//! or torn line is found by its line number, not counted. A record is also checked against
//! the header: its planner, seed, run and parameter variant must be of the sweep the header
//! names, and of its shard.

use super::super::record::RunRecord;
use crate::exec::FailureReason;
use crate::grid::Cell;
use crate::robot::Collision;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::io::{self, BufRead, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The run log's name in an out folder.
pub const RUN_LOG: &str = "runs.jsonl";
/// The version of the format, the header's `amrlab_run_log`.
pub const FORMAT: u32 = 2;
/// Characters of a fault's message at most.
const MAX_MESSAGE_CHARS: usize = 400;

/// A deterministic part `index` of `count` (1-based) of a sweep's (seed, run) units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

/// One key of a parameter sweep (`--set KEY=V1,V2`, `[sweep]`) and its values in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Swept {
    /// A dotted key of the experiment file: `planner.QL.alpha`, `execution.max_speed_mps`.
    pub key: String,
    pub values: Vec<toml::Value>,
}

/// The first line: what the records are records of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub amrlab_run_log: u32,
    pub experiment: String,
    /// The experiment as run ([`crate::experiment::sweep::fingerprint`]): it tells an edited
    /// experiment, map or sweep from the one the records came from.
    pub fingerprint: String,
    pub seeds: Vec<u64>,
    /// Results per seed and pooled (`--seeds`), or of the one seed.
    pub per_seed: bool,
    pub runs: u32,
    pub planners: Vec<String>,
    pub shard: Option<Shard>,
    /// The parameter sweep's keys; its variants are their values' grid, the last key
    /// varying fastest. Empty: one variant, the experiment as written.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub grid: Vec<Swept>,
}

impl Header {
    /// The variants of the parameter grid (1 without one).
    pub fn variants(&self) -> u32 {
        self.grid
            .iter()
            .map(|k| k.values.len() as u32)
            .product::<u32>()
            .max(1)
    }

    /// The place of unit (variant, seed, run) in the sweep's order (variant, then seed in
    /// the header's order, then run; all from 1), or None when it is not of the sweep.
    pub fn unit_index(&self, variant: u32, seed: u64, run: u32) -> Option<u64> {
        let s = self.seeds.iter().position(|&x| x == seed)? as u64;
        if !(1..=self.variants()).contains(&variant) || !(1..=self.runs).contains(&run) {
            return None;
        }
        let seeds = self.seeds.len() as u64;
        Some((u64::from(variant - 1) * seeds + s) * u64::from(self.runs) + u64::from(run - 1))
    }

    /// Whether unit number `k` of the sweep belongs to this header's shard.
    pub fn in_shard(&self, k: u64) -> bool {
        self.shard
            .is_none_or(|sh| k % u64::from(sh.count) == u64::from(sh.index - 1))
    }
}

/// [`FailureReason`] as data (the results files carry its sentence only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Failure {
    NoPlan(String),
    Collision(Collision),
    TimeLimit,
    Backend {
        message: String,
        link_lost: bool,
    },
    Skipped(String),
    Stuck(String),
    Cancelled,
    LinkTooSlow {
        rtt_ms: f64,
        limit_ms: f64,
        period_ms: f64,
    },
}

impl From<&FailureReason> for Failure {
    fn from(f: &FailureReason) -> Self {
        match f.clone() {
            FailureReason::NoPlan(s) => Failure::NoPlan(s),
            FailureReason::Collision(c) => Failure::Collision(c),
            FailureReason::TimeLimit => Failure::TimeLimit,
            FailureReason::Backend { message, link_lost } => {
                Failure::Backend { message, link_lost }
            }
            FailureReason::Skipped(s) => Failure::Skipped(s),
            FailureReason::Stuck(s) => Failure::Stuck(s),
            FailureReason::Cancelled => Failure::Cancelled,
            FailureReason::LinkTooSlow {
                rtt_ms,
                limit_ms,
                period_ms,
            } => Failure::LinkTooSlow {
                rtt_ms,
                limit_ms,
                period_ms,
            },
        }
    }
}

impl From<Failure> for FailureReason {
    fn from(f: Failure) -> Self {
        match f {
            Failure::NoPlan(s) => FailureReason::NoPlan(s),
            Failure::Collision(c) => FailureReason::Collision(c),
            Failure::TimeLimit => FailureReason::TimeLimit,
            Failure::Backend { message, link_lost } => {
                FailureReason::Backend { message, link_lost }
            }
            Failure::Skipped(s) => FailureReason::Skipped(s),
            Failure::Stuck(s) => FailureReason::Stuck(s),
            Failure::Cancelled => FailureReason::Cancelled,
            Failure::LinkTooSlow {
                rtt_ms,
                limit_ms,
                period_ms,
            } => FailureReason::LinkTooSlow {
                rtt_ms,
                limit_ms,
                period_ms,
            },
        }
    }
}

/// One record line. The record's identity is kept in keys of the line's own (the run
/// from 1), so that how the results files print a record cannot change it; so are the
/// fields `results.json` leaves out but `curves.csv` and `paths.csv` need.
#[derive(Debug, Serialize, Deserialize)]
struct Line {
    /// The parameter variant, from 1.
    variant: u32,
    planner: String,
    run: u32,
    path: Vec<[i32; 2]>,
    /// The learned route (logs written before it was kept have none).
    #[serde(default)]
    learned: Vec<[i32; 2]>,
    episode_steps: Vec<u32>,
    trajectory_m: Vec<[f64; 2]>,
    failure: Option<Failure>,
    record: RunRecord,
}

/// A record of a sweep: its parameter variant (from 1) and the record (which names its
/// seed and run).
#[derive(Debug, Clone, PartialEq)]
pub struct Logged {
    pub variant: u32,
    pub record: RunRecord,
}

impl Logged {
    /// (variant, experiment seed, planner, run): a record's identity in a sweep.
    pub fn key(&self) -> (u32, u64, usize, u32) {
        (
            self.variant,
            self.record.seed,
            self.record.planner,
            self.record.run,
        )
    }
}

/// The sum of a line's inner object: SHA-256's first 16 bytes, as hex.
fn sum(inner: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(inner)[..16]
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

const SUM_OPEN: &str = "{\"sum\":\"";

/// `{"sum":"…","<tag>":<inner>}` and its newline.
fn envelope(tag: &str, inner: &str) -> String {
    format!(
        "{SUM_OPEN}{}\",\"{tag}\":{inner}}}\n",
        sum(inner.as_bytes())
    )
}

/// The inner object of a line (without its newline) whose sum is right, and its tag.
fn open_envelope(line: &str) -> Result<(&str, &str), String> {
    let form =
        "not a line of an amrlab run log (expected {\"sum\":\"...\",\"header\"|\"run\":{...}})";
    let rest = line.strip_prefix(SUM_OPEN).ok_or(form)?;
    let (want, rest) = (rest.get(..32).ok_or(form)?, rest.get(32..).ok_or(form)?);
    let rest = rest.strip_prefix("\",\"").ok_or(form)?;
    let (tag, rest) = rest.split_once("\":").ok_or(form)?;
    let inner = rest.strip_suffix('}').ok_or(form)?;
    if sum(inner.as_bytes()) != want {
        return Err(
            "the line's checksum does not match its text: it was edited or damaged; \
             remove the line (its run is made again by --resume) or restore the file"
                .into(),
        );
    }
    Ok((tag, inner))
}

/// A run log that cannot be read as one.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
    #[error("{}:{line}: {message}", path.display())]
    Bad {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

/// What [`read`] found.
#[derive(Debug)]
pub struct Contents {
    pub header: Header,
    pub records: Vec<Logged>,
    /// Bytes of whole lines: a line cut short by a crash lies beyond (and is not read).
    pub valid_len: u64,
}

/// Read the run log of `dir`.
pub fn read(dir: &Path) -> Result<Contents, LogError> {
    let path = dir.join(RUN_LOG);
    let io_err = |source| LogError::Io {
        path: path.clone(),
        source,
    };
    // serde's messages quote the text they choke on: a short excerpt of it at most.
    let bad = |line: usize, message: String| LogError::Bad {
        path: path.clone(),
        line,
        message: crate::ranges::excerpt(&message, MAX_MESSAGE_CHARS),
    };
    let mut reader = io::BufReader::new(crate::files::open_regular(&path, false).map_err(io_err)?);
    let mut header: Option<Header> = None;
    let mut records = Vec::new();
    let mut seen = HashSet::new();
    let mut valid_len = 0u64;
    let mut buf = Vec::new();
    for n in 1.. {
        buf.clear();
        let got = reader.read_until(b'\n', &mut buf).map_err(io_err)?;
        if got == 0 || buf.last() != Some(&b'\n') {
            break;
        }
        valid_len += got as u64;
        let text = std::str::from_utf8(&buf)
            .map_err(|e| bad(n, format!("not UTF-8 text (byte {})", e.valid_up_to() + 1)))?;
        let (tag, inner) = open_envelope(text.trim_end_matches('\n')).map_err(|m| bad(n, m))?;
        let Some(h) = &header else {
            if tag != "header" {
                return Err(bad(n, "the first line is not the run log's header".into()));
            }
            let h: Header = serde_json::from_str(inner)
                .map_err(|e| bad(n, format!("not the header of an amrlab run log ({e})")))?;
            if h.amrlab_run_log != FORMAT {
                return Err(bad(
                    n,
                    format!(
                        "run log format {} (this amrlab reads {FORMAT})",
                        h.amrlab_run_log
                    ),
                ));
            }
            if h.seeds.is_empty() || h.planners.is_empty() || h.runs == 0 {
                return Err(bad(n, "the header names no seed, planner or run".into()));
            }
            header = Some(h);
            continue;
        };
        if tag != "run" {
            return Err(bad(n, format!("a `{tag}` line after the header")));
        }
        let line: Line = serde_json::from_str(inner).map_err(|e| bad(n, e.to_string()))?;
        let planner = h
            .planners
            .iter()
            .position(|p| *p == line.planner)
            .ok_or_else(|| bad(n, format!("no planner `{}` in the header", line.planner)))?;
        let seed = line.record.seed;
        let unit = h
            .unit_index(line.variant, seed, line.run)
            .ok_or_else(|| {
                bad(
                    n,
                    format!(
                        "run {} of seed {} (variant {}) is not of this sweep ({} runs of seeds {:?}, {} variant(s))",
                        line.run,
                        seed,
                        line.variant,
                        h.runs,
                        h.seeds,
                        h.variants()
                    ),
                )
            })?;
        if !h.in_shard(unit) {
            return Err(bad(
                n,
                format!(
                    "run {} of seed {} is not of shard {}",
                    line.run,
                    seed,
                    h.shard
                        .map_or_else(String::new, |s| format!("{}/{}", s.index, s.count))
                ),
            ));
        }
        let mut record = line.record;
        record.planner = planner;
        record.run = line.run;
        let cells = |c: Vec<[i32; 2]>| c.into_iter().map(|[x, y]| Cell::new(x, y)).collect();
        record.path = cells(line.path);
        record.learned = cells(line.learned);
        record.episode_steps = line.episode_steps;
        if let Some(e) = record.execution.as_mut() {
            e.failure = line.failure.map(FailureReason::from);
            e.trajectory_m = line.trajectory_m;
        }
        let logged = Logged {
            variant: line.variant,
            record,
        };
        if !seen.insert(logged.key()) {
            return Err(bad(
                n,
                format!(
                    "run {} of {} (seed {}) is logged twice",
                    logged.record.run, line.planner, seed
                ),
            ));
        }
        records.push(logged);
    }
    let header = header.ok_or_else(|| bad(1, "the run log has no header line".into()))?;
    Ok(Contents {
        header,
        records,
        valid_len,
    })
}

/// The line of one record, with its newline.
fn line_text(planners: &[String], logged: &Logged) -> io::Result<String> {
    let record = &logged.record;
    let line = Line {
        variant: logged.variant,
        planner: planners[record.planner].clone(),
        run: record.run,
        path: record.path.iter().map(|c| [c.x, c.y]).collect(),
        learned: record.learned.iter().map(|c| [c.x, c.y]).collect(),
        episode_steps: record.episode_steps.clone(),
        trajectory_m: record
            .execution
            .as_ref()
            .map_or_else(Vec::new, |e| e.trajectory_m.clone()),
        failure: record
            .execution
            .as_ref()
            .and_then(|e| e.failure.as_ref())
            .map(Failure::from),
        record: record.clone(),
    };
    let text = serde_json::to_string(&line).map_err(io::Error::other)?;
    Ok(envelope("run", &text))
}

/// The header line, with its newline.
fn header_text(header: &Header) -> io::Result<String> {
    let text = serde_json::to_string(header).map_err(io::Error::other)?;
    Ok(envelope("header", &text))
}

/// A whole run log: `header`, then `records` in their order.
pub fn encode(header: &Header, records: &[Logged]) -> io::Result<Vec<u8>> {
    let mut out = header_text(header)?;
    for l in records {
        out.push_str(&line_text(&header.planners, l)?);
    }
    Ok(out.into_bytes())
}

/// An open run log that records are appended to.
pub struct RunLog {
    /// None once an append failed: a line may be cut short there, and nothing may follow.
    file: Mutex<Option<std::fs::File>>,
    planners: Vec<String>,
}

impl RunLog {
    /// Start a new run log in `dir` with `header` (replacing any old one atomically).
    pub fn create(dir: &Path, header: &Header) -> io::Result<RunLog> {
        let line = header_text(header)?;
        super::commit::write_atomic(&dir.join(RUN_LOG), line.as_bytes())?;
        Self::append_to(dir, header, line.len() as u64)
    }

    /// Append to the run log of `dir` whose whole lines end at `valid_len` (a line a crash
    /// cut short is dropped first).
    pub fn append_to(dir: &Path, header: &Header, valid_len: u64) -> io::Result<RunLog> {
        let mut file = crate::files::open_regular(&dir.join(RUN_LOG), true)?;
        file.set_len(valid_len)?;
        file.seek(io::SeekFrom::End(0))?;
        file.sync_all()?;
        Ok(RunLog {
            file: Mutex::new(Some(file)),
            planners: header.planners.clone(),
        })
    }

    /// Append one finished run and sync it to disk.
    pub fn append(&self, logged: &Logged) -> io::Result<()> {
        let text = line_text(&self.planners, logged)?;
        let mut slot = self.file.lock().unwrap_or_else(|p| p.into_inner());
        let Some(f) = slot.as_mut() else {
            return Err(io::Error::other("an earlier append to the run log failed"));
        };
        let written = f.write_all(text.as_bytes()).and_then(|()| f.sync_data());
        if written.is_err() {
            *slot = None;
        }
        written
    }
}

#[cfg(test)]
mod tests;
