//! The Q-table DMMTQL learns: its distance-metric prior, the Eq. 1 update, the behaviour
//! policy with the modified Q-function, episodes, and the greedy roll-out that is the
//! plan. Planning updates (prioritized sweeping) are in `sweep.rs`.

use super::DmmtqlParams;
use super::queue::Queue;
use super::route::Route;
use crate::Rng;
use crate::grid::{Cell, Move, Transitions};
use crate::plan::qtable::QTable;
use crate::plan::trace::{Mode, TraceStep};
use crate::plan::{GridWorld, ql::REWARD_OBSTACLE};
use rand::RngExt;
use std::cmp::Ordering;
use std::f64::consts::SQRT_2;

/// Move length of each action in the fixed move order: the SMDP duration tau.
const TAU: [f64; 8] = [1.0, SQRT_2, 1.0, SQRT_2, 1.0, SQRT_2, 1.0, SQRT_2];
/// Values this close (relative) are equal: sums of 1 and sqrt 2 that are equal in exact
/// arithmetic reach `exp` with different rounding.
const TIE: f64 = 1e-12;
/// An episode on the route ends after this many times the route's moves.
const ROUTE_BUDGET: u32 = 4;
/// Visit counts below this have their penalty factor precomputed.
const PENALTY_TABLE: usize = 64;

/// How one episode ended.
pub(super) struct EpisodeResult {
    /// Loop-free path walked (loops cut at each revisit).
    pub path: Vec<Cell>,
    pub reached: bool,
    pub steps: u32,
}

/// The two phases of learning (see the module doc of `dmmtql`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Phase {
    /// The prior is the goal's potential and is written into a row when the row is first
    /// touched; the table is optimistic and learns pockets down.
    Explore,
    /// The table holds only what was learned from walked paths (an entry never learned
    /// is the seed's zero); the prior aims at the virtual target and only guides the
    /// behaviour policy.
    Route,
}

pub(super) struct Learner<'a> {
    pub(super) p: &'a DmmtqlParams,
    pub(super) world: &'a GridWorld,
    width: usize,
    goal: Cell,
    pub(super) goal_i: usize,
    ln_gamma: f64,
    /// gamma^tau of each action.
    pub(super) discount: [f64; 8],
    /// gamma^k and gamma^(k sqrt 2) for k up to the map's larger side.
    straight: Vec<f64>,
    diagonal: Vec<f64>,
    pub q: QTable,
    pub(super) phase: Phase,
    /// Explore: the row holds its prior (or learned values). Route: bit a says Q(s, a)
    /// was learned on the route.
    marks: Vec<u8>,
    /// The route phase's virtual target, and gamma^(the route's length from it to the goal).
    aim: (Cell, f64),
    /// (episode stamp, visits in that episode) per state: reset in O(1) per episode.
    visits: Vec<(u32, u32)>,
    stamp: u32,
    /// gamma^(beta k) for k earlier visits.
    penalty: [f64; PENALTY_TABLE],
    /// Position of each cell in the current loop-free path, `u32::MAX` when not in it.
    in_path: Vec<u32>,
    /// States whose value changed, for the planning updates.
    pub(super) queue: Queue,
}

impl<'a> Learner<'a> {
    pub fn new(p: &'a DmmtqlParams, world: &'a GridWorld) -> Self {
        let n = world.grid.len();
        let side = world.grid.width().max(world.grid.height());
        let ln_gamma = p.gamma.ln();
        let mut penalty = [1.0; PENALTY_TABLE];
        for (k, v) in penalty.iter_mut().enumerate() {
            *v = (ln_gamma * p.beta * k as f64).exp();
        }
        Learner {
            p,
            world,
            width: world.grid.width(),
            goal: world.goal,
            goal_i: world.goal_index(),
            ln_gamma,
            discount: TAU.map(|t| (ln_gamma * t).exp()),
            straight: powers(ln_gamma, 1.0, side),
            diagonal: powers(ln_gamma, SQRT_2, side),
            q: QTable::new(n),
            phase: Phase::Explore,
            marks: vec![0; n],
            aim: (world.goal, 1.0),
            visits: vec![(0, 0); n],
            stamp: 0,
            penalty,
            in_path: vec![u32::MAX; n],
            queue: Queue::new(n),
        }
    }

    #[inline]
    fn cell(&self, s: usize) -> Cell {
        Cell::new((s % self.width) as i32, (s / self.width) as i32)
    }

