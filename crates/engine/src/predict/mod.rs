//! What each dynamic obstacle will do over a short horizon: the one prediction of a tick,
//! built once from what is observed and queried by the planner's online decision, the
//! local controller and recovery alike (nobody else predicts).
//!
//! Two kinds (`[execution.prediction] kind`):
//! - `observed` (the default): each obstacle keeps the velocity estimated from its tracked
//!   poses ([`VelocityEstimator`]), constant over the horizon. This is the collision cone's
//!   own assumption (seed sec. 4.5, Eq. 15-16 take the obstacles' current velocities) and
//!   all a camera gives a real host. Two refinements from the same tracked poses: a
//!   stopping obstacle, or a shuttle whose far end was not seen yet, may come back the
//!   way it came (the reversal), and one heading for a place where it was seen to turn
//!   back turns there again (its beat, [`Trails`]).
//! - `lines`: each obstacle drives its known patrol line at its cruise speed, turning at the
//!   ends. This is the host's own knowledge of the patrols it programmed, not something it
//!   observes, and tables and docs label it so.
//!
//! Units are the caller's: metres and seconds at execution level; on the grid
//! (`plan::dynamic`) cells and steps, a cell of side 1 and a step of 1.

mod conflict;
mod lines;
mod trail;
mod velocity;

pub use lines::Line;
pub use trail::{Beat, Trails};
pub use velocity::VelocityEstimator;

use crate::grid::Cell;
use nalgebra::Vector2;

/// `[execution.prediction]`: how obstacles are predicted.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PredictionParams {
    /// `observed` (constant velocity from tracked poses) or `lines` (the patrols' known
    /// lines: the host's knowledge).
    pub kind: PredictionKind,
    /// How far ahead everyone looks, s (CHOICE 2: a patrol at 0.3 m/s covers 12 cells).
    pub horizon_s: f64,
    /// Sampling step of the queries along the horizon, s (CHOICE 0.1; between samples the
    /// closest approach is computed exactly for straight motion).
    pub step_s: f64,
    /// Tracked poses this far back estimate a velocity (least squares), s (CHOICE 0.2,
    /// four control periods: short enough to see a patrol turn, long enough to average
    /// out a camera's jitter).
    pub window_s: f64,
    /// How long where each obstacle turned back and the cells it crossed are kept, s
    /// (CHOICE 10: a few passes of a patrol). `observed`: an obstacle heading for a turn
    /// seen is predicted to turn there again; recovery's replan routes around the crossed
    /// cells along with where it is predicted to go. 0 = neither.
    pub trail_s: f64,
    /// `observed`: an obstacle slower than this fraction of its fastest velocity of the
    /// last second is stopping, and may come back the way it came at that speed (a patrol
    /// turning at its line's end, a shuttle): both are predicted (CHOICE 0.5). So may one
    /// seen to turn back within `trail_s` that heads for no turn seen (its far end is
    /// unknown). 0 = neither: only the current velocity.
    pub reversal_fraction: f64,
}

/// The kind of prediction (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PredictionKind {
    #[default]
    Observed,
    Lines,
}

impl PredictionKind {
    pub fn as_str(self) -> &'static str {
        match self {
            PredictionKind::Observed => "observed",
            PredictionKind::Lines => "lines",
        }
    }
}

impl Default for PredictionParams {
    fn default() -> Self {
        PredictionParams {
            kind: PredictionKind::Observed,
            horizon_s: 2.0,
            step_s: 0.1,
            window_s: 0.2,
            trail_s: 10.0,
            reversal_fraction: 0.5,
        }
    }
}

