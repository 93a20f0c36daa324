//! Recovery (the behaviour Nav2 keeps apart from planner and controller): what the AMR
//! does when it cannot go on. A small state machine, every transition a trace event with
//! its reason:
//!
//! ```text
//!  follow --(the controller stops for an obstacle, or the planner waits)--> wait
//!  wait   --(the controller drives again and the planner goes on)--------> follow
//!  wait   --(standing here is predicted to be hit)-------------------------> back off
//!  wait   --(waited max_wait_s)--> replan: a route around the cells the blocking
//!            obstacle reaches over the horizon; found --> follow, none --> back off
//!  follow --(no nearer the goal for max_wait_s: dodging back and forth)----> replan
//!  back off: drive to the nearest free cell within `backoff_cells` that no obstacle is
//!            predicted to reach, or the one reached last --(there, or max_wait_s)--> wait
//! ```
//!
//! The back-off is a manoeuvre of recovery's own (Nav2's back-up behaviour): it drives the
//! wheels itself, cell by cell along the way it found, forward or in reverse, whichever
//! faces the next cell (a robot that an obstacle comes at head-on backs away at once
//! instead of turning round first). The controller is not asked meanwhile: its cone would
//! refuse every motion this close to the obstacle.
//!
//! Progress is the shortest grid length from the AMR's cell to the goal (the static map's,
//! searched once per world): not a planner's value, just a yardstick of "nearer".

use crate::control::wheel_commands;
use crate::grid::{Cell, Move, Transitions};
use crate::plan::GridWorld;
use crate::predict::Prediction;
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::Pose;
use crate::robot::kinematics::{DriveParams, wrap_angle};
use nalgebra::Vector2;
use std::collections::VecDeque;
use std::sync::Arc;

/// `[execution.recovery]`.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecoveryParams {
    /// The bounded wait: after standing this long for an obstacle, or as long without
    /// getting nearer the goal, go around, s (CHOICE 5; 0 = wait for ever).
    pub max_wait_s: f64,
    /// How far a back-off may go to find free space, cells (CHOICE 3).
    pub backoff_cells: u32,
}

impl Default for RecoveryParams {
    fn default() -> Self {
        RecoveryParams {
            max_wait_s: 5.0,
            backoff_cells: 3,
        }
    }
}

impl RecoveryParams {
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::real("max_wait_s", 0.0, 3600.0, "s; 0 = wait for ever"),
            KeyRange::whole("backoff_cells", 0, 100, "cells; 0 = never back off"),
        ],
        tables: &[],
    };
}

/// Recovery's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RecoveryState {
    Follow,
    Wait,
    BackOff,
}

impl RecoveryState {
    pub fn as_str(self) -> &'static str {
        match self {
            RecoveryState::Follow => "follow",
            RecoveryState::Wait => "wait",
            RecoveryState::BackOff => "back-off",
        }
    }
}

/// One transition, for traces and the console. A replan keeps the state (`from == to`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Transition {
    pub time_s: f64,
    pub from: RecoveryState,
    pub to: RecoveryState,
    pub reason: String,
}

impl std::fmt::Display for Transition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}->{}: {}",
            self.from.as_str(),
            self.to.as_str(),
            self.reason
        )
    }
}

/// How often each recovery happened in one execution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct RecoveryCounts {
    pub waits: u32,
    pub replans: u32,
    pub backoffs: u32,
}

/// What the executor is to do this tick.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Directive {
    /// Carry on: the planner's route, the controller's command.
    Go,
    /// Stand.
    Hold,
    /// Ask the planner for a route around these cells (then [`Recovery::replanned`]).
    Replan(Vec<Cell>),
    /// Drive the wheels so (the back-off), the controller and the planner not asked.
    Wheels(i16, i16),
}

/// What recovery sees in a tick.
pub(crate) struct View<'a> {
    pub t: f64,
    pub cell: Cell,
    /// The controller stopped for this obstacle last tick.
    pub blocked: Option<usize>,
    /// The planner's decision holds the AMR.
    pub holding: bool,
    /// The AMR at its position, m, and how near an obstacle's disc it may come.
    pub here: Vector2<f64>,
    pub reach_m: f64,
    /// The AMR's cruise speed now, m/s.
    pub speed_mps: f64,
    /// The AMR where its command takes effect, and its drive train.
    pub pose: Pose,
    pub drive: &'a DriveParams,
    pub prediction: &'a Prediction,
    pub world: &'a GridWorld,
    pub cell_size_m: f64,
}

pub(crate) struct Recovery {
    p: RecoveryParams,
    state: RecoveryState,
    since: f64,
    /// The obstacle waited for.
    blocker: Option<usize>,
    /// Grid length to the goal per cell (infinite where unreachable).
    togo: Arc<[f64]>,
    /// The nearest the AMR has been to the goal, and since when.
    best: (f64, f64),
    /// The back-off's way, the next cell first.
    backoff: VecDeque<Cell>,
    pub counts: RecoveryCounts,
    pub transitions: Vec<Transition>,
}

