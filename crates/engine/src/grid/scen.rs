//! Moving AI `.scen` files (Sturtevant 2012): a `version 1` header (the oldest files have
//! none), then one problem a row: bucket, map, width, height, start x, start y, goal x,
//! goal y, optimal length. Fields are tab-separated; rows split on other whitespace are
//! accepted when that gives exactly 9 fields. The map field may be a path
//! (`maps/dao/arena.map` in the old arena file): only its file name counts, and the map is
//! found beside the `.scen`. Optimal lengths may be rounded (4-5 decimals in old files).
//! CRLF line ends, a byte-order mark and a missing final newline are accepted.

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
    /// The `.scen` file itself.
    pub path: PathBuf,
    /// The map it names, beside it.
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
    #[error(
        "{map}: the map is {map_size}, but {scen} has problems on a {scen_size} map: give \
         the map the scenario was made for"
    )]
    MapSize {
        map: PathBuf,
        scen: PathBuf,
        map_size: String,
        scen_size: String,
    },
}

/// Which rows of a scenario to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// Every row.
    All,
    /// The first `n` rows. Moving AI files are sorted by bucket (optimal length / 4), so
    /// these are the shortest problems of the file.
    First(usize),
    /// `n` rows spread evenly over the whole file, the first and the last included, so
    /// every bucket is represented (all rows when `n` is at least the file's length).
    Sample(usize),
}

impl Selection {
    /// The 0-based row indices it picks out of `rows` rows, in file order.
    pub fn indices(self, rows: usize) -> Vec<usize> {
        match self {
            Selection::All => (0..rows).collect(),
            Selection::First(n) => (0..n.min(rows)).collect(),
            Selection::Sample(n) if n >= rows => (0..rows).collect(),
            Selection::Sample(0) => Vec::new(),
            Selection::Sample(1) => vec![(rows - 1) / 2],
            // Rounded to the nearest row: n - 1 equal gaps from the first row to the last.
            Selection::Sample(n) => (0..n)
                .map(|k| (k * (rows - 1) + (n - 1) / 2) / (n - 1))
                .collect(),
        }
    }
}

impl Scenario {
    /// Load the map this scenario names, checking its size against the rows.
    pub fn load_map(&self) -> Result<Grid, ScenError> {
        self.load_map_from(&self.map_path)
    }

    /// Load the map from `path` instead of beside the `.scen` (the file may name a map
    /// that lives elsewhere), checking its size against the rows.
    pub fn load_map_from(&self, path: &Path) -> Result<Grid, ScenError> {
        let grid = read_map(path).map_err(|source| ScenError::Map {
            path: path.to_path_buf(),
            source,
        })?;
        if grid.width() != self.width || grid.height() != self.height {
            return Err(ScenError::MapSize {
                map: path.to_path_buf(),
                scen: self.path.clone(),
                map_size: format!("{}x{}", grid.width(), grid.height()),
                scen_size: format!("{}x{}", self.width, self.height),
            });
        }
        Ok(grid)
    }
}

/// Read a `.scen` file; the map path is resolved beside it (see the module doc).
pub fn read_scen(path: &Path) -> Result<Scenario, ScenError> {
    let text = crate::files::read_text(path, crate::files::MAX_MAP_BYTES).map_err(|source| {
        ScenError::Io {
            path: path.to_path_buf(),
            source,
        }
    })?;
    parse_scen(&text, path)
}