impl PredictionParams {
    pub const RANGES: crate::ranges::RangeTable = crate::ranges::RangeTable {
        keys: &[
            crate::ranges::KeyRange::above("horizon_s", 0.0, 60.0, "s"),
            crate::ranges::KeyRange::real("step_s", 0.001, 10.0, "s"),
            crate::ranges::KeyRange::real("window_s", 0.0, 10.0, "s; 0 = the last two poses"),
            crate::ranges::KeyRange::real("trail_s", 0.0, 3600.0, "s; 0 = off"),
            crate::ranges::KeyRange::real(
                "reversal_fraction",
                0.0,
                1.0,
                "of the recent top speed; 0 = off",
            ),
        ],
        tables: &[],
    };
}

/// One way an obstacle may go: constant velocity, or along its line in one direction.
#[derive(Debug, Clone)]
enum Future {
    Straight {
        p: Vector2<f64>,
        v: Vector2<f64>,
    },
    Along {
        line: usize,
        s0: f64,
        dir: f64,
        speed: f64,
        offset: Vector2<f64>,
    },
}

/// One obstacle as predicted: where it is, its velocity, its radius, and its futures (one,
/// or two on a line while it is nearly stopped: it may be turning at either end).
#[derive(Debug, Clone)]
pub struct Predicted {
    pub p: Vector2<f64>,
    /// Velocity now (the estimate, or along its line), per second.
    pub v: Vector2<f64>,
    pub radius: f64,
    futures: Vec<Future>,
}

/// The first time a motion comes within reach of an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conflict {
    /// From now, s.
    pub t: f64,
    /// The obstacle's index.
    pub obstacle: usize,
}

/// The prediction of one tick (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct Prediction {
    kind: PredictionKind,
    horizon: f64,
    step: f64,
    obstacles: Vec<Predicted>,
    lines: Vec<Line>,
}

impl Prediction {
    /// Nothing moves: no obstacles (a static map).
    pub fn empty(params: &PredictionParams) -> Self {
        Prediction {
            kind: params.kind,
            horizon: params.horizon_s,
            step: params.step_s.max(1e-3),
            obstacles: Vec::new(),
            lines: Vec::new(),
        }
    }

    /// Constant velocity: obstacle k at `poses[k]` moving at `velocities[k]`, radius
    /// `radius` (the `observed` kind).
    pub fn observed(
        params: &PredictionParams,
        now: impl IntoIterator<Item = (Vector2<f64>, Vector2<f64>)>,
        radius: f64,
    ) -> Self {
        let mut out = Prediction::empty(params);
        out.kind = PredictionKind::Observed;
        out.obstacles = now
            .into_iter()
            .map(|(p, v)| Predicted {
                p,
                v,
                radius,
                futures: vec![Future::Straight { p, v }],
            })
            .collect();
        out
    }

    /// The `observed` kind, with the reversal of each stopping obstacle: obstacle k, whose
    /// fastest velocity of the last second was `peaks[k]`, is also predicted to come back
    /// at `-peaks[k]` while it is slower than `reversal_fraction` of it.
    pub fn observed_with_reversals(
        params: &PredictionParams,
        now: &[(Vector2<f64>, Vector2<f64>)],
        peaks: &[Vector2<f64>],
        radius: f64,
    ) -> Self {
        let mut out = Prediction::observed(params, now.iter().copied(), radius);
        let f = params.reversal_fraction;
        for (o, &peak) in out.obstacles.iter_mut().zip(peaks) {
            if f > 0.0 && peak.norm() > 1e-6 && o.v.norm() < f * peak.norm() {
                o.futures.push(Future::Straight { p: o.p, v: -peak });
            }
        }
        out
    }

