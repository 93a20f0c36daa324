//! The planner in the loop (CHOICE, docs/algorithms.md "Execution"): while the robot
//! drives, its tracked pose is mapped to a cell, and at every cell crossing (and once a
//! grid step while it stays in a cell) the planner's online decision is asked with the
//! tick's prediction of the obstacles. A decision that leaves the route the controller is
//! driving replaces it with the planner's route from the chosen cell; a wait holds the
//! robot in its cell.
//!
//! The pose maps to the nearest cell of the route it drives when it is within a cell of
//! it, else to the cell under its centre: a line follower rounds corners and swings a few
//! centimetres about its line, and a cell beside the route is not a decision to take it
//! somewhere else (the table is unlearned there).

use super::outcome::ModeCounts;
use crate::Rng;
use crate::grid::Cell;
use crate::plan::{GridWorld, Mode, Plan, Planner, Situation, Step, TraceStep};
use crate::predict::Prediction;
use crate::robot::Pose;

/// What the controller must change after a decision.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Change {
    /// Keep driving the route it has.
    Keep,
    /// Hold in the cell (the planner waits).
    Hold,
    /// Drive this route (cells from the robot's cell on): the planner chose another way.
    Route(Vec<Cell>),
    /// Go on along the route driven (cells from the robot's cell on) after a wait.
    Resume(Vec<Cell>),
    /// The planner gave up.
    Stuck(String),
}

/// The online decisions of one execution.
pub(crate) struct Online {
    /// One grid step, s.
    step_s: f64,
    cell_size_m: f64,
    /// How near an obstacle's disc the AMR's centre may come, m.
    reach_m: f64,
    last: Option<(Cell, f64)>,
    decisions: u32,
    /// The cells of the route the controller drives; changed only by `set_route`, which
    /// forgets `last_cell`.
    route: Vec<Cell>,
    holding: bool,
    pub mode: Mode,
    pub next: Cell,
    /// The cells the last decision distorted.
    pub distorted: Vec<Cell>,
    pub counts: ModeCounts,
    /// Wall-clock seconds spent in the planner's decisions (the monotonic clock: the
    /// thread's CPU clock is a system call, and two a decision cost more than a fifth of
    /// a simulated execution's wall time).
    pub decision_wall_time_s: f64,
    /// Cells recovery routes around (an obstacle waited for too long), until the AMR gets
    /// nearer the goal than it ever was.
    avoid: Vec<Cell>,
    /// The last answer of [`Online::cell`]: the position's bits (x, y) and its cell, until
    /// the route changes. A tick asks for the same pose up to four times.
    last_cell: std::cell::Cell<Option<((u64, u64), Cell)>>,
}

/// The cell of a position, m.
pub(crate) fn cell_of(x_m: f64, y_m: f64, cell_size_m: f64) -> Cell {
    Cell::containing(x_m, y_m, cell_size_m)
}

impl Online {
    pub fn new(step_s: f64, cell_size_m: f64, reach_m: f64, route: &[Cell]) -> Self {
        let start = route.first().copied().unwrap_or(Cell::new(0, 0));
        Online {
            step_s,
            cell_size_m,
            reach_m,
            last: None,
            decisions: 0,
            route: route.to_vec(),
            holding: false,
            mode: Mode::Normal,
            distorted: Vec::new(),
            next: route.get(1).copied().unwrap_or(start),
            counts: ModeCounts::default(),
            decision_wall_time_s: 0.0,
            avoid: Vec::new(),
            last_cell: std::cell::Cell::new(None),
        }
    }

    /// Whether the planner's last decision holds the AMR in its cell.
    pub fn holding(&self) -> bool {
        self.holding
    }

    /// Forget the cells recovery routes around: the way round them worked.
    pub fn clear_avoid(&mut self) {
        self.avoid.clear();
    }

    /// The cell the AMR at `pose` decides from (see the module docs).
    pub fn cell(&self, pose: Pose) -> Cell {
        let key = (pose.x_m.to_bits(), pose.y_m.to_bits());
        if let Some((k, c)) = self.last_cell.get()
            && k == key
        {
            return c;
        }
        let cs = self.cell_size_m;
        let (px, py) = (pose.x_m / cs, pose.y_m / cs);
        let mut best: Option<(f64, Cell)> = None;
        for &c in &self.route {
            let (dx, dy) = (f64::from(c.x) + 0.5 - px, f64::from(c.y) + 0.5 - py);
            // Farther than a cell along either axis: the hypot would exceed 1 as well.
            if dx.abs() > 1.0 || dy.abs() > 1.0 {
                continue;
            }
            let d = dx.hypot(dy);
            // Later cells win ties: the route is driven forward.
            if d <= 1.0 && best.is_none_or(|(b, _)| d <= b) {
                best = Some((d, c));
            }
        }
        let cell = best.map_or_else(|| cell_of(pose.x_m, pose.y_m, cs), |(_, c)| c);
        self.last_cell.set(Some((key, cell)));
        cell
    }

    /// Drive `route` from now on.
    fn set_route(&mut self, route: Vec<Cell>) {
        self.route = route;
        self.last_cell.set(None);
    }

    /// Whether a decision is due for the AMR at `pose` at time `t_s`.
    pub fn due(&self, pose: Pose, t_s: f64) -> bool {
        let cell = self.cell(pose);
        match self.last {
            None => true,
            Some((c, t)) => c != cell || t_s - t >= self.step_s - 1e-9,
        }
    }

