//! What an experiment may cost before it starts: the work of one planner's run, control
//! ticks per execution and memory. Each key is in its range ([`super::bounds`]), but ranges
//! alone do not bound products (a 64 Mi-cell map learned for a million episodes, a swarm of
//! 10,000 particles for 100,000 iterations at every decision), so the loader and `amrlab
//! run` refuse an experiment that would exceed these limits, saying by how much and which
//! key drives it. The terms of the work are in [`terms`], each with its unit.

mod terms;

use super::definition::{Experiment, PlannerSpec};
use crate::exec::ExecutionParams;
use crate::predict::PredictionKind;
use terms::{DecisionLevel, Term, TickLevel};

/// Work of one planner's run, steps ([`terms`]: one pass of an innermost loop, a
/// Q-learning update or a pixel of a line; about 100 s at 1e8 steps/s): its learning, its
/// online decisions on the grid and while driving, the controller's and the prediction's
/// ticks and the route lines drawn.
pub const MAX_STEPS: f64 = 1e10;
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
    /// The table or dotted key that drives the cost (`execution`, `planner`,
    /// `planner.pso`, `execution.controller`, `map`).
    pub field: &'static str,
    /// Index of the planner, for `planner` faults.
    pub planner: Option<usize>,
    pub message: String,
}

fn gb(bytes: f64) -> String {
    format!("{:.1} GB", bytes / 1e9)
}

/// The terms of one run of planner `spec`, in steps per run.
fn run_terms(exp: &Experiment, spec: &PlannerSpec) -> Vec<Term> {
    let cells = exp.world.grid.len();
    let patrols = exp.obstacles.len();
    let kind = spec.config.kind();
    let params = spec.config.params();
    let mut out = Vec::new();
    if let Some(steps) = terms::learning_steps(&params, cells) {
        out.push(Term {
            field: "planner",
            what: format!(
                "{steps:.3e} learning steps per run (max_episodes x steps per episode on {cells} cells)"
            ),
            steps,
        });
    }
    let mut decisions = |n: f64, at: DecisionLevel, level: &str| {
        if let Some((field, each, what)) = terms::decision_steps(kind, &params, at) {
            out.push(Term {
                field,
                what: format!("{n} decisions {level} x {each:.3e} steps ({what})"),
                steps: n * each,
            });
        }
    };
    let grid = DecisionLevel {
        obstacles: patrols,
        samples_per_step: 4.0,
        reach_cells: 0.0,
        cells,
    };
    decisions(terms::grid_decisions(cells, patrols), grid, "on the grid");
    if let Some(e) = &exp.execution {
        let drive = exp.robot.drive();
        let cs = exp.cell_size_m;
        let ticks = e.time_limit_s * e.control_rate_hz;
        let step = e.grid_step_s(drive, cs);
        let n = terms::execution_decisions(ticks, e.time_limit_s, step);
        let driving = DecisionLevel {
            obstacles: patrols,
            samples_per_step: step / e.prediction.step_s.max(1e-3),
            reach_cells: (e.obstacle_radius_m + e.amr_radius_m + e.safety_margin_m) / cs,
            cells,
        };
        decisions(n, driving, "while driving");
        out.extend(execution_terms(
            exp,
            e,
            ticks,
            if patrols > 0 { n } else { 0.0 },
        ));
    }
    out
}

/// The execution's terms per run: the controller's and the prediction's ticks, and the
/// route lines drawn at the start and at every decision that changes the route.
fn execution_terms(exp: &Experiment, e: &ExecutionParams, ticks: f64, redraws: f64) -> Vec<Term> {
    let patrols = exp.obstacles.len();
    let lines = e.prediction.kind == PredictionKind::Lines;
    let walk =
        terms::prediction_walk_steps(e.prediction.horizon_s, e.prediction.step_s, patrols, lines);
    let at = TickLevel {
        obstacles: patrols,
        cell_size_m: exp.cell_size_m,
        speed_mps: e.amr_speed_mps(exp.robot.drive()),
        step_s: e.prediction.step_s,
        lines,
    };
    let (tick, what) =
        terms::controller_tick_steps(exp.controller.kind(), &exp.controller.params(), at);
    let px = terms::line_draw_px(
        e.follow.px_per_cell,
        e.follow.line_width_px,
        exp.world.grid.len(),
    );
    vec![
        Term {
            field: "execution.controller",
            what: format!("{ticks} ticks x {tick:.3e} steps ({what})"),
            steps: ticks * tick,
        },
        Term {
            field: "execution.prediction",
            what: format!(
                "{ticks} ticks x {} walks of horizon_s / step_s against {patrols} patrols ({walk} steps)",
                terms::PREDICTION_WALKS_PER_TICK
            ),
            steps: ticks * terms::PREDICTION_WALKS_PER_TICK * walk,
        },
        Term {
            field: "execution.follow",
            what: format!(
                "{} route lines x {px:.3e} px (px_per_cell and line_width_px over up to {} cells)",
                1.0 + 2.0 * redraws,
                exp.world.grid.len()
            ),
            steps: (1.0 + 2.0 * redraws) * px,
        },
    ]
}

/// What to lower for a term.
fn advice(exp: &Experiment, field: &str) -> &'static str {
    match field {
        "planner" => "lower max_episodes or max_steps",
        "planner.pso" => "lower pso.particles or pso.iterations",
        "planner.predict_steps" => "lower predict_steps",
        "execution.controller" => terms::controller_advice(exp.controller.kind()),
        "execution.prediction" => "raise step_s or lower horizon_s",
        _ => "lower px_per_cell or line_width_px",
    }
}

/// Check `exp` run with `threads` worker threads against every limit.
pub fn check(exp: &Experiment, threads: usize) -> Result<(), OverBudget> {
    let grid = &exp.world.grid;
    let cells = grid.len();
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
    let image_px = exp.execution.as_ref().map_or(0.0, |e| {
        let ppc = e.follow.px_per_cell;
        grid.width() as f64 * ppc * grid.height() as f64 * ppc
    });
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
    for (i, p) in exp.planners.iter().enumerate() {
        let all = run_terms(exp, p);
        let total: f64 = all.iter().map(|t| t.steps).sum();
        if total > MAX_STEPS {
            let worst = all
                .iter()
                .max_by(|a, b| a.steps.total_cmp(&b.steps))
                .expect("a total over the limit has terms");
            return Err(OverBudget {
                field: worst.field,
                planner: worst.field.starts_with("planner").then_some(i),
                message: format!(
                    "planner `{}` may cost {total:.3e} steps per run, the most in {}; the limit is {MAX_STEPS:.0e} steps: {}",
                    p.name,
                    worst.what,
                    advice(exp, worst.field)
                ),
            });
        }
    }
    Ok(())
}