impl Recovery {
    pub fn new(p: RecoveryParams, world: &GridWorld) -> Self {
        Recovery {
            p,
            state: RecoveryState::Follow,
            since: 0.0,
            blocker: None,
            togo: world.lengths_to_goal(),
            best: (f64::INFINITY, 0.0),
            backoff: VecDeque::new(),
            counts: RecoveryCounts::default(),
            transitions: Vec::new(),
        }
    }

    pub fn state(&self) -> RecoveryState {
        self.state
    }

    fn go(&mut self, t: f64, to: RecoveryState, reason: String) {
        match to {
            RecoveryState::Wait if self.state == RecoveryState::Follow => self.counts.waits += 1,
            RecoveryState::BackOff => self.counts.backoffs += 1,
            _ => {}
        }
        self.transitions.push(Transition {
            time_s: t,
            from: self.state,
            to,
            reason,
        });
        self.state = to;
        self.since = t;
    }

    /// Whether the AMR got nearer the goal than it ever was (the last detour worked).
    pub fn new_best(&mut self, v: &View<'_>) -> bool {
        let d = self
            .togo
            .get(v.world.grid.index(v.cell))
            .copied()
            .unwrap_or(f64::INFINITY);
        if d < self.best.0 - 1e-9 {
            self.best = (d, v.t);
            true
        } else {
            false
        }
    }

    /// This tick's directive.
    pub fn step(&mut self, v: &View<'_>) -> Directive {
        let bounded = self.p.max_wait_s > 0.0;
        let stuck_for = v.t - self.since;
        match self.state {
            RecoveryState::Follow => {
                if v.blocked.is_some() || v.holding {
                    self.blocker = v.blocked;
                    let why = match v.blocked {
                        Some(k) => format!("the controller stops for obstacle {}", k + 1),
                        None => "the planner waits".to_string(),
                    };
                    self.go(v.t, RecoveryState::Wait, why);
                    return self.step(v);
                }
                if bounded && v.t - self.best.1 >= self.p.max_wait_s {
                    self.best.1 = v.t;
                    self.counts.replans += 1;
                    self.transitions.push(Transition {
                        time_s: v.t,
                        from: self.state,
                        to: self.state,
                        reason: format!(
                            "no nearer the goal for {:.1} s: replan",
                            self.p.max_wait_s
                        ),
                    });
                    return Directive::Replan(self.cells_of(v, None));
                }
                Directive::Go
            }
            RecoveryState::Wait => {
                if v.blocked.is_none() && !v.holding {
                    self.go(v.t, RecoveryState::Follow, "clear".into());
                    return Directive::Go;
                }
                if v.blocked.is_some() {
                    self.blocker = v.blocked;
                }
                if let Some(c) = v.prediction.standing_conflict(v.here, v.reach_m) {
                    let why = format!(
                        "standing here obstacle {} reaches it in {:.1} s",
                        c.obstacle + 1,
                        c.t
                    );
                    return self.back_off(v, why);
                }
                if bounded && stuck_for >= self.p.max_wait_s {
                    self.since = v.t;
                    self.best.1 = v.t;
                    self.counts.replans += 1;
                    self.transitions.push(Transition {
                        time_s: v.t,
                        from: self.state,
                        to: self.state,
                        reason: format!(
                            "waited {:.1} s: replan around the obstacle",
                            self.p.max_wait_s
                        ),
                    });
                    return Directive::Replan(self.cells_of(v, self.blocker));
                }
                Directive::Hold
            }
            RecoveryState::BackOff => {
                let cs = v.cell_size_m;
                while let Some(&c) = self.backoff.front() {
                    let (x, y) = c.centre_m(cs);
                    if (x - v.pose.x_m).hypot(y - v.pose.y_m) < 0.3 * cs {
                        self.backoff.pop_front();
                    } else {
                        break;
                    }
                }
                let timed_out = bounded && stuck_for >= self.p.max_wait_s;
                match self.backoff.front() {
                    Some(&c) if !timed_out => {
                        let (l, r) = drive_to(v.pose, c.centre_m(cs), v.speed_mps, v.drive);
                        Directive::Wheels(l, r)
                    }
                    _ => {
                        let why = if timed_out {
                            "back-off timed out"
                        } else {
                            "reached free space"
                        };
                        self.go(v.t, RecoveryState::Wait, why.into());
                        Directive::Hold
                    }
                }
            }
        }
    }