    /// Each obstacle's beat, learned from its trail ([`Trails::beat`]): a future at
    /// constant velocity that heads for a place where the obstacle was seen to turn back
    /// is predicted to drive there, turn, and come back to the turn before (or on), back
    /// and forth, as a patrol on a known line does (the `lines` kind) but on the line its
    /// turns were seen at. A future with no turn ahead keeps its velocity; when the
    /// obstacle was seen to turn back elsewhere (it shuttles, and the end it heads for was
    /// not seen yet) and reversals are predicted (`reversal_fraction` > 0), it may also
    /// turn back at any moment: the reversal at `-v` from now is predicted beside it, the
    /// worst case for whoever follows it along its beat (a robot that went through a door
    /// behind it).
    pub fn with_beats(mut self, trails: &Trails, params: &PredictionParams) -> Self {
        let long = 4.0 * self.horizon;
        let reverse = params.reversal_fraction > 0.0;
        for (k, o) in self.obstacles.iter_mut().enumerate() {
            let mut back = None;
            for f in &mut o.futures {
                let Future::Straight { p, v } = *f else {
                    continue;
                };
                let Some(b) = trails.beat(k, p, v) else {
                    if reverse && trails.turned(k) && v.norm() > 1e-6 {
                        back = Some(Future::Straight { p, v: -v });
                    }
                    continue;
                };
                let speed = v.norm();
                let to = b.ahead - p;
                // No turn seen behind: a far end it cannot reach within any query.
                let from = b
                    .behind
                    .unwrap_or_else(|| p - to.normalize() * (speed * long));
                let line = Line::new(vec![from, b.ahead]);
                let (_, s0) = line.nearest(p);
                let offset = p - line.point(s0);
                self.lines.push(line);
                *f = Future::Along {
                    line: self.lines.len() - 1,
                    s0,
                    dir: 1.0,
                    speed,
                    offset,
                };
            }
            o.futures.extend(back);
        }
        self
    }

    /// Along known lines: obstacle k at `now[k]` (position, observed velocity) on
    /// `lines[k]` at `speeds[k]` (the `lines` kind). An obstacle with no line is predicted
    /// at constant velocity.
    pub fn along_lines(
        params: &PredictionParams,
        now: &[(Vector2<f64>, Vector2<f64>)],
        lines: &[Line],
        speeds: &[f64],
        radius: f64,
    ) -> Self {
        let mut out = Prediction::empty(params);
        out.kind = PredictionKind::Lines;
        out.lines = lines.to_vec();
        out.obstacles = now
            .iter()
            .enumerate()
            .map(|(k, &(p, v))| {
                let futures = match (lines.get(k), speeds.get(k)) {
                    (Some(l), Some(&speed)) if l.len() >= 2 => {
                        l.futures(k, p, v, speed.max(v.norm()))
                    }
                    _ => vec![Future::Straight { p, v }],
                };
                let v_now = match futures.first() {
                    Some(f @ Future::Along { .. }) => out.velocity_of(f),
                    _ => v,
                };
                Predicted {
                    p,
                    v: v_now,
                    radius,
                    futures,
                }
            })
            .collect();
        out
    }

    pub fn kind(&self) -> PredictionKind {
        self.kind
    }

    pub fn horizon_s(&self) -> f64 {
        self.horizon
    }

    pub fn step_s(&self) -> f64 {
        self.step
    }

