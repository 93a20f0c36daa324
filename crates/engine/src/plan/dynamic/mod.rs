//! Dynamic obstacles on the grid and the robot's run among them (seed sec. 4.4, 4.7;
//! docs/algorithms.md, Dynamic obstacles and DOQL).
//!
//! SEED: an obstacle moves back and forth along a straight path and turns at its ends.
//! CHOICE: a polyline of cells walked with king moves, `speed` cells per step, ping-pong at
//! the ends, optionally a seeded random start phase. The robot moves one cell a step
//! after the obstacles were observed; a collision is the same cell at the same time, or
//! the robot and an obstacle swapping cells (or the robot's cell being swept by an
//! obstacle faster than one cell a step). A collision ends the run as a failure.

use super::trace::{Mode, TraceStep};
use super::{GridWorld, Plan, Planner, Situation, Step};
use crate::Rng;
use crate::grid::{Cell, Grid, Move};
use crate::predict::{Prediction, PredictionKind, PredictionParams};
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};

/// A patrol: in an experiment file `[[dynamic_obstacle]]` with `path = [[x, y], ...]`,
/// `speed` (cells per step, default 1) and `random_phase` (default false).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicObstacle {
    /// Corner cells of the polyline; the obstacle starts at the first (phase 0).
    #[serde(with = "cell_list")]
    pub path: Vec<Cell>,
    /// Cells per grid step along the polyline, 0..=10 (the `[[dynamic_obstacle]]` range
    /// table checks it). Absent: the speed of Table 4's motor initial against Table 3's
    /// (the experiment resolves it when it loads: 0.625 with the default gains and drive).
    #[serde(default)]
    pub speed: Option<f64>,
    /// Start at a seeded random point of the back-and-forth cycle. Default false.
    #[serde(default)]
    pub random_phase: bool,
}

/// The longest patrol track, in cells (corner to corner, walked once).
pub const MAX_TRACK_CELLS: u64 = 1_000_000;

/// A patrol's speed without one of its own and without `[execution]` to derive it from,
/// cells per grid step: Table 4's motor initial 70 against Table 3's 100, both past the
/// Tiny:bit's dead band of 20 ((70 - 20) / (100 - 20)).
pub const TABLE4_CELLS_PER_STEP: f64 = 0.625;

/// `[[x, y], ...]` in TOML, because `Cell` is a struct.
mod cell_list {
    use crate::grid::Cell;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(cells: &[Cell], s: S) -> Result<S::Ok, S::Error> {
        let pairs: Vec<[i32; 2]> = cells.iter().map(|c| [c.x, c.y]).collect();
        pairs.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Cell>, D::Error> {
        let pairs = Vec::<[i32; 2]>::deserialize(d)?;
        Ok(pairs.into_iter().map(|[x, y]| Cell::new(x, y)).collect())
    }
}

impl DynamicObstacle {
    pub fn new(path: Vec<Cell>, speed: f64) -> Self {
        DynamicObstacle {
            path,
            speed: Some(speed),
            random_phase: false,
        }
    }

    /// Its speed, cells per grid step ([`TABLE4_CELLS_PER_STEP`] when it has none).
    pub fn speed(&self) -> f64 {
        self.speed.unwrap_or(TABLE4_CELLS_PER_STEP)
    }

    /// The cells walked from the first corner to the last, each a king move from the one
    /// before (a straight or diagonal segment is walked by rounding along it).
    pub fn track(&self) -> Vec<Cell> {
        let mut out: Vec<Cell> = Vec::new();
        let Some(&first) = self.path.first() else {
            return out;
        };
        out.push(first);
        for w in self.path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let n = a.chebyshev(b);
            for i in 1..=n {
                let f = f64::from(i) / f64::from(n);
                let c = Cell::new(
                    (f64::from(a.x) + f * f64::from(b.x - a.x)).round() as i32,
                    (f64::from(a.y) + f * f64::from(b.y - a.y)).round() as i32,
                );
                if out.last() != Some(&c) {
                    out.push(c);
                }
            }
        }
        out
    }