    /// The distance metric as a potential in the value scale of Eq. 1 and 4:
    /// Phi(x) = gamma^(octile(x, T) + rest), the value of going straight to the target T
    /// and on along the route: T the goal and rest 0 while exploring (1 at the goal, the
    /// arrival reward; optimistic, since no path is shorter than the octile distance),
    /// the virtual target on the route.
    ///
    /// octile = (max - min) straight moves + min diagonal ones, so the power is a product
    /// of two table entries (`aim.1` is gamma^rest).
    #[inline]
    fn potential(&self, x: Cell, (at, rest): (Cell, f64)) -> f64 {
        let dx = (x.x - at.x).unsigned_abs() as usize;
        let dy = (x.y - at.y).unsigned_abs() as usize;
        let (long, short) = (dx.max(dy), dx.min(dy));
        self.straight[long - short] * self.diagonal[short] * rest
    }

    /// Q of an entry not learned (Wiewiora, Cottrell & Elkan 2003, look-ahead advice; the
    /// same learning as potential-based shaping): gamma^tau Phi(s') for a legal move, the
    /// Eq. 4 obstacle value -1 otherwise. Without the metric, the seed's zero table.
    #[inline]
    fn prior(&self, s: usize, a: usize, aim: (Cell, f64)) -> f64 {
        let n = self.world.transitions.get(s, a);
        if n == Transitions::BLOCKED {
            REWARD_OBSTACLE
        } else if n as usize == self.goal_i {
            self.discount[a]
        } else if self.p.distance_metric {
            self.discount[a] * self.potential(self.cell(n as usize), aim)
        } else {
            0.0
        }
    }

    /// Explore: write the prior into a row the first time it is read.
    #[inline]
    pub(super) fn touch(&mut self, s: usize) {
        if self.marks[s] == 0 {
            self.marks[s] = 1;
            for a in 0..8 {
                let v = self.prior(s, a, (self.goal, 1.0));
                self.q.set(s, a, v);
            }
        }
    }

    #[inline]
    fn learned(&self, s: usize, a: usize) -> bool {
        self.marks[s] & (1 << a) != 0
    }

    /// Q(s, a) as the behaviour policy sees it.
    #[inline]
    fn behaviour_value(&self, s: usize, a: usize) -> f64 {
        match self.phase {
            Phase::Explore if self.marks[s] != 0 => self.q.get(s, a),
            Phase::Explore => self.prior(s, a, (self.goal, 1.0)),
            Phase::Route if self.learned(s, a) => self.q.get(s, a),
            Phase::Route => self.prior(s, a, self.aim),
        }
    }

    /// max_a Q(s, a) for the bootstrap of Eq. 1 (the state must not be the goal).
    #[inline]
    pub(super) fn state_value(&mut self, s: usize) -> f64 {
        match self.phase {
            Phase::Explore => {
                self.touch(s);
                self.q.max(s)
            }
            Phase::Route => self.q.max(s).max(0.0),
        }
    }

    #[inline]
    fn visits(&self, s: usize) -> u32 {
        let (stamp, n) = self.visits[s];
        if stamp == self.stamp { n } else { 0 }
    }

    #[inline]
    fn visit(&mut self, s: usize) {
        let n = self.visits(s);
        self.visits[s] = (self.stamp, n + 1);
    }

    /// gamma^(beta k): the modified Q-function's penalty for `k` earlier visits, as a
    /// factor (a length of beta cells per visit in the value scale gamma^length).
    #[inline]
    fn penalty(&self, k: u32) -> f64 {
        self.penalty
            .get(k as usize)
            .copied()
            .unwrap_or_else(|| (self.ln_gamma * self.p.beta * f64::from(k)).exp())
    }

    /// Squared Euclidean distance, the tie-break metric.
    #[inline]
    fn metric(a: Cell, b: Cell) -> i64 {
        let (dx, dy) = (i64::from(a.x - b.x), i64::from(a.y - b.y));
        dx * dx + dy * dy
    }