    pub fn obstacles(&self) -> &[Predicted] {
        &self.obstacles
    }

    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }

    fn velocity_of(&self, f: &Future) -> Vector2<f64> {
        match *f {
            Future::Straight { v, .. } => v,
            Future::Along {
                line,
                s0,
                dir,
                speed,
                ..
            } => self.lines[line].tangent(s0, dir) * speed,
        }
    }

    fn at(&self, f: &Future, t: f64) -> Vector2<f64> {
        match *f {
            Future::Straight { p, v } => p + v * t,
            Future::Along {
                line,
                s0,
                dir,
                speed,
                offset,
            } => self.lines[line].point(s0 + dir * speed * t) + offset,
        }
    }

    /// Where obstacle `k` may be `t` from now: one point per future.
    pub fn positions(&self, k: usize, t: f64) -> impl Iterator<Item = Vector2<f64>> + '_ {
        self.obstacles
            .get(k)
            .into_iter()
            .flat_map(move |o| o.futures.iter().map(move |f| self.at(f, t)))
    }

    /// Every cell (of side `cell`) whose centre an obstacle's disc, enlarged by `reach`,
    /// covers at some instant within `within_s` from now, with the earliest such instant
    /// (sampled at the prediction's step); each cell once. For the planners: the cells a
    /// move must not enter, or whose values the distortion lowers.
    pub fn cells_reached(&self, cell: f64, reach: f64, within_s: f64) -> Vec<(Cell, f64)> {
        self.cells_reached_by(0..self.obstacles.len(), cell, reach, within_s)
    }

    /// [`Self::cells_reached`] by the obstacles `which` only.
    pub fn cells_reached_by(
        &self,
        which: impl IntoIterator<Item = usize>,
        cell: f64,
        reach: f64,
        within_s: f64,
    ) -> Vec<(Cell, f64)> {
        let n = (within_s.max(0.0) / self.step).ceil() as u32;
        let mut discs = Vec::new();
        for k in which.into_iter().filter(|&k| k < self.obstacles.len()) {
            let r = self.obstacles[k].radius + reach;
            for i in 0..=n {
                let t = (f64::from(i) * self.step).min(within_s.max(0.0));
                discs.extend(self.positions(k, t).map(|q| (q, r, t)));
            }
        }
        // Each cell's place in `out`, over the box of every disc's square of cells
        // ([`cells_within`]'s): a look-up per cell, not a search of the list.
        let square = |&(q, r, _): &(Vector2<f64>, f64, f64)| {
            let c = Cell::containing(q.x, q.y, cell);
            let (cx, cy) = (c.x, c.y);
            let reach = ((r / cell).ceil() as i32).max(0);
            (cx - reach, cy - reach, cx + reach, cy + reach)
        };
        let (x0, y0, x1, y1) = discs.iter().map(square).fold(
            (i32::MAX, i32::MAX, i32::MIN, i32::MIN),
            |(a, b, c, d), (e, f, g, h)| (a.min(e), b.min(f), c.max(g), d.max(h)),
        );
        let width = (i64::from(x1) - i64::from(x0) + 1).max(0) as usize;
        let height = (i64::from(y1) - i64::from(y0) + 1).max(0) as usize;
        let mut place = vec![u32::MAX; width * height];
        let mut out: Vec<(Cell, f64)> = Vec::with_capacity(place.len().min(1 << 12));
        for (q, r, t) in discs {
            for_cells_within(q, r, cell, |c| {
                let at = (c.y - y0) as usize * width + (c.x - x0) as usize;
                match place[at] {
                    u32::MAX => {
                        place[at] = out.len() as u32;
                        out.push((c, t));
                    }
                    i => {
                        let e = &mut out[i as usize];
                        if e.1 > t {
                            e.1 = t;
                        }
                    }
                }
            });
        }
        out
    }
}

/// The cells (side `cell`) whose centres lie within `r` of `q`, and always the cell that
/// holds `q`.
pub fn cells_within(q: Vector2<f64>, r: f64, cell: f64) -> Vec<Cell> {
    // Room for the whole square at once.
    let side = (2 * ((r / cell).ceil() as i32).max(0) + 1) as usize;
    let mut out = Vec::with_capacity(side * side + 1);
    for_cells_within(q, r, cell, |c| out.push(c));
    out
}

/// [`cells_within`], each cell handed to `f` in the same order, nothing collected.
fn for_cells_within(q: Vector2<f64>, r: f64, cell: f64, mut f: impl FnMut(Cell)) {
    let (cx, cy) = ((q.x / cell).floor() as i32, (q.y / cell).floor() as i32);
    let reach = (r / cell).ceil() as i32;
    let own = Cell::new(cx, cy);
    f(own);
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            let c = Cell::new(cx + dx, cy + dy);
            let centre = Vector2::new((f64::from(c.x) + 0.5) * cell, (f64::from(c.y) + 0.5) * cell);
            if c != own && (centre - q).norm() < r {
                f(c);
            }
        }
    }
}

#[cfg(test)]
mod tests;