    /// Why this patrol cannot run on `grid`, if it cannot.
    pub fn validate(&self, grid: &Grid) -> Result<(), String> {
        if self.path.is_empty() {
            return Err("a dynamic obstacle needs at least one cell in `path`".into());
        }
        // The corners first: the track between far corners would be walked cell by cell.
        if let Some(c) = self.path.iter().find(|c| !grid.in_bounds(**c)) {
            return Err(format!(
                "the patrol's corner {c} is off the {}x{} map",
                grid.width(),
                grid.height()
            ));
        }
        let cells: u64 = self
            .path
            .windows(2)
            .map(|w| w[0].chebyshev(w[1]).unsigned_abs() as u64)
            .sum();
        if cells > MAX_TRACK_CELLS {
            return Err(format!(
                "the patrol's track is {cells} cells long; the limit is {MAX_TRACK_CELLS}"
            ));
        }
        match self.track().into_iter().find(|c| !grid.is_free(*c)) {
            Some(c) => Err(format!(
                "the patrol crosses a blocked or off-map cell at {c}"
            )),
            None => Ok(()),
        }
    }

    /// The obstacle in motion from phase `phase` (in cells along the track).
    pub fn start(&self, phase: f64) -> MovingObstacle {
        MovingObstacle {
            track: self.track(),
            speed: self.speed(),
            phase,
        }
    }

    /// The start phase on the grid, in cells along the track, for a start at `fraction`
    /// of the back-and-forth cycle (None: the first cell). Whole cells keep a speed-1
    /// obstacle on cell centres.
    pub fn phase_cells(&self, fraction: Option<f64>) -> f64 {
        let cycle = 2 * self.track().len().saturating_sub(1);
        match fraction {
            Some(f) if cycle > 0 => {
                ((f.rem_euclid(1.0) * cycle as f64).floor() as usize % cycle) as f64
            }
            _ => 0.0,
        }
    }

    /// Its cell at step `t` from phase 0.
    pub fn cell_at(&self, t: u32) -> Cell {
        self.start(0.0).cell_at(t)
    }

    /// The next `steps` cells predicted from its velocity at `t` (phase 0).
    pub fn predicted(&self, t: u32, steps: u32) -> Vec<Cell> {
        self.start(0.0).seen(t).predicted(steps)
    }
}

/// A patrol in motion: its track and phase.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingObstacle {
    pub track: Vec<Cell>,
    pub speed: f64,
    pub phase: f64,
}

impl MovingObstacle {
    /// Distance along the track at time `t` (steps), folded back and forth.
    pub fn along(&self, t: f64) -> f64 {
        let last = self.track.len().saturating_sub(1) as f64;
        if last == 0.0 {
            return 0.0;
        }
        let s = (self.phase + self.speed * t).rem_euclid(2.0 * last);
        if s > last { 2.0 * last - s } else { s }
    }

    /// Continuous position (cell units, cell centres at whole numbers) at time `t`.
    pub fn point(&self, t: f64) -> (f64, f64) {
        let s = self.along(t);
        let i = (s.floor() as usize).min(self.track.len() - 1);
        let j = (i + 1).min(self.track.len() - 1);
        let f = s - i as f64;
        let (a, b) = (self.track[i], self.track[j]);
        (
            f64::from(a.x) + f * f64::from(b.x - a.x),
            f64::from(a.y) + f * f64::from(b.y - a.y),
        )
    }

    pub fn cell_at(&self, t: u32) -> Cell {
        let i = (self.along(f64::from(t)).round() as usize).min(self.track.len() - 1);
        self.track[i]
    }

    /// What a robot observes at step `t`: the cell and the velocity over the last step.
    pub fn seen(&self, t: u32) -> SeenObstacle {
        let now = self.point(f64::from(t));
        let before = self.point(f64::from(t) - 1.0);
        SeenObstacle {
            cell: self.cell_at(t),
            velocity: (now.0 - before.0, now.1 - before.1),
        }
    }

    /// Cells the obstacle passes through from `t` to `t + 1`, both ends included.
    pub fn swept(&self, t: u32) -> Vec<Cell> {
        let sub = self.speed.ceil().max(1.0) as u32;
        let mut out: Vec<Cell> = Vec::with_capacity(sub as usize + 1);
        for k in 0..=sub {
            let s = self.along(f64::from(t) + f64::from(k) / f64::from(sub));
            let c = self.track[(s.round() as usize).min(self.track.len() - 1)];
            if out.last() != Some(&c) {
                out.push(c);
            }
        }
        out
    }
}

