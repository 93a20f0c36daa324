//! The terms of a run's cost, each in its own unit, from the resolved parameters. A step
//! is one pass of the innermost loop doing the work: a Q-learning update, one test of a
//! fitness evaluation, a pixel of a line stroke, one sample of the prediction against one
//! obstacle's future. Each costs a few nanoseconds, so steps of different loops add up.
//!
//! The estimates are worst cases: DOQL is assumed to optimize at every decision, routes to
//! be as long as the map has cells, every patrol to be in every range.

use serde_json::Value;

/// What a term counts, for the message: the key to lower and the product that gives it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Term {
    /// The dotted key or table that drives it (`planner.pso`, `execution.controller`).
    pub field: &'static str,
    /// The product, in words ("20 particles x 31 evaluations x ...").
    pub what: String,
    /// Steps in one run.
    pub steps: f64,
}

fn num(p: &Value, key: &str) -> Option<f64> {
    p.get(key).and_then(Value::as_f64)
}

/// Steps per run: `max_episodes` times the step budget of an episode (`max_steps`, 0 =
/// 4 x cells), times 1 + `planning_updates` where a kind replays steps (DMMTQL), for
/// every kind that has them (DOQL's in its `ql` table).
pub(crate) fn learning_steps(params: &Value, cells: usize) -> Option<f64> {
    let p = params.get("ql").unwrap_or(params);
    let episodes = num(p, "max_episodes")?;
    let steps = match num(p, "max_steps") {
        Some(s) if s > 0.0 => s,
        _ => 4.0 * cells as f64,
    };
    let replays = num(p, "planning_updates").unwrap_or(0.0);
    Some(episodes * steps * (1.0 + replays))
}

/// Decisions per run of the walk among the patrols on the grid: its step budget, 4 x
/// cells (`plan::dynamic::step_budget`), none on a static map.
pub(crate) fn grid_decisions(cells: usize, patrols: usize) -> f64 {
    if patrols == 0 {
        0.0
    } else {
        4.0 * cells as f64
    }
}

/// Decisions per execution: one per grid step (the time the AMR crosses a cell at its
/// cruise speed), at most one per control tick.
pub(crate) fn execution_decisions(ticks: f64, time_limit_s: f64, grid_step_s: f64) -> f64 {
    (time_limit_s / grid_step_s.max(1e-9)).ceil().min(ticks) + 1.0
}

/// Cells whose centres lie within `radius` of a point, at most (`predict::cells_within`'s
/// square), for a radius in cells.
pub(crate) fn disc_cells(radius_cells: f64) -> f64 {
    let r = radius_cells.max(0.0).ceil();
    (2.0 * r + 1.0).powi(2)
}

/// Where a DOQL decision happens: the obstacles it sees and how their prediction is
/// sampled.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DecisionLevel {
    pub obstacles: usize,
    /// Prediction samples per grid step (4 on the grid; grid step / `step_s` when driving).
    pub samples_per_step: f64,
    /// An obstacle's disc enlarged by the robot's reach, cells (0 on the grid).
    pub reach_cells: f64,
    pub cells: usize,
}

/// DOQL's hot cells of one decision: the cells each detected obstacle reaches within
/// `predict_steps`, one disc per prediction sample (no detection radius assumed:
/// every obstacle seen).
pub(crate) fn doql_hot_cells(p: &Value, at: DecisionLevel) -> f64 {
    let steps = num(p, "predict_steps").unwrap_or(0.0);
    at.obstacles as f64 * ((steps * at.samples_per_step).ceil() + 1.0) * disc_cells(at.reach_cells)
}

/// Steps of DOQL's distortion in one decision: the hot cells gathered once each (each new
/// one checked against those already found), then summed into the nine candidates' values.
/// `kappa` and `distort_radius` scale the values, not the work: they decide how often the
/// optimization runs, which [`doql_optimization_steps`] already counts at every decision.
pub(crate) fn doql_distortion_steps(p: &Value, at: DecisionLevel) -> f64 {
    let hot = doql_hot_cells(p, at);
    hot * (hot + 9.0)
}