    /// The behaviour policy: argmax over legal moves of Q'(s,a) = Q(s,a) gamma^(beta N(s'))
    /// (the modified Q-function), ties to the move whose s' is nearest the target (the
    /// distance metric), then uniformly at random. Returns (action, s', whether the
    /// penalty changed the choice: the escape mode of the trace).
    fn choose(&self, s: usize, rng: &mut Rng) -> Option<(usize, usize, bool)> {
        let tr = &self.world.transitions;
        let target = match self.phase {
            Phase::Explore => self.goal,
            Phase::Route => self.aim.0,
        };
        let mut best: Option<(usize, usize, f64, i64)> = None;
        let mut ties = 1u32;
        let mut plain_best = f64::NEG_INFINITY;
        let mut values = [0.0; 8];
        for (a, v_a) in values.iter_mut().enumerate() {
            let n = tr.get(s, a);
            if n == Transitions::BLOCKED {
                continue;
            }
            let n = n as usize;
            let q = self.behaviour_value(s, a);
            *v_a = q;
            plain_best = plain_best.max(q);
            let v = q * self.penalty(self.visits(n));
            let d = if self.p.distance_metric {
                Self::metric(self.cell(n), target)
            } else {
                0
            };
            let order = match best {
                None => Ordering::Greater,
                Some((_, _, bv, bd)) => compare(v, bv).then(bd.cmp(&d)),
            };
            match order {
                Ordering::Greater => {
                    best = Some((a, n, v, d));
                    ties = 1;
                }
                Ordering::Equal => {
                    ties += 1;
                    if rng.random_range(0..ties) == 0 {
                        best = Some((a, n, v, d));
                    }
                }
                Ordering::Less => {}
            }
        }
        best.map(|(a, n, _, _)| (a, n, compare(values[a], plain_best) == Ordering::Less))
    }

    /// Eq. 1 with the move's length tau as SMDP duration and `extra` the penalty factor
    /// learned through the return: Q(s,a) += alpha [gamma^tau extra (r + max Q(s')) - Q],
    /// r = 1 and no bootstrap at the goal (Eq. 4, terminal).
    #[inline]
    pub(super) fn update(&mut self, s: usize, a: usize, n: usize, extra: f64) {
        let ahead = if n == self.goal_i {
            1.0
        } else {
            self.state_value(n)
        };
        let target = self.discount[a] * extra * ahead;
        match self.phase {
            Phase::Explore => {
                self.touch(s);
                let old = self.q.get(s, a);
                self.q.set(s, a, old + self.p.alpha * (target - old));
            }
            Phase::Route => {
                let old = self.q.get(s, a);
                self.q.set(s, a, old + self.p.alpha * (target - old));
                self.marks[s] |= 1 << a;
            }
        }
    }

    /// Enter the route phase: the prior moves from the goal to the virtual target, and
    /// what was learned against the goal's optimistic prior is dropped (the route it found
    /// is replayed next).
    pub fn enter_route_phase(&mut self) {
        self.phase = Phase::Route;
        self.queue.clear();
        self.marks.fill(0);
        self.q = QTable::new(self.marks.len());
    }

    /// Replay a loop-free path backwards with Eq. 1 (Lin 1992), so the goal's reward
    /// reaches every cell of the path in one episode.
    pub fn replay(&mut self, path: &[Cell]) {
        let g = &self.world.grid;
        for w in path.windows(2).rev() {
            if let Some(m) = Move::between(w[0], w[1]) {
                self.update(g.index(w[0]), m.index(), g.index(w[1]), 1.0);
            }
        }
    }

