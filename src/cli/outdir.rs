//! The out folder of `amrlab run` and `amrlab merge`: opened (and proved writable) before
//! the first run, its run log started or continued, and the results files written from
//! the records at the end; and the tables printed from the same results.

use super::{Failure, bad_input, failed};
use amrlab_engine::experiment::report;
use amrlab_engine::experiment::results::{Provenance, Results};
use amrlab_engine::experiment::store::commit::{check_writable_dir, recover, write_together};
use amrlab_engine::experiment::store::lock::{FolderLock, LockError};
use amrlab_engine::experiment::store::runlog::{self, Header, Logged, RUN_LOG, RunLog};
use amrlab_engine::experiment::sweep::{self, Sweep, expected_records, header_difference};
use clap::ValueEnum;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, ValueEnum)]
pub enum Format {
    Table,
    Csv,
    Json,
}

/// An out folder, locked, whose run log is open for appending.
pub struct Out {
    pub dir: PathBuf,
    pub log: RunLog,
    /// The runs finished before (`--resume`).
    pub previous: Vec<Logged>,
    _lock: FolderLock,
}

/// What opening an out folder found.
pub enum Opened {
    /// Ready for the runs.
    Ready(Out),
    /// It holds the finished run of this very experiment as run (these records).
    Complete(Vec<Logged>),
}

fn cannot_write(dir: &Path, e: impl std::fmt::Display) -> Failure {
    bad_input(format!(
        "cannot write to the out folder {}: {e}; choose a writable folder",
        dir.display()
    ))
}

/// Make `dir` if needed and lock it for writing: a second writer is refused, naming the
/// first one's pid.
fn lock(dir: &Path) -> Result<FolderLock, Failure> {
    if dir.exists() && !dir.is_dir() {
        return Err(cannot_write(dir, "it exists and is not a folder"));
    }
    std::fs::create_dir_all(dir).map_err(|e| cannot_write(dir, e))?;
    FolderLock::exclusive(dir).map_err(|e| match e {
        LockError::Busy { .. } => bad_input(e),
        LockError::Io { .. } => cannot_write(dir, e),
    })
}

/// Lock `dir` for a new run log of `header` and check what is there: an unfinished run
/// log, or the finished one of another experiment, is refused unless `force`; the
/// finished one of this experiment as run is `Some` (its records).
pub fn prepare(
    dir: &Path,
    header: &Header,
    force: bool,
) -> Result<(FolderLock, Option<Vec<Logged>>), Failure> {
    let held = lock(dir)?;
    check_writable_dir(dir).map_err(|e| cannot_write(dir, e))?;
    recover(dir).map_err(|e| cannot_write(dir, e))?;
    let log = dir.join(RUN_LOG);
    if force || !std::fs::symlink_metadata(&log).is_ok_and(|m| m.file_type().is_file()) {
        return Ok((held, None));
    }
    let c = runlog::read(dir).map_err(|e| {
        bad_input(format!(
            "{e}; {} is not a run log this amrlab can continue: remove it, choose another --out, or give --force to replace it",
            log.display()
        ))
    })?;
    let expected = expected_records(&c.header);
    if c.records.len() < expected {
        return Err(bad_input(format!(
            "{} holds an unfinished run of `{}` ({} of {expected} runs); continue it with --resume {} (and the options it was started with), or give --force to start over",
            log.display(),
            c.header.experiment,
            c.records.len(),
            dir.display(),
        )));
    }
    let mut differs = header_difference(&c.header, header);
    if c.header.shard != header.shard {
        differs.get_or_insert_with(|| "another shard".into());
    }
    if let Some(what) = differs {
        return Err(bad_input(format!(
            "{} holds the finished run of `{}` of fingerprint {}, and this run is of fingerprint {} ({what}); choose another --out, or give --force to replace it",
            dir.display(),
            c.header.experiment,
            c.header.fingerprint,
            header.fingerprint
        )));
    }
    Ok((held, Some(c.records)))
}

/// Start a new run log in `dir` (created if needed), beside the copy of the experiment as
/// run (`copy`).
pub fn fresh(
    dir: &Path,
    header: &Header,
    copy: &[(PathBuf, Vec<u8>)],
    force: bool,
) -> Result<Opened, Failure> {
    let (held, done) = prepare(dir, header, force)?;
    if let Some(records) = done {
        eprintln!(
            "{}: already complete (fingerprint {}, {} runs); nothing to run (--force runs it again)",
            dir.display(),
            header.fingerprint,
            records.len()
        );
        return Ok(Opened::Complete(records));
    }
    write_together(dir, copy).map_err(|e| cannot_write(dir, e))?;
    let log = RunLog::create(dir, header).map_err(|e| cannot_write(dir, e))?;
    Ok(Opened::Ready(Out {
        dir: dir.to_path_buf(),
        log,
        previous: Vec::new(),
        _lock: held,
    }))
}

