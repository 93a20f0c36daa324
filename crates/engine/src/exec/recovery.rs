//! Recovery (the behaviour Nav2 keeps apart from planner and controller): what the AMR
//! does when it cannot go on. A small state machine, every transition a trace event with
//! its reason:
//!
//! ```text
//!  follow --(the controller stops for an obstacle, or the planner waits)--> wait
//!  follow --(standing here is safe, following the route is predicted hit
//!            within clear_ahead_s: gap acceptance)--------------------------> wait
//!  wait   --(the controller drives again, the planner goes on and the
//!            route ahead is clear for clear_ahead_s)------------------------> follow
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

use crate::grid::Cell;
use crate::plan::GridWorld;
use crate::predict::{Conflict, Prediction, Trails};
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::Pose;
use crate::robot::kinematics::DriveParams;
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
    /// Gap acceptance (`exec/gap.rs`): where standing is safe, the AMR waits when its route
    /// meets an obstacle within this long and no point before the contact is safe to stop
    /// at, s (CHOICE 2, the prediction's horizon; 0 = off: go on and leave it to the
    /// controller and the back-off). Its measured effect (`no-gap`) is in
    /// docs/algorithms.md.
    pub clear_ahead_s: f64,
}

impl Default for RecoveryParams {
    fn default() -> Self {
        RecoveryParams {
            max_wait_s: 5.0,
            backoff_cells: 3,
            clear_ahead_s: 2.0,
        }
    }
}

impl RecoveryParams {
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::real("max_wait_s", 0.0, 3600.0, "s; 0 = wait for ever"),
            KeyRange::whole("backoff_cells", 0, 100, "cells; 0 = never back off"),
            KeyRange::real("clear_ahead_s", 0.0, 60.0, "s; 0 = off"),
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
    /// How near an obstacle's disc the AMR's centre may come, m.
    pub reach_m: f64,
    /// The AMR's cruise speed now, m/s.
    pub speed_mps: f64,
    /// The AMR where its command takes effect, and its drive train.
    pub pose: Pose,
    pub drive: &'a DriveParams,
    /// The control period, s.
    pub period_s: f64,
    pub prediction: &'a Prediction,
    /// The first predicted contact of the AMR standing at `here` over the horizon (a
    /// patrol does not stop for it), from `prediction`; `None`: standing is safe.
    pub standing: Option<Conflict>,
    /// The first predicted contact of the AMR following its route at `speed_mps` from
    /// here over the horizon when no point before it is safe to stop at, as gap
    /// acceptance judges it (`None`: the route ahead is clear, or leads to a safe stop
    /// first). Worked out only where it is read ([`Recovery::reads_route_conflict`]; else
    /// `None`).
    pub route_conflict: Option<Conflict>,
    /// Gap acceptance: the route's first predicted contact within `clear_ahead_s` when no
    /// point before it is safe to stop at (`exec/gap.rs`). Worked out only where it is
    /// read ([`Recovery::gap_window_unless`]; else `None`).
    pub gap_refused: Option<Conflict>,
    /// Where each obstacle has been (its beat).
    pub trails: &'a Trails,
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

    /// Whether this tick's step reads [`View::route_conflict`], given whether standing
    /// here is predicted to be hit (the roll-out is not worked out otherwise).
    pub fn reads_route_conflict(&self, standing_hit: bool) -> bool {
        self.state == RecoveryState::Follow && standing_hit
    }

    /// The window of gap acceptance ([`View::gap_refused`]) this tick, given whether
    /// standing here is predicted to be hit; `None`: not read.
    pub fn gap_window(&self, standing_hit: bool) -> Option<f64> {
        let reads = matches!(self.state, RecoveryState::Follow | RecoveryState::Wait);
        (reads && !standing_hit && self.p.clear_ahead_s > 0.0).then_some(self.p.clear_ahead_s)
    }

    /// [`Self::gap_window`] when the step can act on the answer: a controller that stops
    /// for an obstacle or a planner that waits (`stops`) sends the AMR to wait whatever
    /// the gap, and a wait with either goes on waiting, so the gap is not read then.
    pub fn gap_window_unless(&self, standing_hit: bool, stops: bool) -> Option<f64> {
        self.gap_window(standing_hit).filter(|_| !stops)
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
                if let Some(ahead) = v.route_conflict
                    && let Some(c) = v.standing
                    && let Some(route) = self.refuge(v)
                {
                    // Neither going on nor stopping is safe: the threat comes whatever the
                    // AMR does on its route, so it leaves the route while there is time.
                    let why = format!(
                        "the route ahead meets obstacle {} in {:.1} s and standing here obstacle {} in {:.1} s",
                        ahead.obstacle + 1,
                        ahead.t,
                        c.obstacle + 1,
                        c.t
                    );
                    self.backoff = route.into_iter().collect();
                    self.go(v.t, RecoveryState::BackOff, why);
                    return self.step(v);
                }
                if let Some(ahead) = v.gap_refused {
                    self.blocker = Some(ahead.obstacle);
                    let why = format!(
                        "the route ahead meets obstacle {} in {:.1} s: wait here, where standing is safe",
                        ahead.obstacle + 1,
                        ahead.t
                    );
                    self.go(v.t, RecoveryState::Wait, why);
                    return Directive::Hold;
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
                if v.blocked.is_none() && !v.holding && v.gap_refused.is_none() {
                    self.go(v.t, RecoveryState::Follow, "clear".into());
                    return Directive::Go;
                }
                if v.blocked.is_some() {
                    self.blocker = v.blocked;
                }
                if let Some(c) = v.standing {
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
                        let (l, r) = super::backoff::drive_to(
                            v.pose,
                            c.centre_m(cs),
                            v.speed_mps,
                            v.drive,
                            v.period_s,
                        );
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

    /// The cells obstacle `k` (every obstacle without one) reaches over the horizon, and
    /// its beat (the cells it crossed lately, enlarged by the reach).
    fn cells_of(&self, v: &View<'_>, k: Option<usize>) -> Vec<Cell> {
        let all = 0..v.prediction.obstacles().len();
        let which: Vec<usize> = match k {
            Some(k) => vec![k],
            None => all.collect(),
        };
        let mut cells: Vec<Cell> = v
            .prediction
            .cells_reached_by(
                which.iter().copied(),
                v.cell_size_m,
                v.reach_m,
                v.prediction.horizon_s(),
            )
            .into_iter()
            .map(|(c, _)| c)
            .collect();
        for &k in &which {
            let r = v.prediction.obstacles()[k].radius + v.reach_m;
            cells.extend(v.trails.cells_near(k, r));
        }
        cells.sort();
        cells.dedup();
        cells.retain(|&c| c != v.cell);
        cells
    }

    fn back_off(&mut self, v: &View<'_>, why: String) -> Directive {
        match self.refuge(v) {
            Some(route) => {
                self.backoff = route.into_iter().collect();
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

    fn refuge(&self, v: &View<'_>) -> Option<Vec<Cell>> {
        super::backoff::refuge(&super::backoff::Ask {
            pose: v.pose,
            speed_mps: v.speed_mps,
            reach_m: v.reach_m,
            drive: v.drive,
            prediction: v.prediction,
            world: v.world,
            cell_size_m: v.cell_size_m,
            max_cells: self.p.backoff_cells,
        })
    }
}

#[cfg(test)]
mod tests;
