//! Pictures of results (`amrlab plot DIR`, `amrlab run --plots`), as SVG, PNG and PDF:
//! - `paths-run<K>`: a run's learned, walked and travelled paths over the map, a panel per
//!   planner in a grid (the paper's Tables 5 and 12);
//! - `curves`: moves per learning episode, mean and band over runs;
//! - `bars-<metric>`: one bar chart per metric with 95 % confidence intervals and the
//!   paper's values;
//! - for a `--seeds` folder, the figures of `pooled/` and of each `seed-N/`, and
//!   `seeds-<metric>`: each metric against the seed; for a folder of variants (a parameter
//!   sweep), each variant's figures and `sweep-<metric>`: each metric against the swept
//!   value;
//! - `animate-<planner>-run<K>.gif` (`plot --animate K`): one execution, tick by tick;
//! - `scen-cost`: for a folder of `amrlab scen --format json` reports, the query cost
//!   against the map size.
//!
//! Every figure is drawn from files (results.json, curves.csv, paths.csv, map.map, and a
//! `--trace` CSV for what happened tick by tick), so a results folder alone makes its
//! pictures. A figure is drawn once onto a [`canvas::Scene`] and each format renders it.

pub mod animate;
mod bars;
pub(crate) mod canvas;
pub mod curves;
pub mod data;
pub mod figure;
pub mod folders;
mod keys;
pub mod palette;
mod paths;
mod scen;
mod sweep;
pub mod ticks;

pub use data::PlotData;
pub use figure::{Format, Output, Size};

use amrlab_engine::experiment::results::Results;
use std::path::{Path, PathBuf};

/// A plot that could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// The input is not what a plot needs (exit 2).
    #[error("{0}")]
    BadInput(String),
    /// A file could not be written (exit 1).
    #[error("{0}")]
    Io(String),
    /// The drawing itself failed (exit 1).
    #[error("cannot draw: {0}")]
    Draw(String),
}

/// What to draw and how.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// The run whose paths are drawn, from 1 (within its seed).
    pub run: u32,
    /// That run's seed, for pooled results (default: their first seed).
    pub seed: Option<u64>,
    pub output: Output,
    /// A `--trace` CSV of the results' execution (else `trace.csv` beside them, if any).
    pub ticks: Option<PathBuf>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            run: 1,
            seed: None,
            output: Output::default(),
            ticks: None,
        }
    }
}

/// One of the experiment figures.
enum ExperimentFigure<'a> {
    Paths(paths::PathsFigure<'a>),
    Curves(curves::CurvesFigure<'a>),
    Bars(bars::BarsFigure<'a>),
}

impl figure::Figure for ExperimentFigure<'_> {
    fn size(&self) -> (u32, u32) {
        match self {
            ExperimentFigure::Paths(f) => f.size(),
            ExperimentFigure::Curves(f) => f.size(),
            ExperimentFigure::Bars(f) => f.size(),
        }
    }

    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), PlotError> {
        match self {
            ExperimentFigure::Paths(f) => f.draw(root),
            ExperimentFigure::Curves(f) => f.draw(root),
            ExperimentFigure::Bars(f) => f.draw(root),
        }
    }
}

/// The metrics results of this kind have bar figures of.
fn bar_metrics(data: &PlotData) -> Vec<&'static amrlab_engine::experiment::metrics::Metric> {
    let r = &data.results;
    let executes = r.planners.iter().any(|p| p.execution.is_some());
    data.metrics
        .iter()
        .copied()
        .filter(|m| bars::drawn(m, executes, r.dynamic))
        .collect()
}

