//! The per-run series beside the results, as tidy CSV (one observation a row), for plots
//! and for anyone's own analysis:
//! - `curves.csv`: `planner, run, episode, steps`, the moves of every learning episode;
//! - `paths.csv`: `planner, run, layer, point, x_m, y_m`, the planned path (`planned`: the
//!   cells walked at planning level, through their centres) and the robot's travelled
//!   trajectory (`travelled`, thinned, see `exec::outcome::TRAJECTORY_STEP_RADII`), in
//!   metres from the map's top-left corner, y downward.
//!
//! Both are pure functions of [`Results`], like the other reporters.

use crate::experiment::results::Results;

/// `curves.csv`.
pub fn curves_csv(results: &Results) -> String {
    let mut out = String::from("planner,run,episode,steps\n");
    for r in results.records() {
        let name = csv_field(&results.planners[r.planner].name);
        for (i, steps) in r.episode_steps.iter().enumerate() {
            out.push_str(&format!("{name},{},{},{steps}\n", r.run, i + 1));
        }
    }
    out
}

/// `paths.csv`.
pub fn paths_csv(results: &Results) -> String {
    let cs = results.cell_size_m;
    let mut out = String::from("planner,run,layer,point,x_m,y_m\n");
    for r in results.records() {
        let name = csv_field(&results.planners[r.planner].name);
        let mut planned = r.path.clone();
        planned.dedup();
        let centres = planned.iter().map(|c| <[f64; 2]>::from(c.centre_m(cs)));
        for (i, [x, y]) in centres.enumerate() {
            out.push_str(&format!(
                "{name},{},planned,{},{x:.4},{y:.4}\n",
                r.run,
                i + 1
            ));
        }
        let travelled = r.execution.iter().flat_map(|e| e.trajectory_m.iter());
        for (i, [x, y]) in travelled.enumerate() {
            out.push_str(&format!(
                "{name},{},travelled,{},{x:.4},{y:.4}\n",
                r.run,
                i + 1
            ));
        }
    }
    out
}

/// A CSV field: quoted when it holds a comma, a quote or a line break (planner names are
/// free text).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::csv_field;

    #[test]
    fn fields_are_quoted_only_when_needed() {
        assert_eq!(csv_field("A*"), "A*");
        assert_eq!(csv_field("QL, tuned"), "\"QL, tuned\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
