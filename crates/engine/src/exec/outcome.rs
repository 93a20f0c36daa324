//! What an execution produces: its outcome (the one execution record that every report and
//! the console read), why it failed, and one record per control tick for traces.

use super::recovery::{RecoveryCounts, RecoveryState, Transition};
use crate::control::ControlMode;
use crate::grid::Cell;
use crate::plan::Mode;
use crate::robot::{Collision, Contact, MotorCommand, Pose};
use serde::{Serialize, Serializer};

/// Why an execution failed.
#[derive(Debug, Clone, PartialEq)]
pub enum FailureReason {
    /// Planning gave no route to the goal, so there was nothing to drive (the run still
    /// counts: success is over all runs).
    NoPlan(String),
    /// The AMR touched something.
    Collision(Collision),
    /// The target area was not reached within `time_limit_s`.
    TimeLimit,
    /// The backend reported an error; `link_lost` when it was
    /// [`BackendError::LinkLost`](crate::robot::BackendError::LinkLost).
    Backend { message: String, link_lost: bool },
    /// Not attempted: the robot link was lost earlier, or could not be opened.
    Skipped(String),
    /// The planner's online decision gave up (DOQL's optimization-mode budget).
    Stuck(String),
    /// The run was cancelled (the console restarted or quit, or a signal).
    Cancelled,
    /// The link's round-trip time exceeded the longest the AMR can drive with
    /// (`exec::latency`): stopped before it drove blind into something. A fault of the
    /// link, not a result of the planner.
    LinkTooSlow {
        rtt_ms: f64,
        limit_ms: f64,
        /// The control period the limit was for (stretched by a slow link), ms.
        period_ms: f64,
    },
}

impl FailureReason {
    pub(crate) fn backend(e: &crate::robot::BackendError) -> Self {
        FailureReason::Backend {
            message: e.to_string(),
            link_lost: matches!(e, crate::robot::BackendError::LinkLost(_)),
        }
    }

    /// Whether the robot link was lost (later executions on it are not attempted).
    pub fn is_link_lost(&self) -> bool {
        matches!(
            self,
            FailureReason::Backend {
                link_lost: true,
                ..
            }
        )
    }

    /// Whether the run could not be carried out because of the robot link (as opposed to
    /// a result of the planner and the controller).
    pub fn is_link_failure(&self) -> bool {
        matches!(
            self,
            FailureReason::Backend { .. }
                | FailureReason::Skipped(_)
                | FailureReason::LinkTooSlow { .. }
        )
    }
}

impl std::fmt::Display for FailureReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FailureReason::NoPlan(why) => write!(f, "no plan: {why}"),
            FailureReason::Collision(c) => match c.with {
                Contact::Static(cell) => write!(
                    f,
                    "collision with a static obstacle at {cell} after {:.2} s",
                    c.time_s
                ),
                Contact::Boundary => write!(f, "left the map after {:.2} s", c.time_s),
                Contact::Robot(r) => {
                    let other = if c.robot == 0 { r } else { c.robot };
                    write!(
                        f,
                        "collision with dynamic obstacle {other} after {:.2} s",
                        c.time_s
                    )
                }
            },
            FailureReason::TimeLimit => write!(f, "target not reached within the time limit"),
            FailureReason::Backend { message, .. } => write!(f, "backend: {message}"),
            FailureReason::Skipped(why) => write!(f, "skipped: {why}"),
            FailureReason::Stuck(why) => write!(f, "planner gave up: {why}"),
            FailureReason::Cancelled => write!(f, "cancelled"),
            FailureReason::LinkTooSlow {
                rtt_ms,
                limit_ms,
                period_ms,
            } => write!(
                f,
                "link too slow (rtt {rtt_ms:.0} ms > {limit_ms:.0} ms limit at a {period_ms:.0} ms \
                 control period: even at its slowest the AMR would drive more than \
                 [execution] blind_cells between a pose and the command answering it; \
                 see docs/protocol.md, Latency)"
            ),
        }
    }
}

/// Results files carry the reason as the sentence a user reads.
fn reason_text<S: Serializer>(r: &Option<FailureReason>, s: S) -> Result<S::Ok, S::Error> {
    r.as_ref().map(ToString::to_string).serialize(s)
}

/// How many online decisions the planner took in each of its modes during the execution
/// (DOQL's normal / distortion / optimization; every planner can wait).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
pub struct ModeCounts {
    pub normal: u32,
    pub escape: u32,
    pub distortion: u32,
    pub optimization: u32,
    pub wait: u32,
    /// Decisions whose move differs from the learned table's undistorted greedy step (what
    /// QL would have done): DOQL's distortion and optimization changing the route.
    #[serde(default)]
    pub overrides: u32,
}

impl ModeCounts {
    pub fn add(&mut self, mode: Mode) {
        let slot = match mode {
            Mode::Normal => &mut self.normal,
            Mode::Escape => &mut self.escape,
            Mode::Distortion => &mut self.distortion,
            Mode::Optimization => &mut self.optimization,
            Mode::Wait => &mut self.wait,
        };
        *slot += 1;
    }

    pub fn total(&self) -> u32 {
        self.normal + self.escape + self.distortion + self.optimization + self.wait
    }
}

