//! The per-run series beside the results, as tidy CSV (one observation a row), for plots
//! and for anyone's own analysis:
//! - `curves.csv`: `planner, seed, run, episode, steps`, the moves of every learning episode;
//! - `paths.csv`: `planner, seed, run, layer, point, x_m, y_m`, in metres from the map's
//!   top-left corner, y downward: the route the planner learned and execution drives
//!   (`learned`, through its cells' centres), on a dynamic map the planning level's walk
//!   among the patrols (`walked`, ending at the collision cell when it met one), and the
//!   robot's travelled trajectory (`travelled`, thinned, see
//!   `exec::outcome::TRAJECTORY_STEP_RADII`).
//!
//! Both are pure functions of [`Results`], like the other reporters.

use crate::experiment::results::Results;

/// `curves.csv`.
pub fn curves_csv(results: &Results) -> String {
    let mut out = String::from("planner,seed,run,episode,steps\n");
    for r in results.records() {
        let name = csv_field(&results.planners[r.planner].name);
        for (i, steps) in r.episode_steps.iter().enumerate() {
            out.push_str(&format!("{name},{},{},{},{steps}\n", r.seed, r.run, i + 1));
        }
    }
    out
}

/// The layers of `paths.csv`, in the order each run lists them.
pub const PATH_LAYERS: [&str; 3] = ["learned", "walked", "travelled"];

/// `paths.csv`.
pub fn paths_csv(results: &Results) -> String {
    let cs = results.cell_size_m;
    let mut out = String::from("planner,seed,run,layer,point,x_m,y_m\n");
    let cells = |cells: &[crate::grid::Cell]| {
        let mut moved = cells.to_vec();
        moved.dedup();
        moved
            .iter()
            .map(|c| <[f64; 2]>::from(c.centre_m(cs)))
            .collect::<Vec<_>>()
    };
    for r in results.records() {
        let name = csv_field(&results.planners[r.planner].name);
        // On a static map the planning level's path is the learned route itself.
        let walked = if results.dynamic {
            cells(&r.path)
        } else {
            Vec::new()
        };
        let travelled = r
            .execution
            .as_ref()
            .map_or_else(Vec::new, |e| e.trajectory_m.clone());
        for (layer, points) in PATH_LAYERS
            .iter()
            .zip([cells(&r.learned), walked, travelled])
        {
            for (i, [x, y]) in points.iter().enumerate() {
                out.push_str(&format!(
                    "{name},{},{},{layer},{},{x:.4},{y:.4}\n",
                    r.seed,
                    r.run,
                    i + 1
                ));
            }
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
