//! Pictures of results, as SVG and PNG (`amrlab plot RESULTS_DIR`, `amrlab run --plots`):
//! - `paths-run<K>`: planned and travelled paths over the map, one panel per planner (the
//!   paper's Tables 5 and 12);
//! - `curves`: moves per learning episode, mean and band over runs;
//! - `bars-<metric>`: one bar chart per metric with 95 % confidence intervals;
//! - `scen-cost`: for a folder of `amrlab scen --format json` reports, the query cost
//!   against the map size.
//!
//! Every figure is drawn from files (results.json, curves.csv, paths.csv, map.map), so a
//! results folder alone makes its pictures.

mod bars;
pub mod curves;
pub mod data;
mod figure;
mod paths;
mod scen;

pub use data::PlotData;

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

/// What to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlotOptions {
    /// The run whose paths are drawn, from 1.
    pub run: u32,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions { run: 1 }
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

/// The figures of an experiment's results, by file stem.
fn figures(
    data: &PlotData,
    opts: PlotOptions,
) -> Result<Vec<(String, ExperimentFigure<'_>)>, PlotError> {
    let r = &data.results;
    if opts.run == 0 || opts.run > r.runs {
        return Err(PlotError::BadInput(format!(
            "--run {}: the results have runs 1..={}",
            opts.run, r.runs
        )));
    }
    let mut out = vec![
        (
            format!("paths-run{}", opts.run),
            ExperimentFigure::Paths(paths::PathsFigure {
                data,
                run: opts.run,
            }),
        ),
        (
            "curves".to_string(),
            ExperimentFigure::Curves(curves::CurvesFigure { data }),
        ),
    ];
    let executes = r.planners.iter().any(|p| p.execution.is_some());
    for &metric in data.metrics {
        if bars::drawn(metric, executes, r.dynamic) {
            out.push((
                metric.figure_stem(),
                ExperimentFigure::Bars(bars::BarsFigure { data, metric }),
            ));
        }
    }
    Ok(out)
}

/// Draw every figure of an experiment's results into `out` (SVG and PNG each); returns the
/// files written.
pub fn plot_data(
    data: &PlotData,
    out: &Path,
    opts: PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = Vec::new();
    for (stem, fig) in figures(data, opts)? {
        files.extend(figure::write(&fig, out, &stem)?);
    }
    Ok(files)
}

/// The SVG text of every figure for `data`, by file stem (for tests and tools).
pub fn svgs(data: &PlotData, opts: PlotOptions) -> Result<Vec<(String, String)>, PlotError> {
    figures(data, opts)?
        .into_iter()
        .map(|(stem, fig)| Ok((stem, figure::svg(&fig)?)))
        .collect()
}

/// `amrlab run --plots`: the figures of results still in memory, drawn from the texts of
/// the files `--out` writes (see [`PlotData::from_results`]).
pub fn plot_results(
    results: &Results,
    out: &Path,
    opts: PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    plot_data(&PlotData::from_results(results)?, out, opts)
}

/// `amrlab plot DIR`: an experiment's results folder (it has `results.json`), or a folder
/// of `amrlab scen --format json` reports (`*.json`).
pub fn plot_dir(dir: &Path, out: &Path, opts: PlotOptions) -> Result<Vec<PathBuf>, PlotError> {
    if dir.join("results.json").is_file() {
        return plot_data(&PlotData::read(dir)?, out, opts);
    }
    let listing = std::fs::read_dir(dir).map_err(|e| {
        PlotError::BadInput(format!(
            "{}: {e}; give a folder written by `amrlab run EXP.toml --out DIR`",
            dir.display()
        ))
    })?;
    let mut files: Vec<PathBuf> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    let mut reports = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f)
            .map_err(|e| PlotError::BadInput(format!("{}: {e}", f.display())))?;
        let report: data::ScenIn = serde_json::from_str(&text).map_err(|e| {
            PlotError::BadInput(format!(
                "{}: not an `amrlab scen --format json` report: {e}",
                f.display()
            ))
        })?;
        reports.push(report);
    }
    if reports.is_empty() {
        return Err(PlotError::BadInput(format!(
            "{} has neither results.json (`amrlab run EXP.toml --out DIR`) nor scenario reports (`amrlab scen FILE.scen --format json > DIR/NAME.json`)",
            dir.display()
        )));
    }
    figure::write(&scen::ScenFigure { reports: &reports }, out, "scen-cost")
}
