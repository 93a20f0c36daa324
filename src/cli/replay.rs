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
