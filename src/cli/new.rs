//! `amrlab new NAME [--map FILE]`: a commented experiment template that passes `check`.

use super::{Failure, bad_input, failed};
use amrlab_engine::experiment::spec;
use amrlab_engine::grid::{Cell, Grid, read_map, write_map};
use amrlab_engine::plan::registry::Registry;
use std::collections::VecDeque;
use std::path::{Component, Path, PathBuf};

/// The map `new` writes when none is given: two walls between the start (bottom left) and
/// the goal (top right).
fn starter_map() -> Grid {
    let mut rows = vec![String::new(); 16];
    for (y, row) in rows.iter_mut().enumerate() {
        *row = (0..24)
            .map(|x| {
                let wall = (x == 8 && y <= 10) || (x == 16 && y >= 5);
                if wall { '@' } else { '.' }
            })
            .collect();
    }
    let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
    Grid::from_ascii(&refs)
}

/// Start and goal on `grid`: the free cell nearest the bottom-left corner, and the free
/// cell farthest from it in moves (breadth first over the legal moves).
fn start_and_goal(grid: &Grid) -> Option<(Cell, Cell)> {
    let h = grid.height() as i32;
    let start = (0..grid.width() as i32)
        .flat_map(|x| (0..h).map(move |y| Cell::new(x, y)))
        .filter(|&c| grid.is_free(c))
        .min_by_key(|c| (c.x + (h - 1 - c.y), c.x))?;
    let mut dist = vec![u32::MAX; grid.len()];
    dist[grid.index(start)] = 0;
    let mut queue = VecDeque::from([start]);
    let mut far = start;
    while let Some(c) = queue.pop_front() {
        let d = dist[grid.index(c)];
        if d > dist[grid.index(far)] {
            far = c;
        }
        for (_, n) in grid.neighbours(c) {
            if dist[grid.index(n)] == u32::MAX {
                dist[grid.index(n)] = d + 1;
                queue.push_back(n);
            }
        }
    }
    (far != start).then_some((start, far))
}

/// `to` relative to the folder `from` (both made absolute first), for the `map` key.
fn relative(to: &Path, from: &Path) -> PathBuf {
    let abs = |p: &Path| -> Vec<std::ffi::OsString> {
        std::path::absolute(p)
            .unwrap_or_else(|_| p.to_path_buf())
            .components()
            .filter(|c| !matches!(c, Component::CurDir))
            .map(|c| c.as_os_str().to_os_string())
            .collect()
    };
    let (to, from) = (abs(to), abs(from));
    let common = to.iter().zip(&from).take_while(|(a, b)| a == b).count();
    let mut out: PathBuf = from[common..]
        .iter()
        .map(|_| Component::ParentDir)
        .collect();
    out.extend(&to[common..]);
    out
}

/// Every parameter of a planner kind with its default, as commented TOML lines.
fn planner_defaults(kind: &str) -> String {
    let registry = Registry::builtin();
    let Some(config) = registry
        .get(kind)
        .and_then(|k| k.configure(toml::Table::new()).ok())
    else {
        return String::new();
    };
    let Ok(toml::Value::Table(t)) = toml::Value::try_from(config.params()) else {
        return String::new();
    };
    t.iter().map(|(k, v)| format!("# {k} = {v}\n")).collect()
}