/// The figures of an experiment's results, by file stem.
fn figures(
    data: &PlotData,
    run: u32,
    seed: Option<u64>,
) -> Result<Vec<(String, ExperimentFigure<'_>)>, PlotError> {
    let seeds = data.seeds();
    let id = data::RunId {
        seed: seed.unwrap_or(seeds[0]),
        run,
    };
    if !data.has_run(id) {
        let per_seed = data.results.runs / seeds.len().max(1) as u32;
        let list = seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        return Err(PlotError::BadInput(if seeds.len() > 1 {
            format!(
                "--seed {} --run {run}: the results have seeds {list}, each with runs 1..={per_seed}",
                id.seed
            )
        } else {
            format!(
                "--run {run}: the results have runs 1..={} (of seed {list})",
                data.results.runs
            )
        }));
    }
    let stem = if seeds.len() > 1 {
        format!("paths-seed{}-run{run}", id.seed)
    } else {
        format!("paths-run{run}")
    };
    let mut out = vec![
        (
            stem,
            ExperimentFigure::Paths(paths::PathsFigure { data, id }),
        ),
        (
            "curves".to_string(),
            ExperimentFigure::Curves(curves::CurvesFigure { data }),
        ),
    ];
    for metric in bar_metrics(data) {
        out.push((
            metric.figure_stem(),
            ExperimentFigure::Bars(bars::BarsFigure { data, metric }),
        ));
    }
    Ok(out)
}

/// Make the folder figures go to.
fn create(out: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(out)
        .map_err(|e| PlotError::Io(format!("cannot create {}: {e}", out.display())))
}

/// Draw every figure of an experiment's results into `out`; returns the files written.
pub fn plot_data(
    data: &PlotData,
    out: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    create(out)?;
    let mut files = Vec::new();
    for (stem, fig) in figures(data, opts.run, opts.seed)? {
        files.extend(figure::write(&fig, out, &stem, &opts.output)?);
    }
    Ok(files)
}

/// The SVG text of every figure for `data` at its own size, by file stem (for tests and
/// tools).
pub fn svgs(data: &PlotData, run: u32) -> Result<Vec<(String, String)>, PlotError> {
    figures(data, run, None)?
        .into_iter()
        .map(|(stem, fig)| Ok((stem, figure::svg(&fig)?)))
        .collect()
}

/// `amrlab run --plots`: the figures of results still in memory, drawn from the texts of
/// the files `--out` writes (see [`PlotData::from_results`]).
pub fn plot_results(
    results: &Results,
    out: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut data = PlotData::from_results(results)?;
    if let Some(t) = &opts.ticks {
        data.ticks = Some(ticks::Ticks::read(t)?);
    }
    plot_data(&data, out, opts)
}

/// Read a results folder with the trace `opts` names, if any.
pub fn read_data(dir: &Path, opts: &PlotOptions) -> Result<PlotData, PlotError> {
    let mut data = PlotData::read(dir)?;
    if let Some(t) = &opts.ticks {
        data.ticks = Some(ticks::Ticks::read(t)?);
    }
    Ok(data)
}

/// What `amrlab plot DIR` made: the files, and a line per folder of results it found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plotted {
    pub files: Vec<PathBuf>,
    pub notes: Vec<String>,
}

/// `amrlab plot DIR`: an experiment's results folder (it has `results.json`), a `--seeds`
/// folder (`pooled/`, `seed-N/`), a folder of sweep variants, or a folder of `amrlab scen
/// --format json` reports (`*.json`).
pub fn plot_dir(dir: &Path, out: &Path, opts: &PlotOptions) -> Result<Plotted, PlotError> {
    match folders::classify(dir)? {
        folders::Layout::Results(results) => Ok(Plotted {
            files: plot_data(&read_data(&results, opts)?, out, opts)?,
            notes: Vec::new(),
        }),
        folders::Layout::Seeds(seeds) => sweep::plot_seeds(&seeds, out, opts),
        folders::Layout::Sweep(variants) => sweep::plot_sweep(&variants, out, opts),
        folders::Layout::Scen(files) => {
            let reports = folders::read_scen(&files)?;
            create(out)?;
            Ok(Plotted {
                files: figure::write(
                    &scen::ScenFigure { reports: &reports },
                    out,
                    "scen-cost",
                    &opts.output,
                )?,
                notes: Vec::new(),
            })
        }
    }
}
