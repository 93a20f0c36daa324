//! The out folder of `amrlab run` and `amrlab merge`: opened (and proved writable) before
//! the first run, its run log started or continued, and the results files written from
//! the records at the end; and the tables printed from the same results.

use super::{Failure, bad_input, failed};
use amrlab_engine::experiment::report;
use amrlab_engine::experiment::results::Results;
use amrlab_engine::experiment::store::commit::{check_writable_dir, recover, write_together};
use amrlab_engine::experiment::store::runlog::{self, Header, Logged, RUN_LOG, RunLog};
use amrlab_engine::experiment::sweep::{self, expected_records, header_difference};
use clap::ValueEnum;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, ValueEnum)]
pub enum Format {
    Table,
    Csv,
    Json,
}

/// An out folder whose run log is open for appending.
pub struct Out {
    pub dir: PathBuf,
    pub log: RunLog,
    /// The runs finished before (`--resume`).
    pub previous: Vec<Logged>,
}

fn cannot_write(dir: &Path, e: impl std::fmt::Display) -> Failure {
    bad_input(format!(
        "cannot write to the out folder {}: {e}; choose a writable folder",
        dir.display()
    ))
}

/// Start a new run log in `dir` (created if needed). An unfinished run log there is kept:
/// the user continues it with `--resume` or removes it.
pub fn fresh(dir: &Path, header: &Header) -> Result<Out, Failure> {
    check_writable_dir(dir).map_err(|e| cannot_write(dir, e))?;
    recover(dir).map_err(|e| cannot_write(dir, e))?;
    let log = dir.join(RUN_LOG);
    let is_file = std::fs::symlink_metadata(&log).is_ok_and(|m| m.file_type().is_file());
    if is_file {
        match runlog::read(dir) {
            Ok(c) if c.records.len() < expected_records(&c.header) => {
                return Err(bad_input(format!(
                    "{} holds an unfinished run of `{}` ({} of {} runs); continue it with --resume {} (and the options it was started with), or remove {} to start over",
                    log.display(),
                    c.header.experiment,
                    c.records.len(),
                    expected_records(&c.header),
                    dir.display(),
                    log.display()
                )));
            }
            Ok(_) => {}
            Err(e) => {
                return Err(bad_input(format!(
                    "{e}; {} is not a run log this amrlab can continue: remove it or choose another --out",
                    log.display()
                )));
            }
        }
    }
    let log = RunLog::create(dir, header).map_err(|e| cannot_write(dir, e))?;
    Ok(Out {
        dir: dir.to_path_buf(),
        log,
        previous: Vec::new(),
    })
}

/// Continue the run log in `dir`, which must be of the run `header` describes; with no
/// run log there yet (killed before it was made), start it: `--resume` means "start or
/// continue", so a job that is requeued can always pass it.
pub fn resume(dir: &Path, header: &Header) -> Result<Out, Failure> {
    if std::fs::symlink_metadata(dir.join(RUN_LOG)).is_err() {
        eprintln!(
            "note: {} has no {RUN_LOG} yet: starting the run",
            dir.display()
        );
        return fresh(dir, header);
    }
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
    let log = RunLog::append_to(dir, &contents.header, contents.valid_len)
        .map_err(|e| cannot_write(dir, e))?;
    Ok(Out {
        dir: dir.to_path_buf(),
        log,
        previous: contents.records,
    })
}

/// Write the results files of `outputs` into `dir`, all together.
pub fn write_results(
    dir: &Path,
    outputs: &[(PathBuf, Results)],
    extra: Vec<(PathBuf, Vec<u8>)>,
) -> Result<(), Failure> {
    let mut files = sweep::files(outputs);
    files.extend(extra);
    write_together(dir, &files).map_err(|e| {
        failed(format!(
            "cannot write the results into {}: {e}",
            dir.display()
        ))
    })?;
    let names: Vec<String> = files.iter().map(|(p, _)| p.display().to_string()).collect();
    eprintln!("wrote {} into {}", names.join(", "), dir.display());
    Ok(())
}

/// A heading for each of several results: `seed 3`, `pooled over seeds 1, 2, 3`.
fn heading(dir: &Path, r: &Results) -> String {
    match &r.seeds {
        Some(seeds) => {
            let list: Vec<String> = seeds.iter().map(u64::to_string).collect();
            format!(
                "== pooled over seeds {} ({} runs per planner) ==",
                list.join(", "),
                r.runs
            )
        }
        None if dir.as_os_str().is_empty() => String::new(),
        None => format!("== seed {} ==", r.seed),
    }
}

/// Print `outputs` on stdout: every table (with a heading each when there are several),
/// or the CSV or JSON of the last (the pooled results of a sweep). `banner` is printed
/// above the tables of an incomplete run.
pub fn print(outputs: &[(PathBuf, Results)], format: Format, banner: Option<&str>) {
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
        Format::Csv => print!("{}", report::csv::to_string(last)),
        Format::Json => print!("{}", report::json::to_string(last)),
    }
}