    /// The planner's answer to [`Directive::Replan`]: `found` a route, or none.
    pub fn replanned(&mut self, v: &View<'_>, found: bool) -> Directive {
        if found {
            if self.state != RecoveryState::Follow {
                self.go(v.t, RecoveryState::Follow, "a route around it".into());
            }
            Directive::Go
        } else {
            self.back_off(v, "no route around it".into())
        }
    }

    /// The cells obstacle `k` (every obstacle without one) reaches over the horizon.
    fn cells_of(&self, v: &View<'_>, k: Option<usize>) -> Vec<Cell> {
        let all = 0..v.prediction.obstacles().len();
        let which: Vec<usize> = match k {
            Some(k) => vec![k],
            None => all.collect(),
        };
        v.prediction
            .cells_reached_by(which, v.cell_size_m, v.reach_m, v.prediction.horizon_s())
            .into_iter()
            .map(|(c, _)| c)
            .filter(|&c| c != v.cell)
            .collect()
    }

    fn back_off(&mut self, v: &View<'_>, why: String) -> Directive {
        match self.refuge(v) {
            Some(route) => {
                self.backoff = route.into_iter().skip(1).collect();
                self.go(v.t, RecoveryState::BackOff, why);
                self.step(v)
            }
            None => {
                if self.state != RecoveryState::Wait {
                    self.go(
                        v.t,
                        RecoveryState::Wait,
                        format!("{why}; no free space to back off into"),
                    );
                }
                Directive::Hold
            }
        }
    }

    /// The way to the cell within `backoff_cells` moves that an obstacle reaches last
    /// over the horizon (never, best), the nearest of those; through cells the AMR leaves
    /// before an obstacle is predicted to reach them (at its cruise speed). `None` when
    /// nothing beats staying.
    fn refuge(&self, v: &View<'_>) -> Option<Vec<Cell>> {
        if self.p.backoff_cells == 0 {
            return None;
        }
        let reached =
            v.prediction
                .cells_reached(v.cell_size_m, v.reach_m, v.prediction.horizon_s());
        let when = |c: Cell| {
            reached
                .iter()
                .find(|(r, _)| *r == c)
                .map_or(f64::INFINITY, |(_, t)| *t)
        };
        let cell_s = v.cell_size_m / v.speed_mps.max(1e-6);
        let g = &v.world.grid;
        let mut parent = vec![u32::MAX; g.len()];
        let mut depth = vec![u32::MAX; g.len()];
        let start = g.index(v.cell);
        depth[start] = 0;
        let mut queue = VecDeque::from([start]);
        let mut best: Option<(f64, u32, usize)> = None;
        while let Some(s) = queue.pop_front() {
            let t = when(g.cell(s));
            let better = match best {
                None => true,
                Some((bt, bd, _)) => t > bt + 1e-9 || (t >= bt - 1e-9 && depth[s] < bd),
            };
            if s != start && better {
                best = Some((t, depth[s], s));
            }
            if depth[s] >= self.p.backoff_cells {
                continue;
            }
            for m in Move::ALL {
                let nb = v.world.transitions.get(s, m.index());
                if nb == Transitions::BLOCKED || depth[nb as usize] != u32::MAX {
                    continue;
                }
                let nb = nb as usize;
                // Left again before an obstacle gets there, or never reached.
                let leave_s = f64::from(depth[s] + 2) * cell_s;
                if when(g.cell(nb)) <= leave_s {
                    continue;
                }
                depth[nb] = depth[s] + 1;
                parent[nb] = s as u32;
                queue.push_back(nb);
            }
        }
        let (t, _, target) = best?;
        if t <= when(v.cell) + 1e-9 {
            return None;
        }
        let mut route = vec![g.cell(target)];
        let mut s = target;
        while parent[s] != u32::MAX {
            s = parent[s] as usize;
            route.push(g.cell(s));
        }
        route.reverse();
        Some(route)
    }
}

/// Wheel commands that take the AMR at `pose` toward `target` (m) at up to `speed_mps`:
/// forward when the target is ahead of its axle, in reverse when it is behind, turning at
/// a rate proportional to the heading error (CHOICE: 4 rad/s per rad, the speed falling
/// with the cosine of the error so that it turns before it drives).
fn drive_to(pose: Pose, target: (f64, f64), speed_mps: f64, drive: &DriveParams) -> (i16, i16) {
    let bearing = (target.1 - pose.y_m).atan2(target.0 - pose.x_m);
    let ahead = wrap_angle(bearing - pose.heading_rad);
    let (error, sign) = if ahead.abs() <= std::f64::consts::FRAC_PI_2 {
        (ahead, 1.0)
    } else {
        (wrap_angle(ahead - std::f64::consts::PI), -1.0)
    };
    let v = sign * speed_mps * error.cos().max(0.0).powi(2);
    wheel_commands(drive, v, 4.0 * error)
}

#[cfg(test)]
mod tests;
