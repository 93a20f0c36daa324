//! `amrlab map show`.

use super::{Failure, bad_input};
use amrlab::grid::{Cell, read_map};
use std::path::Path;

pub fn cmd_map_show(path: &Path, start: Option<Cell>, goal: Option<Cell>) -> Result<(), Failure> {
    let grid = read_map(path).map_err(|e| {
        bad_input(format!(
            "{}:{}:{}: {}",
            path.display(),
            e.line,
            e.column,
            e.message
        ))
    })?;
    for (label, c) in [("--start", start), ("--goal", goal)] {
        if let Some(c) = c {
            if !grid.in_bounds(c) {
                return Err(bad_input(format!(
                    "{label} {c} is off the {}x{} map",
                    grid.width(),
                    grid.height()
                )));
            }
            if grid.is_blocked(c) {
                return Err(bad_input(format!("{label} {c} is an obstacle")));
            }
        }
    }
    let mut out = String::with_capacity((grid.width() + 1) * grid.height());
    for y in 0..grid.height() as i32 {
        for x in 0..grid.width() as i32 {
            let c = Cell::new(x, y);
            out.push(if Some(c) == start {
                'S'
            } else if Some(c) == goal {
                'G'
            } else if grid.is_free(c) {
                '.'
            } else {
                '#'
            });
        }
        out.push('\n');
    }
    print!("{out}");
    println!(
        "{}x{}, {} free cells",
        grid.width(),
        grid.height(),
        grid.free_count()
    );
    Ok(())
}
