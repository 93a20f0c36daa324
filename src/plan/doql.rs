//! DOQL, distortion and optimization Q-learning: seed sec. 3.4 (ref. [51], whose text we
//! cannot read) with the collision cone of seed sec. 4.5 (Eq. 15-16). SEED: three modes;
//! normal is standard QL (highest Q); distortion, when a dynamic obstacle is detected,
//! lowers the Q-values of the states around it; optimization gets the robot out of the
//! local minima that the distortion creates. Our reconstruction, ALGORITHMS.md (DOQL),
//! each a field of [`DoqlParams`]:
//! - CHOICE normal: greedy on the table QL learned on the static map (ties: nearer the
//!   goal, then move order; a move into a wall is never taken).
//! - CHOICE detection: an obstacle within `detect_radius` = 3 cells (Chebyshev).
//! - CHOICE distortion: an overlay never written into the table,
//!   Q~(s,a) = Q(s,a) - kappa * sum max(0, 1 - d/R) over the obstacle's cell and its next
//!   cells predicted from its velocity; R = 2, kappa = max|Q| + 1; those cells are
//!   infeasible.
//! - CHOICE local minimum: the best move returns to one of the last 4 cells, or no
//!   progress toward the goal for 6 steps.
//! - CHOICE optimization: PSO over the heading (20 particles, 30 iterations, w 0.7298,
//!   c1 = c2 = 1.49618); fitness = angle off the goal direction + a penalty per obstacle
//!   whose collision cone holds the heading (gamma < mu, mu = asin(rho / d)) + distance to
//!   the goal after the move + a large penalty for an infeasible cell; the heading snaps
//!   to the nearest of the 8 moves.

use super::dynamic::SeenObstacle;
use super::ql::{Ql, QlParams};
use super::qtable::QTable;
use super::trace::{Mode, OptimisationNote, TraceStep};
use super::{Episode, GridWorld, Plan, Planner, Situation, follow_plan};
use crate::Rng;
use crate::grid::{Cell, Move, Transitions};
use crate::optim::{Pso, PsoParams};
use std::collections::VecDeque;
use std::f64::consts::PI;

/// DOQL parameters; the defaults are ALGORITHMS.md's.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DoqlParams {
    /// The QL that learns the normal-mode table on the static map (`[planner.ql]`).
    pub ql: QlParams,
    /// An obstacle is detected within this Chebyshev distance, cells. Default 3.
    pub detect_radius: i32,
    /// Radius R of the distortion around each obstacle cell, cells. Default 2.
    pub distort_radius: f64,
    /// Depth kappa of the distortion; 0 means max|Q| + 1, so any distorted move ranks
    /// below any undistorted one. Default 0.
    pub kappa: f64,
    /// Steps of the obstacle's velocity to predict its next cells. Default 2.
    pub predict_steps: u32,
    /// A best move back into one of this many last cells is a local minimum. Default 4.
    pub revisit_window: usize,
    /// This many steps without getting nearer the goal is a local minimum. Default 6.
    pub stall_steps: u32,
    /// The optimizer of the optimization mode (`[planner.pso]`).
    pub pso: PsoParams,
    /// Collision-cone radius rho: obstacle radius enlarged by the robot's, cells. Default 1.
    pub cone_radius: f64,
    /// Fitness penalty per obstacle whose cone holds the heading, radians. Default pi.
    pub cone_penalty: f64,
    /// Fitness penalty for a heading that snaps to an infeasible cell. Default 1000.
    pub blocked_penalty: f64,
}

impl Default for DoqlParams {
    fn default() -> Self {
        DoqlParams {
            ql: QlParams::default(),
            detect_radius: 3,
            distort_radius: 2.0,
            kappa: 0.0,
            predict_steps: 2,
            revisit_window: 4,
            stall_steps: 6,
            pso: PsoParams::default(),
            cone_radius: 1.0,
            cone_penalty: PI,
            blocked_penalty: 1000.0,
        }
    }
}

#[derive(Debug, Clone, Default)]
pub struct Doql {
    pub params: DoqlParams,
    /// The normal-mode table, learned by `learn`. The distortion never writes into it.
    pub table: Option<QTable>,
    kappa: f64,
    recent: VecDeque<Cell>,
    best_goal_dist: f64,
    stall: u32,
}

