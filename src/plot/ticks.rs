//! The execution ticks of `amrlab run --trace FILE`, read by column name (the header is the
//! schema and gains columns): per (planner, run), each tick's time and the poses of the
//! robots, robot 0 the AMR and robots 1.. the patrols (`r{i}_x_m`, `r{i}_y_m`,
//! `r{i}_heading_rad`; an empty field is a robot not seen at that tick).

use super::PlotError;
use std::collections::BTreeMap;
use std::path::Path;

/// A robot's pose: x and y in metres, heading in radians.
pub type Pose = (f64, f64, f64);

#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    pub tick: u32,
    pub time_s: f64,
    /// Robot i's pose, `None` when the trace has none at this tick.
    pub poses: Vec<Option<Pose>>,
}

/// Every tick of a trace, by planner name and run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ticks {
    pub runs: BTreeMap<(String, u32), Vec<Tick>>,
    /// The file read, for messages.
    pub source: String,
}

/// The columns a trace must have besides the robots'.
const REQUIRED: [&str; 4] = ["planner", "run", "tick", "time_s"];

impl Ticks {
    pub fn read(path: &Path) -> Result<Ticks, PlotError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            PlotError::BadInput(format!(
                "{}: {e}; a trace comes from `amrlab run EXP.toml --trace FILE`",
                path.display()
            ))
        })?;
        Ticks::parse(&text, &path.display().to_string())
    }

    pub fn parse(text: &str, source: &str) -> Result<Ticks, PlotError> {
        let bad = |line: u64, what: String| PlotError::BadInput(format!("{source}:{line}: {what}"));
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map_err(|e| bad(1, format!("not a CSV trace: {e}")))?
            .clone();
        let col = |name: &str| header.iter().position(|h| h == name);
        let mut fixed = [0usize; 4];
        for (slot, name) in fixed.iter_mut().zip(REQUIRED) {
            *slot = col(name).ok_or_else(|| {
                bad(
                    1,
                    format!(
                        "no `{name}` column; a trace of `amrlab run --trace` has {}",
                        REQUIRED.join(", ")
                    ),
                )
            })?;
        }
        // Robots 0, 1, ... as long as their x, y and heading columns are there.
        let mut robots: Vec<[usize; 3]> = Vec::new();
        while let (Some(x), Some(y), Some(h)) = (
            col(&format!("r{}_x_m", robots.len())),
            col(&format!("r{}_y_m", robots.len())),
            col(&format!("r{}_heading_rad", robots.len())),
        ) {
            robots.push([x, y, h]);
        }
        if robots.is_empty() {
            return Err(bad(
                1,
                "no robot columns (r0_x_m, r0_y_m, r0_heading_rad)".into(),
            ));
        }
        let mut runs: BTreeMap<(String, u32), Vec<Tick>> = BTreeMap::new();
        for (i, row) in reader.records().enumerate() {
            let line = i as u64 + 2;
            let row = row.map_err(|e| bad(line, e.to_string()))?;
            let field = |k: usize, name: &str| -> Result<&str, PlotError> {
                row.get(k)
                    .ok_or_else(|| bad(line, format!("no `{name}` field")))
            };
            let number = |k: usize, name: &str| -> Result<Option<f64>, PlotError> {
                let f = field(k, name)?.trim();
                if f.is_empty() {
                    return Ok(None);
                }
                f.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(Some)
                    .ok_or_else(|| bad(line, format!("`{name}` = `{f}` is not a number")))
            };
            let int = |k: usize, name: &str| -> Result<u32, PlotError> {
                let f = field(k, name)?.trim();
                f.parse::<u32>()
                    .map_err(|_| bad(line, format!("`{name}` = `{f}` is not a whole number")))
            };
            let planner = field(fixed[0], "planner")?.to_string();
            let run = int(fixed[1], "run")?;
            let tick = int(fixed[2], "tick")?;
            let time_s =
                number(fixed[3], "time_s")?.ok_or_else(|| bad(line, "an empty `time_s`".into()))?;
            let mut poses = Vec::with_capacity(robots.len());
            for (r, [x, y, h]) in robots.iter().enumerate() {
                let x = number(*x, &format!("r{r}_x_m"))?;
                let y = number(*y, &format!("r{r}_y_m"))?;
                let h = number(*h, &format!("r{r}_heading_rad"))?;
                poses.push(match (x, y) {
                    (Some(x), Some(y)) => Some((x, y, h.unwrap_or(0.0))),
                    _ => None,
                });
            }
            runs.entry((planner, run)).or_default().push(Tick {
                tick,
                time_s,
                poses,
            });
        }
        Ok(Ticks {
            runs,
            source: source.to_string(),
        })
    }

    /// The ticks of `planner`'s run `run`, in tick order.
    pub fn of(&self, planner: &str, run: u32) -> Option<&[Tick]> {
        self.runs
            .get(&(planner.to_string(), run))
            .map(Vec::as_slice)
    }

    /// What the trace holds, for a message: `QL runs 1-3, DOQL runs 1-3`.
    pub fn contents(&self) -> String {
        let mut by: BTreeMap<&str, Vec<u32>> = BTreeMap::new();
        for (p, r) in self.runs.keys() {
            by.entry(p.as_str()).or_default().push(*r);
        }
        let parts: Vec<String> = by
            .iter()
            .map(|(p, rs)| {
                let (a, b) = (
                    rs.first().copied().unwrap_or(0),
                    rs.last().copied().unwrap_or(0),
                );
                if a == b {
                    format!("{p} run {a}")
                } else {
                    format!("{p} runs {a}-{b}")
                }
            })
            .collect();
        if parts.is_empty() {
            "no ticks".into()
        } else {
            parts.join(", ")
        }
    }
}