    /// Ask the planner from the AMR's cell, with the tick's prediction.
    pub fn decide(
        &mut self,
        planner: &mut dyn Planner,
        (world, plan): (&GridWorld, &Plan),
        pose: Pose,
        prediction: &Prediction,
        t_s: f64,
        rng: &mut Rng,
    ) -> Change {
        let at = self.cell(pose);
        self.last = Some((at, t_s));
        if !world.grid.is_free(at) {
            // Off the free cells (a backend that detects no contacts, between two checks):
            // nothing sensible to ask; the end checks catch it.
            return Change::Keep;
        }
        let sit = Situation {
            world,
            plan,
            t: self.decisions,
            at,
            prediction,
            cell: self.cell_size_m,
            step: self.step_s,
            reach: self.reach_m,
            avoid: &self.avoid,
        };
        let mut note = TraceStep::new(self.decisions, at, Mode::Normal);
        let t0 = std::time::Instant::now();
        let step = planner.react(&sit, rng, Some(&mut note));
        let route = match &step {
            Step::To(n) if !self.continues(at, *n) => {
                Some(planner.route_from(world, plan, *n, &self.avoid))
            }
            _ => None,
        };
        self.decision_wall_time_s += t0.elapsed().as_secs_f64();
        self.decisions += 1;
        self.mode = note.mode;
        self.distorted = note.distorted;
        self.counts.add(note.mode);
        let chosen = match step {
            Step::To(n) => n,
            _ => at,
        };
        if note.table_step.is_some_and(|c| c != chosen) {
            self.counts.overrides += 1;
        }
        match step {
            Step::Stuck(why) => Change::Stuck(why),
            Step::Wait => {
                self.next = at;
                if self.holding {
                    Change::Keep
                } else {
                    self.holding = true;
                    Change::Hold
                }
            }
            Step::To(n) => {
                self.next = n;
                let was_holding = std::mem::replace(&mut self.holding, false);
                match route {
                    // The route from the chosen cell, after the robot's own.
                    Some(r) => {
                        let mut cells = vec![at];
                        cells.extend(r.unwrap_or_else(|| vec![n]));
                        self.set_route(cells.clone());
                        Change::Route(cells)
                    }
                    None if was_holding => Change::Resume(self.rest_from(at)),
                    None => Change::Keep,
                }
            }
        }
    }

    /// Another way from the AMR's cell, around `cells` as well as the cells given up on
    /// before (see [`OnlineState::around`]): the new route (which later decisions keep to),
    /// or `None` when there is none (nothing changes then).
    pub fn detour(
        &mut self,
        planner: &dyn Planner,
        world: &GridWorld,
        plan: &Plan,
        pose: Pose,
        cells: &[Cell],
    ) -> Option<Vec<Cell>> {
        let at = self.cell(pose);
        let fresh: Vec<Cell> = cells.iter().copied().filter(|&c| c != at).collect();
        let route = self.around(planner, (world, plan), at, fresh)?;
        self.holding = false;
        Some(route)
    }

    /// The planner's way on from the cell under the AMR's centre (after a back-off took
    /// it off its route: rejoining the old route could cut a wall's corner), around the
    /// cells given up on (see [`OnlineState::around`]); `None` when there is none (nothing
    /// changes then).
    pub fn way_on_from_here(
        &mut self,
        planner: &dyn Planner,
        world: &GridWorld,
        plan: &Plan,
        pose: Pose,
    ) -> Option<Vec<Cell>> {
        let at = cell_of(pose.x_m, pose.y_m, self.cell_size_m);
        if !world.grid.is_free(at) {
            return None;
        }
        self.around(planner, (world, plan), at, Vec::new())
    }

    /// The planner's route from `at` around the cells given up on before and `fresh`;
    /// when those block every way, around `fresh` alone, and the cells given up on are
    /// forgotten either way. The cells given up on are where
    /// obstacles were predicted to be when the AMR gave up on them, and those obstacles
    /// have moved on since: kept for as long as there is a way around them, they stop the
    /// AMR from being led straight back into a beat, but kept once they wall the goal off,
    /// they would hold it where it is for ever (the planner finds no route and waits).
    fn around(
        &mut self,
        planner: &dyn Planner,
        (world, plan): (&GridWorld, &Plan),
        at: Cell,
        fresh: Vec<Cell>,
    ) -> Option<Vec<Cell>> {
        let mut all = self.avoid.clone();
        all.extend(fresh.iter().copied());
        all.sort();
        all.dedup();
        let (route, avoid) = match planner.route_from(world, plan, at, &all) {
            Some(r) => (r, all),
            None => {
                // Nothing is avoided from now on whether or not `fresh` leaves a way.
                self.avoid.clear();
                let mut fresh = fresh;
                fresh.sort();
                fresh.dedup();
                (planner.route_from(world, plan, at, &fresh)?, fresh)
            }
        };
        self.avoid = avoid;
        Some(self.take(route, at))
    }

    /// Drive `route`, a planner's way on from `at`, from now on; it is handed back for the
    /// controller's line.
    fn take(&mut self, route: Vec<Cell>, at: Cell) -> Vec<Cell> {
        self.set_route(route.clone());
        self.next = route.get(1).copied().unwrap_or(at);
        route
    }

    /// Whether `next` is where the route the controller drives goes after `at`.
    fn continues(&self, at: Cell, next: Cell) -> bool {
        self.route.windows(2).any(|w| w[0] == at && w[1] == next)
    }

    /// The current route from its last visit of `at` on.
    fn rest_from(&self, at: Cell) -> Vec<Cell> {
        match self.route.iter().rposition(|&c| c == at) {
            Some(i) => self.route[i..].to_vec(),
            None => self.route.clone(),
        }
    }
}
