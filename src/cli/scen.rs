//! `amrlab scen`.

use super::{Failure, bad_input, failed, progress_bar};
use amrlab_engine::experiment::scen::{ScenOptions, ScenPlanner, run_scenario};
use amrlab_engine::grid::Selection;
use clap::ValueEnum;
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
pub enum ScenFormat {
    /// A summary table.
    Table,
    /// The summary as one JSON object.
    Json,
    /// One row per problem: index, bucket, start, goal, optimum, length, ratio, time
    /// (planner and A*), solved.
    Csv,
}

/// The options of `amrlab scen`.
#[derive(clap::Args)]
pub struct ScenArgs {
    /// The Moving AI scenario file.
    pub scen: PathBuf,
    /// The planner kind (any kind an experiment's `[[planner]]` can name: astar, ql,
    /// dmmtql, doql), with its default parameters.
    #[arg(long, default_value = "astar", value_parser = ScenPlanner::of)]
    pub planner: ScenPlanner,
    /// Only the first N problems. Moving AI files are sorted by difficulty bucket, so
    /// these are the N shortest: use --sample for a fair picture.
    #[arg(long, conflicts_with = "sample")]
    pub limit: Option<usize>,
    /// N problems spread evenly over the whole file (the first and last included), so
    /// every bucket is represented.
    #[arg(long)]
    pub sample: Option<usize>,
    /// The map to use, when it is not beside the .scen under the name the file gives.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Seed of the learners' generators (problem k uses stream k).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output form (table, json or csv).
    #[arg(long, value_enum, default_value_t = ScenFormat::Table)]
    pub format: ScenFormat,
}

pub fn cmd_scen(args: &ScenArgs) -> Result<(), Failure> {
    let selection = match (args.limit, args.sample) {
        (Some(n), _) => Selection::First(n),
        (None, Some(n)) => Selection::Sample(n),
        (None, None) => Selection::All,
    };
    let opts = ScenOptions {
        planner: args.planner.clone(),
        selection,
        seed: args.seed,
        map: args.map.clone(),
    };
    let bar = progress_bar(0, "problems", args.scen.display().to_string());
    let report = run_scenario(&args.scen, &opts, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })
    .map_err(bad_input)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match args.format {
        ScenFormat::Table => print!("{}", report.table()),
        ScenFormat::Json => println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| failed(e.to_string()))?
        ),
        ScenFormat::Csv => report
            .write_csv(std::io::stdout().lock())
            .map_err(|e| failed(e.to_string()))?,
    }
    Ok(())
}