/// Steps of DOQL's optimization in one decision: the cost-to-go field around the blocked
/// cells (a Dijkstra pass, 8 moves a cell, the hot cells marked first), then `particles` x (`iterations` + 1) fitness
/// evaluations (`optim::Pso`), each testing the heading against every obstacle's cone,
/// the blocked cells and the 8 moves.
pub(crate) fn doql_optimization_steps(p: &Value, at: DecisionLevel) -> (f64, String) {
    let pso = p.get("pso").unwrap_or(&Value::Null);
    let particles = num(pso, "particles").unwrap_or(0.0);
    let evaluations = num(pso, "iterations").unwrap_or(0.0) + 1.0;
    let hot = doql_hot_cells(p, at);
    let per_evaluation = at.obstacles as f64 + hot + 8.0;
    let field = 8.0 * at.cells as f64 + hot;
    (
        field + particles * evaluations * per_evaluation,
        format!("PSO {particles} particles x {evaluations} evaluations x {per_evaluation} tests"),
    )
}

/// Steps of one online decision of a planner kind, as the key that drives the larger
/// share and the product in words; `None` for kinds that follow their route (its roll-out
/// is bounded by the map).
pub(crate) fn decision_steps(
    kind: &str,
    p: &Value,
    at: DecisionLevel,
) -> Option<(&'static str, f64, String)> {
    if kind != "doql" {
        return None;
    }
    let (opt, what) = doql_optimization_steps(p, at);
    let dist = doql_distortion_steps(p, at);
    let hot = doql_hot_cells(p, at);
    let field = if dist > opt {
        "planner.predict_steps"
    } else {
        "planner.pso"
    };
    Some((
        field,
        opt + dist,
        format!("{what}, distortion of {hot} hot cells (predict_steps)"),
    ))
}

/// Samples of one walk along the prediction's horizon against every obstacle: `horizon_s`
/// / `step_s` steps, each against every future (2 on a line near its end).
pub(crate) fn prediction_walk_steps(
    horizon_s: f64,
    step_s: f64,
    obstacles: usize,
    lines: bool,
) -> f64 {
    let futures = if lines { 2.0 } else { 1.0 };
    (horizon_s / step_s.max(1e-3)).ceil().max(1.0) * obstacles as f64 * futures
}

/// Walks along the horizon in every tick outside the controller: recovery's standing
/// check and the cells the obstacles reach.
pub(crate) const PREDICTION_WALKS_PER_TICK: f64 = 2.0;

/// What a controller tick is computed from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TickLevel {
    pub obstacles: usize,
    pub cell_size_m: f64,
    /// The AMR's cruise speed, m/s.
    pub speed_mps: f64,
    /// The prediction's sampling step, s.
    pub step_s: f64,
    pub lines: bool,
}

/// What to lower when a controller kind's ticks cost too much.
pub(crate) fn controller_advice(kind: &str) -> &'static str {
    match kind {
        "cone" => "lower turn_check_m or time_limit_s",
        "dwa" => "lower speed_samples, turn_samples or rollout_s, or raise the prediction's step_s",
        _ => "lower time_limit_s or control_rate_hz",
    }
}

/// Steps of one tick of a controller kind (0 for kinds it does not know).
pub(crate) fn controller_tick_steps(kind: &str, p: &Value, at: TickLevel) -> (f64, String) {
    match kind {
        "cone" => {
            // Its threats against every obstacle for the wanted motion, both sides' Eq. 21
            // (3 passes) and their safety checks, and standing; each safety check walks
            // `turn_check_m` four samples a cell.
            let check = (num(p, "turn_check_m").unwrap_or(0.0) / (0.25 * at.cell_size_m))
                .ceil()
                .max(1.0);
            let threats = 4.0 * at.obstacles as f64 + 6.0;
            (
                threats + 3.0 * check,
                format!("cone: {threats} obstacle tests and 3 x {check} turn_check_m samples"),
            )
        }
        "dwa" => {
            let samples = num(p, "speed_samples").unwrap_or(0.0)
                * num(p, "turn_samples").unwrap_or(0.0)
                + 2.0;
            let rollout_s = num(p, "rollout_s").unwrap_or(0.0);
            let rollout = (rollout_s / at.step_s.max(1e-3)).ceil().max(1.0);
            let statics = ((at.speed_mps * rollout_s) / (0.25 * at.cell_size_m))
                .ceil()
                .max(rollout);
            let futures = if at.lines { 2.0 } else { 1.0 };
            // Each arc: its static samples, then the first conflict and the smallest gap,
            // each a walk of the rollout against every obstacle's futures.
            let per_sample = statics + 2.0 * rollout * at.obstacles as f64 * futures;
            (
                samples * per_sample,
                format!("dwa: {samples} samples x {per_sample} rollout tests"),
            )
        }
        _ => (0.0, String::new()),
    }
}

