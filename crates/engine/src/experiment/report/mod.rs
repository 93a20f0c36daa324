//! Headless reporters. Each is a pure function of the same [`Results`], so the table, the
//! CSV, the JSON and the series files cannot disagree, and files rebuilt from the same
//! records are the same bytes.

pub mod csv;
pub mod index;
pub mod json;
pub mod series;
pub mod table;

/// Write a file atomically, through an unpredictable `O_EXCL` temporary beside it (see
/// [`crate::experiment::store::commit`]).
pub use crate::experiment::store::commit::write_atomic;

use super::results::Results;
use std::path::{Path, PathBuf};

/// The files of a results folder, each a pure function of [`Results`]: `results.csv`,
/// `results.json`, `curves.csv` (steps per learning episode), `paths.csv` (planned and
/// travelled paths) and `map.map` (the grid the planners saw), which `amrlab plot` reads.
pub fn results_files(results: &Results) -> Vec<(&'static str, String)> {
    vec![
        ("results.csv", csv::to_string(results)),
        ("results.json", json::to_string(results)),
        ("curves.csv", series::curves_csv(results)),
        ("paths.csv", series::paths_csv(results)),
        ("map.map", crate::grid::write_map(&results.grid)),
    ]
}

/// Write [`results_files`] into `dir`, all together (a crash leaves the old set or the
/// new one, never a mix); returns the paths written.
pub fn write_results_dir(dir: &Path, results: &Results) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let files: Vec<(PathBuf, Vec<u8>)> = results_files(results)
        .into_iter()
        .map(|(name, text)| (PathBuf::from(name), text.into_bytes()))
        .collect();
    crate::experiment::store::commit::write_together(dir, &files)?;
    Ok(files.into_iter().map(|(p, _)| dir.join(p)).collect())
}
