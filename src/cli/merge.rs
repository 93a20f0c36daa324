//! `amrlab merge`: the shards of a sweep (their out folders' run logs) into the results of
//! the whole sweep, with the same code as an unsharded run writes them. It reads only
//! files inside the folders it is given (their run logs and the copy of the experiment),
//! holding each one's lock shared, and writes only into `--out`, which it locks and which
//! must not be one of its inputs.

use super::outdir::{self, Format};
use super::{Failure, bad_input, failed};
use amrlab_engine::experiment::asrun::{self, EXPERIMENT_COPY};
use amrlab_engine::experiment::kinds::Kinds;
use amrlab_engine::experiment::store::lock::FolderLock;
use amrlab_engine::experiment::store::replay;
use amrlab_engine::experiment::store::runlog::{self, RUN_LOG};
use amrlab_engine::experiment::sweep::{self, MergeError, Sweep};
use amrlab_engine::experiment::{grid, spec};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Out folders of `amrlab run --shard I/N --out DIR` (each holds a runs.jsonl).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged runs.jsonl and results files go (not one of the DIRs).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace what --out holds (an unfinished run, or another experiment's results).
    #[arg(long)]
    pub force: bool,
    /// The experiment file, in place of the copy the shards keep (DIR/experiment.toml).
    #[arg(long, value_name = "FILE")]
    pub experiment: Option<PathBuf>,
    /// Print the merged results' tables (or, with --seeds, the pooled results' CSV or
    /// JSON) on stdout; without it merge prints only what it wrote.
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub format: Option<Format>,
}

/// (device, inode) of a folder: the same folder by any path.
#[cfg(unix)]
fn identity(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(p: &Path) -> Option<PathBuf> {
    std::fs::canonicalize(p).ok()
}

pub fn cmd_merge(args: &MergeArgs) -> Result<(), Failure> {
    let out: &Path = &args.out;
    if let Some(me) = identity(out)
        && let Some(d) = args.dirs.iter().find(|d| identity(d).as_ref() == Some(&me))
    {
        return Err(bad_input(format!(
            "--out {} is one of the folders being merged ({}); merge into another folder",
            out.display(),
            d.display()
        )));
    }
    let mut logs = Vec::new();
    let mut held = Vec::new();
    for d in &args.dirs {
        held.push(FolderLock::shared(d).map_err(bad_input)?);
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
        .unwrap_or_else(|| args.dirs[0].join(EXPERIMENT_COPY));
    if args.experiment.is_none() && std::fs::symlink_metadata(&file).is_err() {
        return Err(bad_input(format!(
            "{} has no {EXPERIMENT_COPY} (the copy of the experiment every out folder keeps); give the experiment file with --experiment",
            args.dirs[0].display()
        )));
    }
    let mut exp = spec::load(&file).map_err(bad_input)?;
    let sweep = Sweep::of_header(&header);
    exp.runs = header.runs;
    exp.seed = header.seeds[0];
    let same = asrun::fingerprint(&exp, &sweep).is_ok_and(|f| f == header.fingerprint);
    if !same {
        return Err(bad_input(format!(
            "{} (or its map) is not the experiment the runs were made with (fingerprint {}); give the right file with --experiment",
            file.display(),
            header.fingerprint
        )));
    }
    let registry = Kinds::builtin();
    let variants: Vec<spec::Experiment> = if sweep.grid.is_empty() {
        vec![exp.clone()]
    } else {
        grid::variants(&sweep.grid)
            .iter()
            .map(|values| grid::variant(&registry, &exp, &sweep.grid, values))
            .collect::<Result<_, _>>()
            .map_err(bad_input)?
    };
    let (_lock, done) = outdir::prepare(out, &header, args.force)?;
    let mut outputs = sweep::outputs(&variants, &sweep, &records, true);
    let prov = outdir::provenance(&header);
    for (_, r) in &mut outputs {
        r.provenance = Some(prov.clone());
    }
    if done.is_some() {
        eprintln!(
            "{}: already complete (fingerprint {}); nothing to merge (--force writes it again)",
            out.display(),
            header.fingerprint
        );
    } else {
        let log = runlog::encode(&header, &records).map_err(failed)?;
        let mut extra = asrun::copy_files(&exp, &sweep).map_err(failed)?;
        extra.push((PathBuf::from(RUN_LOG), log));
        extra.extend(replay::merge(&args.dirs).map_err(bad_input)?);
        outdir::write_results(out, &sweep, &outputs, extra)?;
    }
    if let Some(format) = args.format {
        outdir::print(&sweep, &outputs, format, None);
    }
    drop(held);
    Ok(())
}