fn template(name: &str, map: &str, start: Cell, goal: Cell) -> String {
    format!(
        r#"# {name}: an amrlab experiment. `amrlab check {name}.toml` checks it, `amrlab run
# {name}.toml` runs it, `amrlab {name}.toml` opens it in the console. Every key is in the
# README (Experiment files); unknown keys are refused.
name = "{name}"
description = "QL against DMMTQL, with A* as the optimum"
map = "{map}"            # a Moving AI .map file, relative to this file
start = [{sx}, {sy}]             # cells: (0, 0) is top left, y grows downward
goal = [{gx}, {gy}]
seed = 1                   # the random seed; the same seed gives the same results
runs = 10                  # runs per planner
cell_size_m = 0.05         # metres per cell, for the robots
# corner_rule = "no-cut"   # or "cut-one", "cut-both": may a diagonal pass a blocked corner
# inflate_cells = 0        # enlarge obstacles by this many cells (a safety margin)
reference = "DMMTQL"       # improvement % is measured against this planner

# One [[planner]] per planner; `kind` is ql, dmmtql, doql or astar, `name` is free.
[[planner]]
name = "QL"
kind = "ql"
# The parameters and their defaults:
{ql}
[[planner]]
name = "DMMTQL"
kind = "dmmtql"
{dmmtql}
[[planner]]
name = "A*"
kind = "astar"

# Dynamic obstacles: robots patrolling a polyline of cells, back and forth (use kind =
# "doql" to plan among them).
# [[dynamic_obstacle]]
# path = [[10, 2], [10, 12]]
# speed = 1.0              # cells per step
# random_phase = true      # start at a seeded point of the patrol

# Drive every plan on simulated Tiny:bit robots (the paper's real-world level); every key
# has a default (README: Experiment files). Remove the table to plan only.
[execution]

# [robot]                  # the micro:bit link instead of the simulator
# backend = "microbit"
# port = "/dev/ttyACM0"    # absent: found by USB id

# Reported values to show beside amrlab's (e.g. a paper's), by results key:
# [paper]
# source = "where the values are from"
# [paper.planning.path_length]
# table = 9
# values = {{ QL = 48.80, DMMTQL = 34.94 }}
# improvement_pct = {{ QL = 28.39, DMMTQL = 0.00 }}
"#,
        sx = start.x,
        sy = start.y,
        gx = goal.x,
        gy = goal.y,
        ql = planner_defaults("ql"),
        dmmtql = planner_defaults("dmmtql"),
    )
}

pub fn cmd_new(name: &str, map: Option<&Path>) -> Result<(), Failure> {
    let file = PathBuf::from(if name.ends_with(".toml") {
        name.to_string()
    } else {
        format!("{name}.toml")
    });
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.trim().is_empty())
        .ok_or_else(|| bad_input(format!("`{name}` is no file name; try `amrlab new demo`")))?;
    if file.exists() {
        return Err(bad_input(format!(
            "{} exists; choose another name or remove it",
            file.display()
        )));
    }
    let dir = file
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(bad_input(format!(
            "{}: there is no folder {}; make it first (mkdir -p {}) or give a name in an existing folder",
            file.display(),
            dir.display(),
            dir.display()
        )));
    }
    let (grid, map_path, new_map) = match map {
        Some(m) => {
            let grid = read_map(m).map_err(|e| {
                bad_input(format!(
                    "{}:{}:{}: {}",
                    m.display(),
                    e.line,
                    e.column,
                    e.message
                ))
            })?;
            (grid, m.to_path_buf(), false)
        }
        None => {
            let m = file.with_file_name(format!("{stem}.map"));
            if m.exists() {
                return Err(bad_input(format!(
                    "{} exists; give it with --map, or choose another name",
                    m.display()
                )));
            }
            (starter_map(), m, true)
        }
    };
    let (start, goal) = start_and_goal(&grid).ok_or_else(|| {
        bad_input(format!(
            "{}: no two connected free cells for a start and a goal",
            map_path.display()
        ))
    })?;
    let rel = relative(&map_path, dir);
    let text = template(
        &stem,
        &rel.to_string_lossy().replace('\\', "/"),
        start,
        goal,
    );
    let write = |path: &Path, bytes: &str| {
        std::fs::write(path, bytes)
            .map_err(|e| bad_input(format!("cannot write {}: {e}", path.display())))
    };
    if new_map {
        write(&map_path, &write_map(&grid))?;
    }
    write(&file, &text)?;
    // The template must pass `check`: anything else is our bug, said plainly.
    if let Err(e) = spec::load(&file) {
        return Err(failed(format!(
            "the template does not check (please report): {e}"
        )));
    }
    println!(
        "wrote {}{}; try `amrlab check {}` and `amrlab run {}`",
        file.display(),
        if new_map {
            format!(" and {}", map_path.display())
        } else {
            String::new()
        },
        file.display(),
        file.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_bottom_left_goal_farthest() {
        let g = starter_map();
        let (s, t) = start_and_goal(&g).expect("connected");
        assert_eq!(s, Cell::new(0, 15));
        assert!(t.x > 16, "the goal is past the second wall: {t}");
        let walled = Grid::from_ascii(&[".@", "@@"]);
        assert_eq!(start_and_goal(&walled), None);
    }

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative(Path::new("maps/a.map"), Path::new("exp")),
            PathBuf::from("../maps/a.map")
        );
        assert_eq!(
            relative(Path::new("a.map"), Path::new(".")),
            PathBuf::from("a.map")
        );
    }
}
