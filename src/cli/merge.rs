//! `amrlab merge`: the shards of a sweep (their out folders' run logs) into the results of
//! the whole sweep, with the same code as an unsharded run writes them.

use super::outdir::{self, Format};
use super::{Failure, bad_input, failed};
use amrlab_engine::experiment::spec;
use amrlab_engine::experiment::store::commit::{check_writable_dir, recover};
use amrlab_engine::experiment::store::replay;
use amrlab_engine::experiment::store::runlog::{self, RUN_LOG};
use amrlab_engine::experiment::sweep::{self, MergeError, Sweep, fingerprint};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Out folders of `amrlab run --shard I/N --out DIR` (each holds a runs.jsonl).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged runs.jsonl and results files go.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The experiment file, when it is no longer where the shards ran it.
    #[arg(long, value_name = "FILE")]
    pub experiment: Option<PathBuf>,
    /// What to print on stdout (with --seeds: the pooled results' CSV or JSON).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

pub fn cmd_merge(args: &MergeArgs) -> Result<(), Failure> {
    let mut logs = Vec::new();
    for d in &args.dirs {
        recover(d).map_err(|e| failed(format!("{}: {e}", d.display())))?;
        let c = runlog::read(d).map_err(bad_input)?;
        logs.push((d.clone(), c));
    }
    let (header, records) = sweep::merge(logs).map_err(|e| match e {
        MergeError::Missing { .. } => failed(e),
        _ => bad_input(e),
    })?;
    let file = args
        .experiment
        .clone()
        .unwrap_or_else(|| header.file.clone());
    let mut exp = spec::load(&file).map_err(bad_input)?;
    exp.runs = header.runs;
    let same = fingerprint(&exp).is_ok_and(|f| f == header.fingerprint);
    if !same {
        return Err(bad_input(format!(
            "{} (or its map) is not the one the runs were made with; give the right file with --experiment",
            file.display()
        )));
    }
    let sweep = Sweep::of_header(&header);
    let out: &Path = &args.out;
    check_writable_dir(out).map_err(|e| {
        bad_input(format!(
            "cannot write to the out folder {}: {e}",
            out.display()
        ))
    })?;
    let log = runlog::encode(&header, &records).map_err(failed)?;
    let outputs = sweep::outputs(&exp, &sweep, &records, true);
    let replay = replay::merge(&args.dirs).map_err(bad_input)?;
    let mut files = vec![(PathBuf::from(RUN_LOG), log)];
    files.extend(replay);
    outdir::write_results(out, &outputs, files)?;
    outdir::print(&outputs, args.format, None);
    Ok(())
}