/// The result of one execution: the execution record of a run. A value that was not
/// measured (an execution that never drove: no plan, no link, skipped) is `None`, which the
/// results files show as `null` / an empty field / `n/a`, never as 0. Read back (a run
/// log), `failure` is not: its text form is for people, and the log keeps it beside the
/// record in full.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ExecutionOutcome {
    /// Target area reached, no collision, within the time limit.
    pub success: bool,
    #[serde(serialize_with = "reason_text", skip_deserializing)]
    pub failure: Option<FailureReason>,
    /// Backend clock from the first observation to the end, s.
    pub time_taken_s: Option<f64>,
    /// Eq. 5 over the AMR's observed positions, m.
    pub distance_m: Option<f64>,
    /// The same in image pixels (the paper's "units", Tables 8 and 15).
    pub distance_px: Option<f64>,
    /// Distance from the AMR to the planned polyline, mean and max over ticks, m.
    pub mean_deviation_m: Option<f64>,
    pub max_deviation_m: Option<f64>,
    /// Smallest gap between the AMR's disc and a dynamic obstacle's, m (None without
    /// obstacles; negative = overlap).
    pub min_clearance_m: Option<f64>,
    /// Collisions involving the AMR (a collision ends the execution: 0 or 1).
    pub collisions: Vec<Collision>,
    /// Control ticks run.
    pub ticks: u64,
    /// Ticks in which a predicted obstacle decided the controller's command (avoid or
    /// stop).
    pub avoid_ticks: u64,
    /// The planner's online decisions, by mode.
    pub decisions: ModeCounts,
    /// Wall-clock seconds the planner's online decisions took in all (the monotonic
    /// clock; it replaces `decision_time_s`, their CPU seconds, which cost a system call
    /// twice a decision).
    pub decision_wall_time_s: Option<f64>,
    /// Recovery's waits, replans and back-offs.
    #[serde(default)]
    pub recovery: RecoveryCounts,
    /// Wall-clock seconds the execution took (simulated / wall = speed-up).
    pub wall_time_s: Option<f64>,
    /// Camera tracking over this execution (`[tracking] source = "camera"`); `None`
    /// (null) when the poses came from elsewhere.
    #[serde(default)]
    pub tracking: Option<crate::robot::TrackingStats>,
    /// The AMR's observed positions (x, y in m), thinned to one point per
    /// [`TRAJECTORY_STEP_RADII`] AMR radii travelled, the last one always kept: the red line
    /// of the paper's Tables 5 and 12. Written to `paths.csv`, not to `results.json`.
    #[serde(skip)]
    pub trajectory_m: Vec<[f64; 2]>,
}

/// The travelled trajectory keeps a point each time the AMR moved this many of its radii
/// from the last kept point (1 cm for the Tiny:bit's 5 cm): finer than any plot shows,
/// coarse enough that a 2-minute run stays a few thousand points.
pub const TRAJECTORY_STEP_RADII: f64 = 0.2;

impl ExecutionOutcome {
    /// An execution that did not drive: nothing measured.
    pub fn not_run(failure: FailureReason) -> Self {
        ExecutionOutcome {
            success: false,
            failure: Some(failure),
            time_taken_s: None,
            distance_m: None,
            distance_px: None,
            mean_deviation_m: None,
            max_deviation_m: None,
            min_clearance_m: None,
            collisions: Vec::new(),
            ticks: 0,
            avoid_ticks: 0,
            decisions: ModeCounts::default(),
            decision_wall_time_s: None,
            recovery: RecoveryCounts::default(),
            wall_time_s: None,
            tracking: None,
            trajectory_m: Vec::new(),
        }
    }

    /// Whether the robots drove at all (at least one control tick).
    pub fn drove(&self) -> bool {
        self.ticks > 0
    }

    /// Whether the robot link, not the planner or controller, ended this execution.
    pub fn link_failed(&self) -> bool {
        self.failure
            .as_ref()
            .is_some_and(FailureReason::is_link_failure)
    }
}

/// One control tick, for `--trace FILE` and the console.
#[derive(Debug, Clone, PartialEq)]
pub struct TickRecord {
    pub tick: u64,
    /// Backend clock since the start, s.
    pub time_s: f64,
    /// Observed poses, robot 0 first.
    pub poses: Vec<Pose>,
    /// Commands sent this tick, robot 0 first.
    pub commands: Vec<MotorCommand>,
    /// Sensor error per robot (Eq. 9 for the AMR, Eq. 14 for obstacles); None = nothing
    /// detected (or an obstacle turning around).
    pub errors: Vec<Option<f64>>,
    /// What the AMR's controller did.
    pub mode: ControlMode,
    /// The planner's mode at its last online decision.
    pub plan_mode: Mode,
    /// Recovery's state.
    pub recovery: RecoveryState,
    /// Recovery's transitions since the previous tick, each with its reason.
    pub recovery_events: Vec<Transition>,
    /// The AMR's cell and the cell the planner chose from it.
    pub cell: Cell,
    pub next_cell: Cell,
    /// The cells the planner's last decision distorted (DOQL).
    pub distorted: Vec<Cell>,
    /// The AMR's distance to the planned path, m.
    pub deviation_m: f64,
}
