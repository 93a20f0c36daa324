//! The prediction's conflict queries: when a robot moving on a path, or standing, first
//! comes within reach of an obstacle's disc, walked in the prediction's steps (between two
//! samples both move straight, and their closest approach is exact).

use super::{Conflict, Future, Prediction};
use nalgebra::Vector2;

impl Prediction {
    /// The closest any future of obstacle `k` comes to a point moving straight from `q0`
    /// at `t0` to `q1` at `t1` (both move straight between the two instants), minus the
    /// obstacle's radius.
    pub(super) fn gap_between(
        &self,
        k: usize,
        (q0, q1): (Vector2<f64>, Vector2<f64>),
        (t0, t1): (f64, f64),
    ) -> f64 {
        let o = &self.obstacles[k];
        o.futures
            .iter()
            .map(|f| {
                let r0 = q0 - self.at(f, t0);
                let dr = (q1 - self.at(f, t1)) - r0;
                let u = if dr.norm_squared() > 1e-18 {
                    (-r0.dot(&dr) / dr.norm_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (r0 + dr * u).norm()
            })
            .fold(f64::INFINITY, f64::min)
            - o.radius
    }

    /// The steps of `path` (position at time t from now) over `horizon`: each step's
    /// start and end time, and positions at both.
    fn steps<'a>(
        &self,
        path: &'a dyn Fn(f64) -> Vector2<f64>,
        horizon: f64,
    ) -> impl Iterator<Item = Step> + 'a {
        let step = self.step;
        let n = (horizon / step).ceil().max(1.0) as u32;
        (1..=n).scan(path(0.0), move |q, k| {
            let (t0, t1) = (f64::from(k - 1) * step, (f64::from(k) * step).min(horizon));
            let q1 = path(t1);
            Some(Step {
                t: (t0, t1),
                q: (std::mem::replace(q, q1), q1),
            })
        })
    }

    /// How fast obstacle `k` may move: its fastest future's speed (a future starts where
    /// its obstacle is, and a point along a line moves no faster than along the line).
    fn top_speed(&self, k: usize) -> f64 {
        self.obstacles[k]
            .futures
            .iter()
            .map(|f| match *f {
                Future::Straight { v, .. } => v.norm(),
                Future::Along { speed, .. } => speed.abs(),
            })
            .fold(0.0, f64::max)
    }

    /// `f` of every obstacle's [`Self::top_speed`], on the stack for a few obstacles (the
    /// conflict queries run thousands of times an execution).
    fn with_top_speeds<R>(&self, f: impl FnOnce(&[f64]) -> R) -> R {
        const FEW: usize = 8;
        let n = self.obstacles.len();
        if n <= FEW {
            let mut speeds = [0.0; FEW];
            for (k, s) in speeds[..n].iter_mut().enumerate() {
                *s = self.top_speed(k);
            }
            f(&speeds[..n])
        } else {
            f(&(0..n).map(|k| self.top_speed(k)).collect::<Vec<_>>())
        }
    }

    /// The first obstacle, in order, that comes within `reach` of a robot on `s`. One that
    /// is too far away to come within reach by the step's end, at its top speed
    /// (`speeds[k]`), is not worked out: the answer is the same.
    fn conflict_over(&self, s: &Step, reach: f64, speeds: &[f64]) -> Option<Conflict> {
        (0..self.obstacles.len())
            .find(|&k| {
                let o = &self.obstacles[k];
                let within = o.radius + reach + speeds[k] * s.t.1;
                !out_of_reach(o.p, s.q, within) && self.gap_between(k, s.q, s.t) < reach
            })
            .map(|obstacle| Conflict { t: s.t.0, obstacle })
    }

    /// The first time within the horizon that a robot moving on `path` comes within
    /// `reach` of an obstacle's disc (`reach` = its own radius plus a margin); `None` =
    /// clear.
    pub fn first_conflict(
        &self,
        path: &dyn Fn(f64) -> Vector2<f64>,
        reach: f64,
    ) -> Option<Conflict> {
        self.first_conflict_within(path, reach, self.horizon)
    }

    /// [`Self::first_conflict_within`] of a path that has reached `p` at `from_s` (a
    /// multiple of the step) and stands there: the samples before `from_s` are skipped,
    /// the caller having checked the way there.
    pub fn standing_conflict_after(
        &self,
        p: Vector2<f64>,
        reach: f64,
        from_s: f64,
        horizon: f64,
    ) -> Option<Conflict> {
        let step = self.step;
        let n = (horizon / step).ceil().max(1.0) as u32;
        let first = (from_s / step).round().max(0.0) as u32 + 1;
        self.with_top_speeds(|speeds| {
            (first..=n).find_map(|k| {
                let s = Step {
                    t: (f64::from(k - 1) * step, (f64::from(k) * step).min(horizon)),
                    q: (p, p),
                };
                self.conflict_over(&s, reach, speeds)
            })
        })
    }

    /// [`Self::first_conflict`] over `horizon` (s) instead of the prediction's own.
    pub fn first_conflict_within(
        &self,
        path: &dyn Fn(f64) -> Vector2<f64>,
        reach: f64,
        horizon: f64,
    ) -> Option<Conflict> {
        if self.obstacles.is_empty() {
            return None;
        }
        self.with_top_speeds(|speeds| {
            self.steps(path, horizon)
                .find_map(|s| self.conflict_over(&s, reach, speeds))
        })
    }

    /// The smallest gap between an obstacle's disc and a robot moving on `path` within
    /// `horizon` (m; negative = overlap; infinite without obstacles).
    pub fn smallest_gap(&self, path: &dyn Fn(f64) -> Vector2<f64>, horizon: f64) -> f64 {
        self.steps(path, horizon.min(self.horizon))
            .flat_map(|s| (0..self.obstacles.len()).map(move |k| self.gap_between(k, s.q, s.t)))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether standing at `p` is predicted to be reached by an obstacle within the
    /// horizon (closer than `reach` to its disc): a patrol does not stop for the robot.
    pub fn standing_conflict(&self, p: Vector2<f64>, reach: f64) -> Option<Conflict> {
        self.first_conflict(&|_| p, reach)
    }
}

/// One step of a robot's motion: its start and end time, and positions at both.
struct Step {
    t: (f64, f64),
    q: (Vector2<f64>, Vector2<f64>),
}

/// Whether a point within `within` of `c` can be no nearer than `within` to a robot moving
/// straight from `q.0` to `q.1`: the segment's box is farther from `c` than that, by more
/// than rounding (some 1e-16 m a metre; 1e-9 m keeps every skipped gap above the reach).
fn out_of_reach(c: Vector2<f64>, q: (Vector2<f64>, Vector2<f64>), within: f64) -> bool {
    let gap = |c: f64, a: f64, b: f64| (a.min(b) - c).max(c - a.max(b)).max(0.0);
    let (dx, dy) = (gap(c.x, q.0.x, q.1.x), gap(c.y, q.0.y, q.1.y));
    let bound = within + 1e-9;
    within >= 0.0 && dx * dx + dy * dy > bound * bound
}