/// A dynamic obstacle as the robot sees it at one step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SeenObstacle {
    pub cell: Cell,
    /// Displacement over the last step, cells per step.
    pub velocity: (f64, f64),
}

impl SeenObstacle {
    /// Cells it will be in over the next `steps` steps if it keeps its velocity.
    pub fn predicted(&self, steps: u32) -> Vec<Cell> {
        let mut out = Vec::new();
        for k in 1..=steps {
            let k = f64::from(k);
            let c = Cell::new(
                (f64::from(self.cell.x) + k * self.velocity.0).round() as i32,
                (f64::from(self.cell.y) + k * self.velocity.1).round() as i32,
            );
            if c != self.cell && !out.contains(&c) {
                out.push(c);
            }
        }
        out
    }
}

/// The start phases of one run's world: for each obstacle with `random_phase`, a fraction
/// of its back-and-forth cycle drawn from `world_seed` (None for the others). One draw per
/// obstacle in order, whether it is used or not, so that switching one obstacle's
/// `random_phase` moves no other. The grid ([`DynamicObstacle::phase_cells`]) and the
/// execution level start every patrol at the same fraction, and every planner of a run
/// meets the same patrols.
pub fn world_phases(obstacles: &[DynamicObstacle], world_seed: u64) -> Vec<Option<f64>> {
    let mut rng = Rng::seed_from_u64(world_seed);
    obstacles
        .iter()
        .map(|o| {
            let f = rng.random::<f64>();
            o.random_phase.then_some(f)
        })
        .collect()
}

/// What the robot predicts on the grid: each obstacle at its cell's centre keeps its
/// velocity of the last step (the `observed` prediction in cells and steps), sampled every
/// quarter step so that an obstacle of up to four cells a step passes no cell unseen.
pub fn grid_prediction(seen: &[SeenObstacle]) -> Prediction {
    let params = PredictionParams {
        kind: PredictionKind::Observed,
        horizon_s: 8.0,
        step_s: 0.25,
        window_s: 1.0,
        trail_s: 0.0,
        reversal_fraction: 0.0,
    };
    Prediction::observed(
        &params,
        seen.iter().map(|o| {
            (
                Vector2::new(f64::from(o.cell.x) + 0.5, f64::from(o.cell.y) + 0.5),
                Vector2::new(o.velocity.0, o.velocity.1),
            )
        }),
        0.0,
    )
}

/// The result of a run among moving obstacles.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicOutcome {
    /// What `learn` returned.
    pub plan: Plan,
    /// Cells the robot occupied, one per step from the start (waits repeat a cell).
    pub path: Vec<Cell>,
    /// Reached the goal without a collision.
    pub success: bool,
    /// 0 or 1: a collision ends the run.
    pub collisions: u32,
    pub failure: Option<String>,
    /// Steps taken (waits included).
    pub steps: u32,
    /// Per mode, the online decisions taken.
    pub decisions: Vec<Mode>,
}

/// Step budget of a run: 4 * width * height, the same as a QL episode's.
pub fn step_budget(world: &GridWorld) -> u32 {
    (4 * world.grid.len()).min(u32::MAX as usize) as u32
}

/// Learn on the static map, then run among `obstacles` from phases drawn from `rng`
/// (see [`execute`]).
pub fn rollout(
    planner: &mut dyn Planner,
    world: &GridWorld,
    obstacles: &[DynamicObstacle],
    rng: &mut Rng,
    trace: Option<&mut Vec<TraceStep>>,
) -> DynamicOutcome {
    let plan = planner.learn(world, rng, &mut super::keep_learning);
    let phases = grid_phases(obstacles, &world_phases(obstacles, rng.random()));
    execute(planner, world, &plan, obstacles, &phases, rng, trace)
}

/// The grid start phases (cells along each track) of a world's phase fractions.
pub fn grid_phases(obstacles: &[DynamicObstacle], fractions: &[Option<f64>]) -> Vec<f64> {
    obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| o.phase_cells(fractions.get(i).copied().flatten()))
        .collect()
}

fn collides(r0: Cell, r1: Cell, o: &MovingObstacle, t: u32) -> bool {
    let (o0, o1) = (o.cell_at(t), o.cell_at(t + 1));
    r1 == o1 || (r1 == o0 && r0 == o1) || o.swept(t).contains(&r1)
}