    /// One episode from the start; `route` supplies the virtual target in the route
    /// phase.
    pub fn episode(
        &mut self,
        mut route: Option<&mut Route>,
        rng: &mut Rng,
        mut trace: Option<&mut Vec<TraceStep>>,
    ) -> EpisodeResult {
        let world = self.world;
        let (start, goal) = (world.start_index(), self.goal_i);
        // On the route a robot that walked four times the route's moves is lost.
        let budget = match route.as_deref() {
            Some(r) => self
                .p
                .step_budget(world)
                .min(ROUTE_BUDGET.saturating_mul(r.moves())),
            None => self.p.step_budget(world),
        };
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.visits.fill((0, 0));
            self.stamp = 1;
        }
        let mut path = vec![world.start];
        self.in_path[start] = 0;
        let mut s = start;
        self.visit(s);
        if let Some(r) = route.as_deref_mut() {
            r.restart();
        }
        let mut steps = 0;
        let reached = loop {
            if s == goal {
                break true;
            }
            // Each step may replay `planning_updates` more: polled every step.
            if steps >= budget || crate::cancel::requested() {
                break false;
            }
            let here = self.cell(s);
            if let Some(r) = route.as_deref_mut() {
                let (at, rest) = r.advance(s, here, &world.grid);
                self.aim = (at, (self.ln_gamma * rest).exp());
            }
            let Some((a, n, escaped)) = self.choose(s, rng) else {
                break false;
            };
            if let Some(tr) = trace.as_deref_mut() {
                let mode = if escaped { Mode::Escape } else { Mode::Normal };
                let mut step = TraceStep::new(steps, here, mode);
                step.virtual_target = Some(match self.phase {
                    Phase::Explore => self.goal,
                    Phase::Route => self.aim.0,
                });
                tr.push(step);
            }
            // On the route the table holds only values of walked paths, which never fall,
            // so its greedy roll-out cannot loop: the penalty acts on the choice alone.
            let extra = match self.phase {
                Phase::Explore => self.penalty(self.visits(n)),
                Phase::Route => 1.0,
            };
            if self.phase == Phase::Explore {
                self.touch(s);
            }
            let before = self.q.max(s);
            self.update(s, a, n, extra);
            self.queue_state(s, before);
            self.sweep(self.p.planning_updates);
            self.visit(n);
            steps += 1;
            s = n;
            let at = self.in_path[n];
            if at != u32::MAX {
                for gone in path.drain(at as usize + 1..) {
                    self.in_path[world.grid.index(gone)] = u32::MAX;
                }
            } else {
                self.in_path[n] = path.len() as u32;
                path.push(self.cell(n));
            }
        };
        for &c in &path {
            self.in_path[world.grid.index(c)] = u32::MAX;
        }
        EpisodeResult {
            path,
            reached,
            steps,
        }
    }

    /// Q(s, a) as the plan reads it: in the route phase the table learned on the route
    /// (zero where nothing was learned), without the prior.
    #[inline]
    fn plan_value(&self, s: usize, a: usize) -> f64 {
        match self.phase {
            Phase::Explore => self.behaviour_value(s, a),
            Phase::Route => self.q.get(s, a),
        }
    }

    /// The plan: the greedy roll-out of the table from the start (seed Fig. 3), argmax Q
    /// over legal moves, ties to the move nearest the goal, then the move order. `Err`
    /// names why it is not a path.
    pub fn rollout(&mut self) -> Result<Vec<Cell>, (Vec<Cell>, String)> {
        let world = self.world;
        let tr = &world.transitions;
        let budget = self.p.step_budget(world);
        let mut s = world.start_index();
        let mut path = vec![world.start];
        self.in_path[s] = 0;
        let mut why = None;
        for _ in 0..budget {
            if s == self.goal_i {
                break;
            }
            let mut best: Option<(usize, f64, i64)> = None;
            for a in 0..8 {
                let n = tr.get(s, a);
                if n == Transitions::BLOCKED {
                    continue;
                }
                let v = self.plan_value(s, a);
                let d = Self::metric(self.cell(n as usize), self.goal);
                if best.is_none_or(|(_, bv, bd)| compare(v, bv).then(bd.cmp(&d)).is_gt()) {
                    best = Some((n as usize, v, d));
                }
            }
            let Some((n, _, _)) = best else {
                why = Some("the start has no legal move");
                break;
            };
            s = n;
            path.push(self.cell(s));
            if self.in_path[s] != u32::MAX {
                why = Some("the greedy policy loops");
                break;
            }
            self.in_path[s] = 0;
        }
        for &c in &path {
            self.in_path[world.grid.index(c)] = u32::MAX;
        }
        match why {
            None if s == self.goal_i => Ok(path),
            None => Err((path, "the greedy policy exceeds the step budget".into())),
            Some(why) => Err((path, why.into())),
        }
    }
}

/// exp(ln_gamma * step * k) for k = 0 ..= side.
fn powers(ln_gamma: f64, step: f64, side: usize) -> Vec<f64> {
    (0..=side)
        .map(|k| (ln_gamma * step * k as f64).exp())
        .collect()
}

/// Order of two values, equal within the relative [`TIE`].
#[inline]
pub(super) fn compare(v: f64, w: f64) -> Ordering {
    if (v - w).abs() <= TIE * v.abs().max(w.abs()) {
        Ordering::Equal
    } else if v > w {
        Ordering::Greater
    } else {
        Ordering::Less
    }
}
