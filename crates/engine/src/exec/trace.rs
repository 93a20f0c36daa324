//! The execution trace as CSV (`amrlab run --trace FILE`): one row per control tick,
//! `planner,run,tick,time_s,mode,plan_mode,recovery,recovery_event,cell_x,cell_y,next_x,next_y,deviation_m`, then
//! per robot i `r{i}_x_m,r{i}_y_m,r{i}_heading_rad,r{i}_left,r{i}_right,r{i}_error`.
//! An absent value (no detection, no command, no recovery transition) is an empty field;
//! `recovery_event` is `from->to: reason` for each transition of recovery at that tick.

use super::outcome::TickRecord;
use std::io::Write;

/// The header for `robots` robots.
pub fn header(robots: usize) -> Vec<String> {
    let mut h: Vec<String> = [
        "planner",
        "run",
        "tick",
        "time_s",
        "mode",
        "plan_mode",
        "recovery",
        "recovery_event",
        "cell_x",
        "cell_y",
        "next_x",
        "next_y",
        "deviation_m",
    ]
    .map(String::from)
    .to_vec();
    for i in 0..robots {
        for f in ["x_m", "y_m", "heading_rad", "left", "right", "error"] {
            h.push(format!("r{i}_{f}"));
        }
    }
    h
}

/// The fields of one tick of run `run` of `planner`, in the order of [`header`].
pub fn row(planner: &str, run: u32, t: &TickRecord) -> Vec<String> {
    let mut r = vec![
        planner.to_string(),
        run.to_string(),
        t.tick.to_string(),
        format!("{:.4}", t.time_s),
        t.mode.as_str().to_string(),
        t.plan_mode.as_str().to_string(),
        t.recovery.as_str().to_string(),
        t.recovery_events
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("; "),
        t.cell.x.to_string(),
        t.cell.y.to_string(),
        t.next_cell.x.to_string(),
        t.next_cell.y.to_string(),
        format!("{:.5}", t.deviation_m),
    ];
    for (i, p) in t.poses.iter().enumerate() {
        let cmd = t.commands.iter().find(|c| usize::from(c.robot) == i);
        r.push(format!("{:.5}", p.x_m));
        r.push(format!("{:.5}", p.y_m));
        r.push(format!("{:.5}", p.heading_rad));
        r.push(cmd.map_or(String::new(), |c| c.left.to_string()));
        r.push(cmd.map_or(String::new(), |c| c.right.to_string()));
        r.push(
            t.errors
                .get(i)
                .copied()
                .flatten()
                .map_or(String::new(), |e| format!("{e}")),
        );
    }
    r
}

/// Streams tick rows as CSV; the header comes before the first row.
pub struct TraceWriter<W: Write> {
    csv: csv::Writer<W>,
    robots: Option<usize>,
}

impl<W: Write> TraceWriter<W> {
    pub fn new(w: W) -> Self {
        TraceWriter {
            csv: csv::Writer::from_writer(w),
            robots: None,
        }
    }

    pub fn write(&mut self, planner: &str, run: u32, t: &TickRecord) -> csv::Result<()> {
        if self.robots.is_none() {
            self.csv.write_record(header(t.poses.len()))?;
            self.robots = Some(t.poses.len());
        }
        self.csv.write_record(row(planner, run, t))
    }

    /// Flush and hand back the writer.
    pub fn finish(self) -> csv::Result<W> {
        self.csv
            .into_inner()
            .map_err(|e| csv::Error::from(e.into_error()))
    }
}