/// Parse the text of a `.scen` file. `path` names the file in errors, and its directory
/// is where the map is looked for.
pub fn parse_scen(text: &str, path: &Path) -> Result<Scenario, ScenError> {
    let syntax = |line: usize, message: String| ScenError::Syntax {
        path: path.to_path_buf(),
        line,
        message,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut problems = Vec::new();
    // (map field, width, height, line) of the first row: every row must agree.
    let mut first: Option<(String, usize, usize)> = None;
    for (i, raw) in text.split('\n').enumerate() {
        let line_no = i + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        if line.trim().is_empty() {
            continue;
        }
        if i == 0 && line.split_whitespace().next() == Some("version") {
            match line.split_whitespace().nth(1).map(str::parse::<f64>) {
                Some(Ok(v)) if v >= 1.0 => continue,
                _ => {
                    return Err(syntax(
                        line_no,
                        format!(
                            "expected `version 1`, found `{}`",
                            crate::ranges::excerpt(line.trim(), 40)
                        ),
                    ));
                }
            }
        }
        let tabbed: Vec<&str> = line.split('\t').collect();
        let f: Vec<&str> = if tabbed.len() == 9 {
            tabbed
        } else {
            line.split_whitespace().collect()
        };
        if f.len() != 9 {
            return Err(syntax(
                line_no,
                format!(
                    "expected 9 fields (bucket, map, width, height, start x, start y, goal x, \
                     goal y, optimal length), found {}",
                    f.len()
                ),
            ));
        }
        let whole = |k: usize, what: &str| -> Result<u32, ScenError> {
            f[k].trim().parse::<u32>().map_err(|_| {
                syntax(
                    line_no,
                    format!(
                        "{what} must be a whole number >= 0, found `{}`",
                        crate::ranges::excerpt(f[k], 40)
                    ),
                )
            })
        };
        let bucket = whole(0, "bucket")?;
        let (w, h) = (whole(2, "width")?, whole(3, "height")?);
        if w == 0 || h == 0 {
            return Err(syntax(line_no, format!("the map size {w}x{h} is empty")));
        }
        let (sx, sy) = (whole(4, "start x")?, whole(5, "start y")?);
        let (gx, gy) = (whole(6, "goal x")?, whole(7, "goal y")?);
        for (what, x, y) in [("start", sx, sy), ("goal", gx, gy)] {
            if x >= w || y >= h {
                return Err(syntax(
                    line_no,
                    format!("{what} ({x}, {y}) is off the {w}x{h} map"),
                ));
            }
        }
        let optimal = f[8]
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| {
                syntax(
                    line_no,
                    format!(
                        "optimal length must be a number >= 0, found `{}`",
                        crate::ranges::excerpt(f[8], 40)
                    ),
                )
            })?;
        let (map, w, h) = (f[1].trim(), w as usize, h as usize);
        match &first {
            None => first = Some((map.to_string(), w, h)),
            Some((m0, w0, h0)) if (m0.as_str(), *w0, *h0) != (map, w, h) => {
                return Err(syntax(
                    line_no,
                    format!(
                        "every row must name the same map: this row has `{map}` {w}x{h}, \
                         the first row `{m0}` {w0}x{h0}"
                    ),
                ));
            }
            Some(_) => {}
        }
        // Cells fit i32: the sizes are u32 and a map larger than 64 Mi cells is refused by
        // the map reader, but check rather than wrap.
        let cell = |x: u32, y: u32| -> Result<Cell, ScenError> {
            match (i32::try_from(x), i32::try_from(y)) {
                (Ok(x), Ok(y)) => Ok(Cell::new(x, y)),
                _ => Err(syntax(line_no, format!("cell ({x}, {y}) is too large"))),
            }
        };
        problems.push(Problem {
            bucket,
            start: cell(sx, sy)?,
            goal: cell(gx, gy)?,
            optimal,
        });
    }
    let (map_name, width, height) =
        first.ok_or_else(|| syntax(1, "no problems in the file".into()))?;
    // The old format stores a path like `maps/dao/arena.map`: only the file name counts.
    let file_name = map_name.rsplit(['/', '\\']).next().unwrap_or(&map_name);
    let map_path = path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(file_name);
    Ok(Scenario {
        path: path.to_path_buf(),
        map_path,
        width,
        height,
        problems,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, ScenError> {
        parse_scen(text, Path::new("dir/x.map.scen"))
    }

    fn line_of(e: ScenError) -> usize {
        match e {
            ScenError::Syntax { line, .. } => line,
            other => panic!("expected a syntax error, got {other}"),
        }
    }

    #[test]
    fn new_form_with_version_line() {
        let s = parse(
            "version 1\n0\tarena2.map\t281\t209\t99\t159\t101\t162\t3.82842712\n\
             3\tarena2.map\t281\t209\t5\t6\t5\t6\t0.00000000\n",
        )
        .unwrap();
        assert_eq!(s.map_path, Path::new("dir/arena2.map"));
        assert_eq!((s.width, s.height), (281, 209));
        assert_eq!(s.problems.len(), 2);
        let p = &s.problems[0];
        assert_eq!(
            (p.bucket, p.start, p.goal),
            (0, Cell::new(99, 159), Cell::new(101, 162))
        );
        assert!((p.optimal - 3.82842712).abs() < 1e-12);
        assert_eq!((s.problems[1].bucket, s.problems[1].optimal), (3, 0.0));
    }

    #[test]
    fn old_form_map_path_rounded_lengths_crlf_no_header_no_final_newline() {
        // The old arena file: the map field is a path, lengths have 0-5 decimals.
        let rows = "0\tmaps/dao/arena.map\t49\t49\t1\t11\t1\t12\t1\r\n\
                    0\tmaps/dao/arena.map\t49\t49\t1\t13\t4\t12\t3.41421";
        for text in [rows.to_string(), format!("version 1.0\r\n{rows}")] {
            let s = parse(&text).unwrap();
            assert_eq!(s.map_path, Path::new("dir/arena.map"));
            assert_eq!(s.problems.len(), 2);
            assert_eq!(s.problems[0].optimal, 1.0);
            assert_eq!(s.problems[1].optimal, 3.41421);
            assert_eq!(s.problems[1].goal, Cell::new(4, 12));
        }
        // Space-separated rows, a Windows map path and a BOM.
        let s = parse("\u{feff}version 1\n1 maps\\dao\\arena.map 49 49 1 2 3 4 2.5\n").unwrap();
        assert_eq!(s.map_path, Path::new("dir/arena.map"));
        assert_eq!(s.problems[0].bucket, 1);
    }

    #[test]
    fn a_sample_spans_the_file_and_first_takes_the_head() {
        assert_eq!(Selection::Sample(5).indices(9), [0, 2, 4, 6, 8]);
        assert_eq!(Selection::Sample(3).indices(10), [0, 5, 9]);
        assert_eq!(Selection::Sample(1).indices(10), [4]);
        assert_eq!(Selection::Sample(0).indices(10), Vec::<usize>::new());
        assert_eq!(Selection::Sample(20).indices(4), [0, 1, 2, 3]);
        assert_eq!(Selection::First(3).indices(10), [0, 1, 2]);
        assert_eq!(Selection::First(30).indices(2), [0, 1]);
        assert_eq!(Selection::All.indices(3), [0, 1, 2]);
        // 16 of 910 rows: strictly increasing, first and last row included.
        let s = Selection::Sample(16).indices(910);
        assert_eq!((s.len(), s[0], s[15]), (16, 0, 909));
        assert!(s.windows(2).all(|w| w[1] > w[0] && w[1] - w[0] <= 61));
    }

    #[test]
    fn faults_name_the_line() {
        let row = "0\ta.map\t4\t4\t0\t0\t1\t1\t1.41421356";
        assert_eq!(line_of(parse("").unwrap_err()), 1);
        assert_eq!(line_of(parse("version one\n").unwrap_err()), 1);
        assert_eq!(
            line_of(parse(&format!("version 1\n{row}\n0\ta.map\t4\t4\t0\t0\n")).unwrap_err()),
            3
        );
        let bad = [
            "x\ta.map\t4\t4\t0\t0\t1\t1\t1",   // bucket
            "0\ta.map\t-4\t4\t0\t0\t1\t1\t1",  // negative width
            "0\ta.map\t0\t4\t0\t0\t0\t0\t0",   // empty map
            "0\ta.map\t4\t4\t4\t0\t1\t1\t1",   // start off the map
            "0\ta.map\t4\t4\t0\t0\t1\t9\t1",   // goal off the map
            "0\ta.map\t4\t4\t0\t0\t1\t1\tnan", // length not finite
            "0\ta.map\t4\t4\t0\t0\t1\t1\t-1",  // negative length
            "0\tb.map\t4\t4\t0\t0\t1\t1\t1",   // another map
            "0\ta.map\t5\t4\t0\t0\t1\t1\t1",   // another size
        ];
        for b in bad {
            let e = parse(&format!("version 1\n{row}\n{b}\n")).unwrap_err();
            assert!(e.to_string().starts_with("dir/x.map.scen:3: "), "{b}: {e}");
        }
    }
}
