//! `amrlab replay`: a recorded run of an out folder in the console; and the recording's
//! hooks into `amrlab run --out` (the file is the engine's `store::replay`).

use super::outdir::Out;
use super::{Failure, failed};
use amrlab_engine::experiment::spec::Experiment;
use amrlab_engine::experiment::store::replay::{Recorder, ReplayHeader};
use amrlab_engine::experiment::store::runlog::Header;
use std::path::PathBuf;

/// The recorder of the out folder `out` (none without one), continued on `--resume`.
pub fn recorder(
    out: Option<&Out>,
    exp: &Experiment,
    header: &Header,
    resume: bool,
) -> Result<Option<Recorder>, Failure> {
    let Some(o) = out else { return Ok(None) };
    Recorder::open(&o.dir, ReplayHeader::of(exp, &header.fingerprint), resume)
        .map(Some)
        .map_err(|e| {
            failed(format!(
                "cannot record the replay in {}: {e}",
                o.dir.display()
            ))
        })
}

/// The recording as the results folder ends with it, to write with the results files.
pub fn canonical(recorder: Option<&Recorder>) -> Result<Vec<(PathBuf, Vec<u8>)>, Failure> {
    recorder
        .map(Recorder::canonical)
        .transpose()
        .map(|f| f.into_iter().collect())
        .map_err(|e| failed(format!("cannot read the replay back: {e}")))
}

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// An out folder of `amrlab run EXP --out DIR` (or its seed-S/ or pooled/ folder).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// The planner whose run is shown (default: the first recorded).
    #[arg(long, value_name = "NAME")]
    pub planner: Option<String>,
    /// The run shown, from 1 (default 1).
    #[arg(long, value_name = "K")]
    pub run: Option<u32>,
    /// The experiment seed of a `--seeds` sweep (default: the first recorded).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Show this planner's run of the same world (seed and run) beside it.
    #[arg(long, value_name = "NAME")]
    pub compare: Option<String>,
    /// The control tick shown first (from 0; past the end: the last).
    #[arg(long, value_name = "K")]
    pub tick: Option<usize>,
    /// Play these keys (one per line; `wait N` plays N ticks when playing) off-screen.
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
    /// Write the final screen here: an SVG picture for a .svg file, else text (stdout
    /// when only --script is given).
    #[arg(long, value_name = "FILE")]
    pub screen_dump: Option<PathBuf>,
}

pub fn cmd_replay(a: &ReplayArgs) -> Result<(), Failure> {
    let req = amrlab::tui::ReplayRequest {
        dir: a.dir.clone(),
        planner: a.planner.clone(),
        run: a.run,
        seed: a.seed,
        compare: a.compare.clone(),
        tick: a.tick,
        script: a.script.clone(),
        screen_dump: a.screen_dump.clone(),
    };
    amrlab::tui::replay_command(&req).map_err(super::tui_failure)
}