/// Heading of a move, radians from +x toward +y (y grows downward on the grid).
fn heading(m: Move) -> f64 {
    let (dx, dy) = m.delta();
    f64::from(dy).atan2(f64::from(dx))
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

/// The move nearest to a heading.
pub fn snap(theta: f64) -> Move {
    let mut best = Move::N;
    for m in Move::ALL {
        if angle_diff(theta, heading(m)) < angle_diff(theta, heading(best)) {
            best = m;
        }
    }
    best
}

/// Collision-cone test (seed sec. 4.5): the robot at `at` moving one cell a step along
/// `theta`, obstacle `o`, combined radius `rho`. True when gamma, the angle between the
/// relative velocity and the line of sight, is below mu = asin(rho / d).
pub fn in_collision_cone(at: Cell, theta: f64, o: &SeenObstacle, rho: f64) -> bool {
    let los = (f64::from(o.cell.x - at.x), f64::from(o.cell.y - at.y));
    let d = (los.0 * los.0 + los.1 * los.1).sqrt();
    let rel = (theta.cos() - o.velocity.0, theta.sin() - o.velocity.1);
    let speed = (rel.0 * rel.0 + rel.1 * rel.1).sqrt();
    if d == 0.0 {
        return true;
    }
    if speed < 1e-9 {
        return false;
    }
    let mu = (rho / d).min(1.0).asin();
    let cos_gamma = ((rel.0 * los.0 + rel.1 * los.1) / (speed * d)).clamp(-1.0, 1.0);
    cos_gamma.acos() < mu
}

impl Doql {
    pub fn new(params: DoqlParams) -> Self {
        Doql {
            params,
            ..Doql::default()
        }
    }

    fn reset_online(&mut self) {
        self.recent.clear();
        self.best_goal_dist = f64::INFINITY;
        self.stall = 0;
    }

    fn remember(&mut self, at: Cell, next: Cell, goal: Cell) {
        self.recent.push_back(at);
        while self.recent.len() > self.params.revisit_window {
            self.recent.pop_front();
        }
        let d = next.dist(goal);
        if d < self.best_goal_dist - 1e-9 {
            self.best_goal_dist = d;
            self.stall = 0;
        } else {
            self.stall += 1;
        }
    }
}

impl Planner for Doql {
    fn learn(
        &mut self,
        world: &GridWorld,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(Episode),
    ) -> Plan {
        let mut ql = Ql::new(self.params.ql.clone());
        let plan = ql.learn(world, rng, on_episode);
        self.table = ql.table.take();
        self.kappa = if self.params.kappa > 0.0 {
            self.params.kappa
        } else {
            self.table.as_ref().map_or(1.0, |q| q.max_abs() + 1.0)
        };
        self.reset_online();
        plan
    }

    fn react(&mut self, sit: &Situation<'_>, rng: &mut Rng, note: Option<&mut TraceStep>) -> Cell {
        if sit.t == 0 {
            self.reset_online();
        }
        let Some(q) = self.table.as_ref() else {
            return follow_plan(sit, note);
        };
        let p = &self.params;
        let (world, at, goal) = (sit.world, sit.at, sit.world.goal);
        if at == goal {
            return at;
        }
        let g = &world.grid;
        let s = g.index(at);
        let detected: Vec<&SeenObstacle> = sit
            .seen
            .iter()
            .filter(|o| o.cell.chebyshev(at) <= p.detect_radius)
            .collect();
        // Cells the robot must not enter: every obstacle's cell now, and where the
        // detected ones are predicted to be.
        let mut hot: Vec<Cell> = sit.seen.iter().map(|o| o.cell).collect();
        for o in &detected {
            hot.extend(o.predicted(p.predict_steps));
        }
        let mut best: Option<(Cell, f64, f64)> = None;
        let mut distorted = Vec::new();
        for a in 0..8 {
            let n = world.transitions.get(s, a);
            if n == Transitions::BLOCKED {
                continue;
            }
            let c = g.cell(n as usize);
            if hot.contains(&c) {
                distorted.push(c);
                continue;
            }
            let mut v = q.get(s, a);
            if !detected.is_empty() {
                let w: f64 = hot
                    .iter()
                    .map(|h| (1.0 - c.dist(*h) / p.distort_radius).max(0.0))
                    .sum();
                if w > 0.0 {
                    v -= self.kappa * w;
                    distorted.push(c);
                }
            }
            let d = c.dist(goal);
            let better = match best {
                None => true,
                Some((_, bv, bd)) => v > bv || (v == bv && d < bd),
            };
            if better {
                best = Some((c, v, d));
            }
        }
        let mut mode = if detected.is_empty() {
            Mode::Normal
        } else {
            Mode::Distortion
        };
        let trapped = match best {
            None => true,
            Some((c, _, _)) => self.recent.contains(&c) || self.stall >= p.stall_steps,
        };
        let mut optimisation = None;
        let next = if trapped {
            mode = Mode::Optimization;
            let goal_dir = f64::from(goal.y - at.y).atan2(f64::from(goal.x - at.x));
            let cell_of = |theta: f64| -> Option<Cell> {
                g.step(at, snap(theta)).filter(|c| !hot.contains(c))
            };
            let cones = |theta: f64| -> u32 {
                detected
                    .iter()
                    .filter(|o| in_collision_cone(at, theta, o, p.cone_radius))
                    .count() as u32
            };
            let fitness = |x: &[f64]| -> f64 {
                let theta = x[0];
                let mut f = angle_diff(theta, goal_dir) + p.cone_penalty * f64::from(cones(theta));
                match cell_of(theta) {
                    Some(c) => f += c.dist(goal),
                    None => f += p.blocked_penalty + at.dist(goal),
                }
                f
            };
            let (x, f) = Pso::new(p.pso.clone()).minimize(&[(-PI, PI)], fitness, rng);
            let chosen = cell_of(x[0]);
            if chosen.is_none() {
                mode = Mode::Wait;
            }
            let chosen = chosen.unwrap_or(at);
            optimisation = Some(OptimisationNote {
                heading_rad: x[0],
                fitness: f,
                chosen,
                cones: cones(x[0]),
            });
            chosen
        } else {
            best.map_or(at, |(c, _, _)| c)
        };
        if let Some(n) = note {
            n.mode = mode;
            n.distorted = distorted;
            n.optimisation = optimisation;
        }
        self.remember(at, next, goal);
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, read_map};
    use crate::plan::astar::AStarPlanner;
    use crate::plan::dynamic::{DynamicObstacle, DynamicOutcome, rollout};
    use rand::SeedableRng;
    use std::path::Path;

    fn open(w: usize, h: usize, start: (i32, i32), goal: (i32, i32)) -> GridWorld {
        GridWorld::new(
            Grid::new(w, h),
            Cell::new(start.0, start.1),
            Cell::new(goal.0, goal.1),
        )
    }

    fn run(
        p: &mut dyn Planner,
        w: &GridWorld,
        obs: &[DynamicObstacle],
        seed: u64,
    ) -> (DynamicOutcome, Vec<TraceStep>) {
        let mut tr = Vec::new();
        let out = rollout(p, w, obs, &mut Rng::seed_from_u64(seed), Some(&mut tr));
        (out, tr)
    }

    #[test]
    fn collision_cone_holds_headings_toward_the_obstacle() {
        let o = SeenObstacle {
            cell: Cell::new(3, 0),
            velocity: (0.0, 0.0),
        };
        let at = Cell::new(0, 0);
        assert!(in_collision_cone(at, 0.0, &o, 1.0));
        assert!(in_collision_cone(at, 0.3, &o, 1.0), "mu = asin(1/3) = 0.34");
        assert!(!in_collision_cone(at, 0.4, &o, 1.0));
        assert!(!in_collision_cone(at, PI, &o, 1.0));
        // An obstacle crossing ahead: heading straight at where it is now is safe once
        // its own motion carries it out of the way...
        let crossing = SeenObstacle {
            cell: Cell::new(3, 0),
            velocity: (0.0, 1.0),
        };
        assert!(!in_collision_cone(at, 0.0, &crossing, 1.0));
        // ...and leading it by 60 degrees, toward where it goes, is not: the relative
        // velocity (0.5, -0.13) is 15 degrees off the line of sight, inside mu = 19.5.
        assert!(in_collision_cone(at, PI / 3.0, &crossing, 1.0));
        assert_eq!(snap(0.1), Move::E);
        assert_eq!(snap(-PI / 2.0 + 0.2), Move::N);
        assert_eq!(snap(3.0 * PI / 4.0), Move::SW);
    }

    #[test]
    fn head_on_obstacle_is_avoided_by_distortion() {
        let w = open(14, 5, (0, 2), (13, 2));
        let obs = [DynamicObstacle::new(
            vec![Cell::new(13, 2), Cell::new(0, 2)],
            1.0,
        )];
        let (out, tr) = run(&mut Doql::new(DoqlParams::default()), &w, &obs, 2);
        assert!(out.success, "{:?}", out.failure);
        assert_eq!(out.collisions, 0);
        let d = tr
            .iter()
            .find(|s| s.mode == Mode::Distortion)
            .expect("distortion mode");
        assert!(!d.distorted.is_empty());
        assert!(d.obstacles[0].chebyshev(d.cell) <= 3);
        assert!(out.path.iter().any(|c| c.y != 2), "steps aside");
        // The same obstacle hits a robot that only follows its plan.
        let (follow, _) = run(&mut AStarPlanner, &w, &obs, 2);
        assert_eq!(follow.collisions, 1);
    }

    #[test]
    fn distortion_is_an_overlay_never_written_into_the_table() {
        let w = open(14, 5, (0, 2), (13, 2));
        let obs = [DynamicObstacle::new(
            vec![Cell::new(13, 2), Cell::new(0, 2)],
            1.0,
        )];
        let mut d = Doql::new(DoqlParams::default());
        let plan = d.learn(&w, &mut Rng::seed_from_u64(2), &mut |_| {});
        let before = d.table.clone();
        let out = crate::plan::dynamic::execute(
            &mut d,
            &w,
            &plan,
            &obs,
            &[0.0],
            &mut Rng::seed_from_u64(3),
            None,
        );
        assert!(out.success);
        assert_eq!(d.table, before);
    }

    #[test]
    fn distortion_trap_switches_to_optimization() {
        // An obstacle that stands in the middle of a 3-wide corridor: every way past it is
        // distorted, so the overlay backs the robot off, the table pulls it in again, and
        // the revisit calls the optimizer, which heads out of the obstacle's cone.
        let rows = [
            "################",
            "................",
            "................",
            "................",
            "################",
        ];
        let w = GridWorld::new(Grid::from_ascii(&rows), Cell::new(1, 2), Cell::new(14, 2));
        let obs = [DynamicObstacle::new(vec![Cell::new(8, 2)], 0.0)];
        let (out, tr) = run(&mut Doql::new(DoqlParams::default()), &w, &obs, 4);
        assert!(out.success, "{:?}", out.failure);
        assert_eq!(out.collisions, 0);
        let o = tr
            .iter()
            .find(|s| s.mode == Mode::Optimization)
            .expect("optimization mode");
        let note = o.optimisation.as_ref().expect("optimisation note");
        assert_eq!(note.cones, 0, "the chosen heading leaves every cone");
        assert_ne!(note.chosen, o.cell);
        assert!(tr.iter().any(|s| s.mode == Mode::Distortion));
        // A plan follower just waits in front of it until the budget runs out.
        let (follow, _) = run(&mut AStarPlanner, &w, &obs, 4);
        assert!(!follow.success && follow.collisions == 0);
    }

    #[test]
    fn ql_walks_into_an_obstacle_that_crosses_its_path() {
        let w = open(10, 21, (0, 10), (9, 10));
        let mut ql = Ql::new(QlParams::default());
        let plan = ql.learn(&w, &mut Rng::seed_from_u64(1), &mut |_| {});
        assert!(plan.success);
        // Time the patrol down column 5 to enter the robot's cell as the robot does.
        let (k, c) = plan
            .path
            .iter()
            .enumerate()
            .find(|(_, c)| c.x == 5)
            .map(|(k, c)| (k as i32, *c))
            .unwrap();
        let top = Cell::new(5, c.y - k);
        assert!(top.y >= 0);
        let obs = [DynamicObstacle::new(vec![top, Cell::new(5, 20)], 1.0)];
        let out = crate::plan::dynamic::execute(
            &mut ql,
            &w,
            &plan,
            &obs,
            &[0.0],
            &mut Rng::seed_from_u64(1),
            None,
        );
        assert_eq!(out.collisions, 1, "{:?}", out.failure);
        assert_eq!(out.path.last(), Some(&c));
        // DOQL, learning the same table, sees it coming.
        let (d, _) = run(&mut Doql::new(DoqlParams::default()), &w, &obs, 1);
        assert!(d.success && d.collisions == 0, "{:?}", d.failure);
    }

    /// The experiment file and map as the lead's runner will read them.
    fn paper_dynamic() -> (GridWorld, Vec<DynamicObstacle>) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(root.join("experiments/paper-dynamic.toml")).unwrap();
        let v: toml::Value = toml::from_str(&text).unwrap();
        let map = root.join("experiments").join(v["map"].as_str().unwrap());
        let cell = |k: &str| {
            let a = v[k].as_array().unwrap();
            Cell::new(
                a[0].as_integer().unwrap() as i32,
                a[1].as_integer().unwrap() as i32,
            )
        };
        let obs: Vec<DynamicObstacle> = v["dynamic_obstacle"]
            .clone()
            .try_into::<Vec<DynamicObstacle>>()
            .unwrap();
        (
            GridWorld::new(read_map(&map).unwrap(), cell("start"), cell("goal")),
            obs,
        )
    }

    /// Any deterministic mix of (seed, planner index, run index) will do (DESIGN.md).
    fn mix(seed: u64, planner: u64, run: u64) -> u64 {
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (planner << 40) ^ run
    }

    struct Row {
        success: u32,
        collisions: u32,
        length: f64,
        time_s: f64,
        runs: u32,
    }

    const KINDS: [&str; 4] = ["QL", "DOQL", "DMMTQL", "A*"];

    fn compare(runs: u64) -> Vec<Row> {
        let (w, obs) = paper_dynamic();
        for o in &obs {
            o.validate(&w.grid).unwrap();
        }
        let mut rows: Vec<Row> = KINDS
            .iter()
            .map(|_| Row {
                success: 0,
                collisions: 0,
                length: 0.0,
                time_s: 0.0,
                runs: 0,
            })
            .collect();
        for run in 0..runs {
            for (k, row) in rows.iter_mut().enumerate() {
                let mut p: Box<dyn Planner> = match k {
                    0 => Box::new(Ql::new(QlParams::default())),
                    1 => Box::new(Doql::new(DoqlParams::default())),
                    2 => Box::new(crate::plan::dmmtql::Dmmtql::new(Default::default())),
                    _ => Box::new(AStarPlanner),
                };
                let out = rollout(
                    p.as_mut(),
                    &w,
                    &obs,
                    &mut Rng::seed_from_u64(mix(1, k as u64, run)),
                    None,
                );
                row.runs += 1;
                row.success += u32::from(out.success);
                row.collisions += out.collisions;
                row.time_s += out.planning_time_s;
                if out.success {
                    row.length += crate::grid::path_length(&out.path);
                }
            }
        }
        rows
    }

    #[test]
    fn paper_dynamic_doql_beats_ql() {
        let rows = compare(8);
        let (ql, doql) = (&rows[0], &rows[1]);
        assert_eq!(doql.collisions, 0);
        assert!(doql.success >= ql.success);
        assert!(f64::from(doql.success) / f64::from(doql.runs) >= 0.95);
    }

    #[test]
    fn dynamic_runs_are_deterministic() {
        let (w, obs) = paper_dynamic();
        let once = |seed: u64, doql: bool| {
            let mut p: Box<dyn Planner> = if doql {
                Box::new(Doql::new(DoqlParams::default()))
            } else {
                Box::new(crate::plan::dmmtql::Dmmtql::new(Default::default()))
            };
            let (mut out, tr) = run(p.as_mut(), &w, &obs, seed);
            out.planning_time_s = 0.0;
            (out, tr)
        };
        for doql in [true, false] {
            let a = once(11, doql);
            assert_eq!(a, once(11, doql));
            assert!(a.0.path.len() > 30);
        }
        // Another seed moves the patrols' start phases.
        assert_ne!(once(11, true).1[0].obstacles, once(12, true).1[0].obstacles);
    }
}