/// For each patrol (robots 1..), the tick at which it came closest to the AMR: the moment
/// the robot passed it. `None` for a patrol never seen beside the AMR.
pub fn closest_passes(ticks: &[Tick]) -> Vec<Option<usize>> {
    let robots = ticks.iter().map(|t| t.poses.len()).max().unwrap_or(0);
    (1..robots)
        .map(|j| {
            ticks
                .iter()
                .enumerate()
                .filter_map(|(i, t)| {
                    let a = t.poses.first().copied().flatten()?;
                    let b = t.poses.get(j).copied().flatten()?;
                    Some((i, (a.0 - b.0).hypot(a.1 - b.1)))
                })
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .map(|(i, _)| i)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACE: &str = "planner,run,tick,time_s,mode,extra,r0_x_m,r0_y_m,r0_heading_rad,r0_left,r1_x_m,r1_y_m,r1_heading_rad\n\
        QL,1,0,0.0,follow,a,0.0,0.0,0.0,1,1.0,0.0,0\n\
        QL,1,1,0.05,follow,b,0.5,0.0,0.0,1,0.6,0.1,0\n\
        QL,1,2,0.10,follow,c,1.0,0.0,0.0,,,,\n";

    #[test]
    fn read_by_name_and_the_closest_pass() {
        let t = Ticks::parse(TRACE, "t.csv").unwrap();
        let run = t.of("QL", 1).unwrap();
        assert_eq!(run.len(), 3);
        assert_eq!(run[1].poses[1], Some((0.6, 0.1, 0.0)));
        assert_eq!(run[2].poses[1], None, "an empty field: not seen");
        assert_eq!(closest_passes(run), vec![Some(1)]);
        assert_eq!(t.contents(), "QL run 1");
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let e = Ticks::parse("planner,run,tick\nQL,1,0\n", "t.csv").unwrap_err();
        assert!(e.to_string().contains("t.csv:1: no `time_s` column"), "{e}");
        let bad = TRACE.replace("0.05", "soon");
        let e = Ticks::parse(&bad, "t.csv").unwrap_err();
        assert!(e.to_string().contains("t.csv:3: `time_s` = `soon`"), "{e}");
    }
}
