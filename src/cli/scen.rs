//! `amrlab scen`.

use super::{Failure, bad_input, failed, progress_bar};
use amrlab::experiment::scen::{ScenPlanner, run_scenario};
use clap::ValueEnum;
use std::path::Path;

#[derive(Clone, Copy, ValueEnum)]
pub enum ScenFormat {
    Table,
    Json,
}

pub fn cmd_scen(
    path: &Path,
    planner: ScenPlanner,
    limit: Option<usize>,
    seed: u64,
    format: ScenFormat,
) -> Result<(), Failure> {
    let bar = progress_bar(0, "problems", path.display().to_string());
    let report = run_scenario(path, planner, limit, seed, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })
    .map_err(bad_input)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match format {
        ScenFormat::Table => print!("{}", report.table()),
        ScenFormat::Json => println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| failed(e.to_string()))?
        ),
    }
    Ok(())
}
