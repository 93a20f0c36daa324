//! Moving AI `.scen` files: `version 1` (or the old form, no header and a map path), then
//! rows of bucket, map, width, height, start x, start y, goal x, goal y, optimal length.
//! The map is found beside the `.scen` by its file name.

use super::{Cell, Grid, MapError, read_map};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub bucket: u32,
    pub start: Cell,
    pub goal: Cell,
    /// Optimal octile length with no corner cutting, in cells.
    pub optimal: f64,
}

#[derive(Debug, Clone)]
pub struct Scenario {
    pub map_path: PathBuf,
    pub width: usize,
    pub height: usize,
    pub problems: Vec<Problem>,
}

#[derive(Debug, thiserror::Error)]
pub enum ScenError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Syntax {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}:{}:{}: {}", .source.line, .source.column, .source.message)]
    Map { path: PathBuf, source: MapError },
}

impl Scenario {
    /// Load the map this scenario names, checking its size against the rows.
    pub fn load_map(&self) -> Result<Grid, ScenError> {
        let grid = read_map(&self.map_path).map_err(|source| ScenError::Map {
            path: self.map_path.clone(),
            source,
        })?;
        if grid.width() != self.width || grid.height() != self.height {
            return Err(ScenError::Syntax {
                path: self.map_path.clone(),
                line: 0,
                message: format!(
                    "map is {}x{}, the scenario says {}x{}",
                    grid.width(),
                    grid.height(),
                    self.width,
                    self.height
                ),
            });
        }
        Ok(grid)
    }
}

pub fn read_scen(path: &Path) -> Result<Scenario, ScenError> {
    let text = std::fs::read_to_string(path).map_err(|source| ScenError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let syntax = |line: usize, message: String| ScenError::Syntax {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut problems = Vec::new();
    let mut map_name: Option<String> = None;
    let mut size = (0usize, 0usize);
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() || (i == 0 && line.starts_with("version")) {
            continue;
        }
        let f: Vec<&str> = line.split('\t').collect();
        let f: Vec<&str> = if f.len() == 9 {
            f
        } else {
            line.split_whitespace().collect()
        };
        if f.len() != 9 {
            return Err(syntax(
                i + 1,
                format!("expected 9 fields, found {}", f.len()),
            ));
        }
        let num = |k: usize, what: &str| -> Result<i64, ScenError> {
            f[k].parse::<i64>().map_err(|_| {
                syntax(
                    i + 1,
                    format!("{what} must be a whole number, found `{}`", f[k]),
                )
            })
        };
        let bucket = num(0, "bucket")? as u32;
        let w = num(2, "width")? as usize;
        let h = num(3, "height")? as usize;
        let start = Cell::new(num(4, "start x")? as i32, num(5, "start y")? as i32);
        let goal = Cell::new(num(6, "goal x")? as i32, num(7, "goal y")? as i32);
        let optimal: f64 = f[8].parse().map_err(|_| {
            syntax(
                i + 1,
                format!("optimal length must be a number, found `{}`", f[8]),
            )
        })?;
        if map_name.is_none() {
            map_name = Some(f[1].to_string());
            size = (w, h);
        }
        problems.push(Problem {
            bucket,
            start,
            goal,
            optimal,
        });
    }
    let map_name = map_name.ok_or_else(|| syntax(1, "no problems in the file".into()))?;
    // The old format stores a path like `maps/dao/arena.map`: only the file name counts.
    let file_name = map_name.rsplit(['/', '\\']).next().unwrap_or(&map_name);
    let map_path = path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(file_name);
    Ok(Scenario {
        map_path,
        width: size.0,
        height: size.1,
        problems,
    })
}