/// Continue the run log in `dir`, which must be of the run `header` describes; with no
/// run log there yet (killed before it was made), start it: `--resume` means "start or
/// continue", so a job that is requeued can always pass it.
pub fn resume(dir: &Path, header: &Header, copy: &[(PathBuf, Vec<u8>)]) -> Result<Opened, Failure> {
    if std::fs::symlink_metadata(dir.join(RUN_LOG)).is_err() {
        eprintln!(
            "note: {} has no {RUN_LOG} yet: starting the run",
            dir.display()
        );
        return fresh(dir, header, copy, false);
    }
    let held = lock(dir)?;
    recover(dir).map_err(|e| cannot_write(dir, e))?;
    let contents = runlog::read(dir).map_err(|e| bad_input(format!("--resume: {e}")))?;
    let mut what = header_difference(&contents.header, header);
    if contents.header.shard != header.shard {
        let show = |s: Option<runlog::Shard>| s.map_or("none".into(), |s| s.to_string());
        let d = format!(
            "shard {} vs {}",
            show(contents.header.shard),
            show(header.shard)
        );
        what = Some(what.map_or(d.clone(), |w| format!("{w}; {d}")));
    }
    if let Some(what) = what {
        return Err(bad_input(format!(
            "--resume {}: its runs are of another run than this command describes ({what}); repeat the options the run was started with",
            dir.display()
        )));
    }
    // A folder started before the copy was kept gets it now.
    let missing: Vec<(PathBuf, Vec<u8>)> = copy
        .iter()
        .filter(|(p, _)| std::fs::symlink_metadata(dir.join(p)).is_err())
        .cloned()
        .collect();
    if !missing.is_empty() {
        write_together(dir, &missing).map_err(|e| cannot_write(dir, e))?;
    }
    let log = RunLog::append_to(dir, &contents.header, contents.valid_len)
        .map_err(|e| cannot_write(dir, e))?;
    Ok(Opened::Ready(Out {
        dir: dir.to_path_buf(),
        log,
        previous: contents.records,
        _lock: held,
    }))
}

/// The provenance every results file of this command carries.
pub fn provenance(header: &Header) -> Provenance {
    Provenance {
        fingerprint: header.fingerprint.clone(),
        source_commit: option_env!("AMRLAB_SOURCE_COMMIT").map(str::to_string),
        command_line: std::env::args_os()
            .map(|a| a.to_string_lossy().into_owned())
            .collect(),
    }
}

/// Write the results files of `outputs` into `dir`, all together, with `extra` files.
pub fn write_results(
    dir: &Path,
    sweep: &Sweep,
    outputs: &[(PathBuf, Results)],
    extra: Vec<(PathBuf, Vec<u8>)>,
) -> Result<(), Failure> {
    let mut files = sweep::files(sweep, outputs);
    files.extend(extra);
    write_together(dir, &files).map_err(|e| {
        failed(format!(
            "cannot write the results into {}: {e}",
            dir.display()
        ))
    })?;
    let mut tops: Vec<String> = files
        .iter()
        .filter_map(|(p, _)| p.components().next())
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    tops.dedup();
    eprintln!(
        "wrote {} files into {} ({})",
        files.len(),
        dir.display(),
        tops.join(", ")
    );
    Ok(())
}

/// A heading for each of several results: `seed 3`, `pooled over seeds 1, 2, 3`.
fn heading(dir: &Path, r: &Results) -> String {
    let variant = r.variant.as_ref().map(|v| {
        let values: Vec<String> = v.values.iter().map(|(k, x)| format!("{k} = {x}")).collect();
        format!("variant {} ({})", v.index, values.join(", "))
    });
    let what = match &r.seeds {
        Some(seeds) => {
            let list: Vec<String> = seeds.iter().map(u64::to_string).collect();
            Some(format!(
                "pooled over seeds {} ({} runs per planner)",
                list.join(", "),
                r.runs
            ))
        }
        None if dir.as_os_str().is_empty()
            || dir.starts_with("variant-") && dir.components().count() == 1 =>
        {
            None
        }
        None => Some(format!("seed {}", r.seed)),
    };
    match (variant, what) {
        (None, None) => String::new(),
        (Some(v), None) => format!("== {v} =="),
        (None, Some(w)) => format!("== {w} =="),
        (Some(v), Some(w)) => format!("== {v}, {w} =="),
    }
}

/// Print `outputs` on stdout: every table (with a heading each when there are several),
/// or the CSV or JSON of the last (the pooled results of a sweep; the CSV of every
/// variant of a parameter sweep). `banner` is printed
/// above the tables of an incomplete run.
pub fn print(sweep: &Sweep, outputs: &[(PathBuf, Results)], format: Format, banner: Option<&str>) {
    let Some((_, last)) = outputs.last() else {
        return;
    };
    match format {
        Format::Table => {
            if let Some(b) = banner {
                println!("{b}\n");
            }
            for (dir, r) in outputs {
                let h = heading(dir, r);
                if !h.is_empty() {
                    println!("{h}\n");
                }
                print!("{}", report::table::to_string(r));
            }
        }
        Format::Csv if sweep.variants() > 1 => {
            print!("{}", report::index::sweep_csv(sweep, outputs));
        }
        Format::Csv => print!("{}", report::csv::to_string(last)),
        Format::Json => print!("{}", report::json::to_string(last)),
    }
}