/// Run the robot from the start, one cell a step, asking `planner.react` at every step,
/// among `obstacles` starting at `phases` (cells, see [`grid_phases`]). Without obstacles the
/// plan is the result. `trace`, when given, receives one [`TraceStep`] per step.
pub fn execute(
    planner: &mut dyn Planner,
    world: &GridWorld,
    plan: &Plan,
    obstacles: &[DynamicObstacle],
    phases: &[f64],
    rng: &mut Rng,
    mut trace: Option<&mut Vec<TraceStep>>,
) -> DynamicOutcome {
    let mut out = DynamicOutcome {
        plan: plan.clone(),
        path: vec![world.start],
        success: false,
        collisions: 0,
        failure: None,
        steps: 0,
        decisions: Vec::new(),
    };
    if !plan.success {
        out.failure = Some(format!(
            "planning failed: {}",
            plan.failure.as_deref().unwrap_or("no path")
        ));
        return out;
    }
    if obstacles.is_empty() {
        if let Some(tr) = trace.as_deref_mut() {
            for (t, &c) in plan.path.iter().enumerate() {
                tr.push(TraceStep::new(t as u32, c, Mode::Normal));
            }
        }
        out.path = plan.path.clone();
        out.success = true;
        out.steps = plan.path.len().saturating_sub(1) as u32;
        return out;
    }
    for (i, o) in obstacles.iter().enumerate() {
        if let Err(why) = o.validate(&world.grid) {
            out.failure = Some(format!("dynamic obstacle {}: {why}", i + 1));
            return out;
        }
    }
    let moving: Vec<MovingObstacle> = obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| o.start(phases.get(i).copied().unwrap_or(0.0)))
        .collect();
    let mut seen: Vec<SeenObstacle> = Vec::with_capacity(moving.len());
    let mut at = world.start;
    if moving.iter().any(|o| o.cell_at(0) == at) {
        out.collisions = 1;
        out.failure = Some("a dynamic obstacle is on the start cell at step 0".into());
        return out;
    }
    for t in 0..step_budget(world) {
        if crate::cancel::requested() {
            out.failure = Some(format!("step {t}: cancelled"));
            return out;
        }
        seen.clear();
        seen.extend(moving.iter().map(|o| o.seen(t)));
        let step = trace.is_some().then(|| TraceStep {
            obstacles: seen.iter().map(|o| o.cell).collect(),
            ..TraceStep::new(t, at, Mode::Normal)
        });
        if at == world.goal {
            out.success = true;
            if let (Some(tr), Some(s)) = (trace.as_deref_mut(), step) {
                tr.push(s);
            }
            return out;
        }
        let prediction = grid_prediction(&seen);
        let situation = Situation {
            world,
            plan,
            t,
            at,
            prediction: &prediction,
            cell: 1.0,
            step: 1.0,
            reach: 0.0,
            avoid: &[],
        };
        let mut note = TraceStep::new(t, at, Mode::Normal);
        let decision = planner.react(&situation, rng, Some(&mut note));
        out.decisions.push(note.mode);
        if let (Some(tr), Some(mut s)) = (trace.as_deref_mut(), step) {
            s.mode = note.mode;
            s.distorted = note.distorted;
            s.optimisation = note.optimisation;
            tr.push(s);
        }
        let next = match decision {
            Step::To(c) => c,
            Step::Wait => at,
            Step::Stuck(why) => {
                out.failure = Some(format!("step {t}: {why}"));
                return out;
            }
        };
        let legal = next == at
            || Move::between(at, next).is_some_and(|m| world.grid.step(at, m) == Some(next));
        if !legal {
            out.failure = Some(format!("step {t}: illegal move from {at} to {next}"));
            return out;
        }
        out.steps = t + 1;
        out.path.push(next);
        if let Some(k) = moving.iter().position(|o| collides(at, next, o, t)) {
            out.collisions = 1;
            out.failure = Some(format!(
                "step {}: collision with dynamic obstacle {} at {next}",
                t + 1,
                k + 1
            ));
            return out;
        }
        at = next;
    }
    if at == world.goal {
        out.success = true;
    } else {
        out.failure = Some(format!(
            "the goal is not reached within {} steps",
            out.steps
        ));
    }
    out
}

#[cfg(test)]
mod tests;
