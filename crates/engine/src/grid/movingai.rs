//! Moving AI `.map` files (Sturtevant 2012): `type octile`, `height H`, `width W`, `map`,
//! then H rows of W characters. `.`, `G` and `S` are passable; `@`, `O`, `T` and `W` are
//! blocked (water stops a ground robot). CRLF line ends and a missing final newline are fine.

use super::{Cell, Grid};
use std::path::Path;

/// A malformed map, with the 1-based line and column of the fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct MapError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

fn err(line: usize, column: usize, message: impl Into<String>) -> MapError {
    MapError {
        line,
        column,
        message: message.into(),
    }
}

/// The largest map, in cells (64 Mi).
pub const MAX_CELLS: usize = 64 * 1024 * 1024;

/// Read a map file; I/O errors become line-0 errors carrying the OS message.
pub fn read_map(path: &Path) -> Result<Grid, MapError> {
    let text = crate::files::read_text(path, crate::files::MAX_MAP_BYTES)
        .map_err(|e| err(0, 0, format!("cannot read: {e}")))?;
    parse_map(&text)
}

fn header_value(lines: &[&str], i: usize, key: &str) -> Result<usize, MapError> {
    let line = lines.get(i).copied().unwrap_or("");
    let mut parts = line.split_whitespace();
    match (parts.next(), parts.next(), parts.next()) {
        (Some(k), Some(v), None) if k == key => v.parse::<usize>().map_err(|_| {
            err(
                i + 1,
                line.find(v).unwrap_or(0) + 1,
                format!(
                    "`{key}` must be a whole number, found `{}`",
                    crate::ranges::excerpt(v, 40)
                ),
            )
        }),
        _ => Err(err(
            i + 1,
            1,
            format!(
                "expected `{key} N`, found `{}`",
                crate::ranges::excerpt(line.trim(), 40)
            ),
        )),
    }
}

/// Parse the text of a `.map` file.
pub fn parse_map(text: &str) -> Result<Grid, MapError> {
    let lines: Vec<&str> = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .collect();
    match lines.first().map(|l| l.trim()) {
        Some(l) if l.split_whitespace().next() == Some("type") => {}
        _ => return Err(err(1, 1, "expected `type octile` on the first line")),
    }
    let height = header_value(&lines, 1, "height")?;
    let width = header_value(&lines, 2, "width")?;
    if width == 0 || height == 0 {
        return Err(err(2, 1, "the map must be at least 1x1"));
    }
    match width.checked_mul(height) {
        Some(cells) if cells <= MAX_CELLS => {}
        _ => {
            return Err(err(
                2,
                1,
                format!(
                    "the map would have {height} x {width} cells; the limit is {MAX_CELLS} (64 Mi)"
                ),
            ));
        }
    }
    if lines.get(3).map(|l| l.trim()) != Some("map") {
        return Err(err(4, 1, "expected the line `map` before the rows"));
    }
    // Every row is a line: a header that promises more rows than the file has is refused
    // before the grid is allocated.
    // A final newline leaves one empty string after the last row: that is no row.
    let final_newline = lines.len() > 4 && lines.last() == Some(&"");
    let rows = lines.len().saturating_sub(4) - usize::from(final_newline);
    if rows < height {
        return Err(err(
            5 + rows,
            1,
            format!("the header says {height} rows, the file has {rows}"),
        ));
    }
    let mut grid = Grid::new(width, height);
    for y in 0..height {
        let line_no = 5 + y;
        // A final newline leaves one empty string after the last row: that is no row.
        let at_end = 4 + y + 1 == lines.len() && lines[4 + y].is_empty();
        let Some(row) = lines.get(4 + y).filter(|_| !at_end) else {
            return Err(err(
                line_no,
                1,
                format!("the header says {height} rows, the file has {y}"),
            ));
        };
        let n = row.chars().count();
        if n != width {
            return Err(err(
                line_no,
                n.min(width) + 1,
                format!("row {y} has {n} characters, the header says width {width}"),
            ));
        }
        for (x, ch) in row.chars().enumerate() {
            let blocked = match ch {
                '.' | 'G' | 'S' => false,
                '@' | 'O' | 'T' | 'W' => true,
                other => {
                    return Err(err(
                        line_no,
                        x + 1,
                        format!(
                            "unknown terrain `{other}` (allowed: . G S passable, @ O T W blocked)"
                        ),
                    ));
                }
            };
            grid.set_blocked(Cell::new(x as i32, y as i32), blocked);
        }
    }
    if let Some((i, extra)) = lines
        .iter()
        .enumerate()
        .skip(4 + height)
        .find(|(_, l)| !l.trim().is_empty())
    {
        return Err(err(
            i + 1,
            1,
            format!(
                "more rows than the header's height {height}: `{}`",
                extra.chars().take(20).collect::<String>()
            ),
        ));
    }
    Ok(grid)
}

/// Write a grid as a `.map` text (`.` free, `@` blocked, LF line ends).
pub fn write_map(grid: &Grid) -> String {
    let mut out = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        grid.height(),
        grid.width()
    );
    for y in 0..grid.height() as i32 {
        for x in 0..grid.width() as i32 {
            out.push(if grid.is_free(Cell::new(x, y)) {
                '.'
            } else {
                '@'
            });
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let g = Grid::from_ascii(&["..@", "T.."]);
        let text = write_map(&g);
        assert_eq!(parse_map(&text).unwrap(), g);
    }

    #[test]
    fn crlf_and_no_final_newline() {
        let g = parse_map("type octile\r\nheight 2\r\nwidth 2\r\nmap\r\n.@\r\nGS").unwrap();
        assert!(g.is_blocked(Cell::new(1, 0)));
        assert!(g.is_free(Cell::new(0, 1)) && g.is_free(Cell::new(1, 1)));
    }

    #[test]
    fn faults_name_line_and_column() {
        let e = parse_map("type octile\nheight 2\nwidth 3\nmap\n...\n.x.\n").unwrap_err();
        assert_eq!((e.line, e.column), (6, 2));
        let e = parse_map("type octile\nheight 2\nwidth 3\nmap\n...\n..\n").unwrap_err();
        assert_eq!(e.line, 6);
        let e = parse_map("type octile\nheight two\nwidth 3\nmap\n").unwrap_err();
        assert_eq!(e.line, 2);
        let e = parse_map("type octile\nheight 3\nwidth 1\nmap\n.\n.\n").unwrap_err();
        assert!(e.message.contains("3 rows"), "{e}");
    }
}
