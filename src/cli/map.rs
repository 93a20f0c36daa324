//! `amrlab map show`.

use super::{Failure, bad_input};
use amrlab_engine::grid::{Cell, Grid, read_map, write_map};
use std::path::Path;

/// The map with column numbers above (tens, then units) and row numbers on the left: for
/// reading coordinates off, not for reading back.
fn with_rulers(grid: &Grid, mark: impl Fn(Cell) -> char) -> String {
    let w = grid.width();
    let pad = (grid.height().saturating_sub(1)).to_string().len();
    let mut out = String::new();
    let digits = w.saturating_sub(1).to_string().len();
    for place in (0..digits).rev() {
        let p = 10usize.pow(place as u32);
        let line: String = (0..w)
            .map(|x| {
                // Units on every column; tens, hundreds, ... where they change.
                if place == 0 || (x % 10 == 0 && x >= p) {
                    char::from(b'0' + ((x / p) % 10) as u8)
                } else {
                    ' '
                }
            })
            .collect();
        out.push_str(format!("{}{line}", " ".repeat(pad + 1)).trim_end());
        out.push('\n');
    }
    for y in 0..grid.height() {
        out.push_str(&format!("{y:>pad$} "));
        for x in 0..w {
            out.push(mark(Cell::new(x as i32, y as i32)));
        }
        out.push('\n');
    }
    out
}

pub fn cmd_map_show(
    path: &Path,
    start: Option<Cell>,
    goal: Option<Cell>,
    rulers: bool,
) -> Result<(), Failure> {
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
    // `S` and `G` are passable terrain in the Moving AI format (swamp, ground), so the
    // marked map still reads back as the same grid.
    let mark = |c: Cell| {
        if Some(c) == start {
            'S'
        } else if Some(c) == goal {
            'G'
        } else if grid.is_free(c) {
            '.'
        } else {
            '@'
        }
    };
    let text = if rulers {
        with_rulers(&grid, mark)
    } else {
        let plain = write_map(&grid);
        let (header, rows) = plain.split_at(plain.find("map\n").map_or(0, |i| i + 4));
        let marked: String = rows
            .lines()
            .enumerate()
            .flat_map(|(y, row)| {
                row.char_indices()
                    .map(move |(x, _)| mark(Cell::new(x as i32, y as i32)))
                    .chain(['\n'])
            })
            .collect();
        format!("{header}{marked}")
    };
    print!("{text}");
    eprintln!(
        "{}x{}, {} free cells{}",
        grid.width(),
        grid.height(),
        grid.free_count(),
        if rulers {
            " (with rulers: not a .map file)"
        } else {
            ""
        }
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rulers_number_columns_and_rows() {
        let g = Grid::from_ascii(&["............", ".@.........."]);
        let text = with_rulers(&g, |c| if g.is_free(c) { '.' } else { '@' });
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "            1");
        assert_eq!(lines[1], "  012345678901");
        assert_eq!(lines[3], "1 .@..........");
    }
}