/// Pixels one route line costs to draw (and as many to erase when it changes): each
/// segment's box, a cell long and `line_width_px` wider on each axis, for a route through
/// at most `route_cells` cells.
pub(crate) fn line_draw_px(px_per_cell: f64, line_width_px: f64, route_cells: usize) -> f64 {
    route_cells as f64 * (px_per_cell + line_width_px).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn learning_steps_read_the_resolved_parameters() {
        let ql = json!({"max_episodes": 10, "max_steps": 0});
        assert_eq!(learning_steps(&ql, 100), Some(4000.0));
        let doql = json!({"ql": {"max_episodes": 10, "max_steps": 7}});
        assert_eq!(learning_steps(&doql, 100), Some(70.0));
        assert_eq!(learning_steps(&json!({}), 100), None);
    }

    fn grid(obstacles: usize) -> DecisionLevel {
        DecisionLevel {
            obstacles,
            samples_per_step: 4.0,
            reach_cells: 0.0,
            cells: 100,
        }
    }

    #[test]
    fn doql_costs_grow_with_their_parameters() {
        let p = json!({"predict_steps": 2, "pso": {"particles": 20, "iterations": 30}});
        // 2 obstacles x (2 x 4 + 1) samples x 1 cell.
        assert_eq!(doql_hot_cells(&p, grid(2)), 18.0);
        assert_eq!(doql_distortion_steps(&p, grid(2)), 18.0 * 27.0);
        let (opt, _) = doql_optimization_steps(&p, grid(2));
        assert_eq!(opt, 800.0 + 18.0 + 20.0 * 31.0 * (2.0 + 18.0 + 8.0));
        let big = json!({"predict_steps": 2, "pso": {"particles": 10000, "iterations": 100000}});
        assert!(doql_optimization_steps(&big, grid(2)).0 > 1e9);
        // Without obstacles nothing is hot; the swarm still runs.
        assert_eq!(doql_distortion_steps(&p, grid(0)), 0.0);
        assert_eq!(decision_steps("ql", &p, grid(2)), None);
        assert_eq!(
            decision_steps("doql", &p, grid(2)).unwrap().0,
            "planner.pso"
        );
        let far = json!({"predict_steps": 1000, "pso": {"particles": 20, "iterations": 30}});
        assert_eq!(
            decision_steps("doql", &far, grid(2)).unwrap().0,
            "planner.predict_steps"
        );
    }

    #[test]
    fn tick_costs_follow_the_samples_and_the_horizon() {
        let at = TickLevel {
            obstacles: 3,
            cell_size_m: 0.05,
            speed_mps: 0.4,
            step_s: 0.1,
            lines: false,
        };
        let dwa = json!({"speed_samples": 6, "turn_samples": 13, "rollout_s": 1.0});
        // 80 samples x (32 static samples + 2 x 10 steps x 3 obstacles).
        assert_eq!(
            controller_tick_steps("dwa", &dwa, at).0,
            80.0 * (32.0 + 60.0)
        );
        let cone = json!({"turn_check_m": 0.1});
        assert_eq!(controller_tick_steps("cone", &cone, at).0, 18.0 + 3.0 * 8.0);
        assert_eq!(prediction_walk_steps(2.0, 0.1, 3, true), 120.0);
        assert_eq!(line_draw_px(10.0, 4.0, 100), 19600.0);
        assert_eq!(execution_decisions(2400.0, 120.0, 0.125), 961.0);
    }
}
