//! What an experiment may cost before it starts: learning steps per run, control ticks per
//! execution and memory. Each key is in its range ([`super::bounds`]), but ranges alone do
//! not bound products (a 64 Mi-cell map learned for a million episodes), so the loader and
//! `amrlab run` refuse an experiment that would exceed these limits, saying by how much.

use super::definition::Experiment;

/// Learning steps one planner may take in one run (about 100 s at 1e8 steps/s).
pub const MAX_LEARNING_STEPS: f64 = 1e10;
/// Control ticks of one execution (14 h at the default 20 Hz).
pub const MAX_TICKS: f64 = 1e6;
/// Memory the jobs running at once may need, bytes (8 GB).
pub const MAX_MEMORY: f64 = 8e9;
/// Two Q-tables of 8 actions x f64 per cell (a learner and its route values).
const QTABLE_BYTES_PER_CELL: f64 = 2.0 * 8.0 * 8.0;
/// The execution's line images: one byte a pixel, two images.
const IMAGE_BYTES_PER_PIXEL: f64 = 2.0;

/// An experiment over a limit: the key to change and the sentence to show.
#[derive(Debug, Clone, PartialEq)]
pub struct OverBudget {
    /// The table or key that drives the cost (`execution`, `planner`, `map`).
    pub field: &'static str,
    /// Index of the planner, for `planner` faults.
    pub planner: Option<usize>,
    pub message: String,
}

fn gb(bytes: f64) -> String {
    format!("{:.1} GB", bytes / 1e9)
}

/// The worst-case learning steps of one run of a planner, from its resolved parameters:
/// `max_episodes` times the step budget of an episode (`max_steps`, 0 = 4 x cells), times
/// 1 + `planning_updates` where a kind replays steps, for every kind that has them (DOQL's
/// in its `ql` table).
fn learning_steps(params: &serde_json::Value, cells: usize) -> Option<f64> {
    let p = params.get("ql").unwrap_or(params);
    let episodes = p.get("max_episodes")?.as_f64()?;
    let steps = match p.get("max_steps").and_then(|v| v.as_f64()) {
        Some(s) if s > 0.0 => s,
        _ => 4.0 * cells as f64,
    };
    // DMMTQL's planning updates replay this many updates per real step.
    let replays = p
        .get("planning_updates")
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0);
    Some(episodes * steps * (1.0 + replays))
}

/// Check `exp` run with `threads` worker threads against every limit.
pub fn check(exp: &Experiment, threads: usize) -> Result<(), OverBudget> {
    let grid = &exp.world.grid;
    let cells = grid.len();
    for (i, p) in exp.planners.iter().enumerate() {
        if let Some(steps) = learning_steps(&p.config.params(), cells)
            && steps > MAX_LEARNING_STEPS
        {
            return Err(OverBudget {
                field: "planner",
                planner: Some(i),
                message: format!(
                    "planner `{}` may take {steps:.3e} learning steps per run (max_episodes x steps per episode on {cells} cells); the limit is {MAX_LEARNING_STEPS:.0e}: lower max_episodes or max_steps",
                    p.name
                ),
            });
        }
    }
    let image_px = exp.execution.as_ref().map_or(0.0, |e| {
        let ppc = e.follow.px_per_cell;
        grid.width() as f64 * ppc * grid.height() as f64 * ppc
    });
    if let Some(e) = &exp.execution {
        let ticks = e.time_limit_s * e.control_rate_hz;
        if ticks > MAX_TICKS {
            return Err(OverBudget {
                field: "execution",
                planner: None,
                message: format!(
                    "an execution may run {ticks:.3e} control ticks (time_limit_s x control_rate_hz); the limit is {MAX_TICKS:.0e}: lower one of them"
                ),
            });
        }
    }
    let jobs = exp.planners.len() * exp.runs as usize;
    let at_once = threads.clamp(1, jobs.max(1)) as f64;
    let per_job = cells as f64 * QTABLE_BYTES_PER_CELL + image_px * IMAGE_BYTES_PER_PIXEL;
    let memory = at_once * per_job;
    if memory > MAX_MEMORY {
        let field = if image_px * IMAGE_BYTES_PER_PIXEL > cells as f64 * QTABLE_BYTES_PER_CELL {
            "execution"
        } else {
            "map"
        };
        return Err(OverBudget {
            field,
            planner: None,
            message: format!(
                "this experiment would need {} ({} at once x {} each: Q-tables of {cells} cells{}); the limit is {}: use a smaller map{}{}",
                gb(memory),
                if at_once > 1.0 {
                    format!("{at_once} jobs")
                } else {
                    "1 job".into()
                },
                gb(per_job),
                if image_px > 0.0 {
                    format!(", execution images of {image_px:.3e} pixels")
                } else {
                    String::new()
                },
                gb(MAX_MEMORY),
                if image_px > 0.0 {
                    " or px_per_cell"
                } else {
                    ""
                },
                if at_once > 1.0 {
                    ", or fewer --threads"
                } else {
                    ""
                },
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learning_steps_read_the_resolved_parameters() {
        let ql = serde_json::json!({"max_episodes": 10, "max_steps": 0});
        assert_eq!(learning_steps(&ql, 100), Some(4000.0));
        let doql = serde_json::json!({"ql": {"max_episodes": 10, "max_steps": 7}});
        assert_eq!(learning_steps(&doql, 100), Some(70.0));
        assert_eq!(learning_steps(&serde_json::json!({}), 100), None);
    }
}
