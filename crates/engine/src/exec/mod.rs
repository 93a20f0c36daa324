//! The execution level (seed sec. 4, "real-world environment"): a planned run driven by
//! differential-drive robots, the AMR following its route with the PID virtual-sensor
//! controller and the collision cone, the dynamic obstacles patrolling their lines, the
//! planner deciding online at every cell ([`run::execute`]). The loop runs on any
//! [`Backend`](crate::robot::Backend): the simulator, or the micro:bit link with a pose
//! source (its telemetry; a camera).
//!
//! Layers below: `control` (controllers), `plan` (the planner's online decision), `robot`
//! and `link` (backends). Above: `experiment` builds the world and the plan of each run.

pub mod backend;
mod backoff;
pub mod cache;
mod collide;
mod gap;
pub mod latency;
mod meter;
mod online;
pub mod outcome;
pub mod params;
mod patrols;
pub mod recovery;
pub mod run;
pub mod trace;
pub mod world;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_latency;

pub use crate::link::camera::{FramesSpec, PoseSourceKind, TrackingSpec};
pub use backend::{MicrobitSpec, Opened, RobotBackend, RobotSpec, RunSetup, SimSpec};
pub use cache::ExecCache;
pub use outcome::{ExecutionOutcome, FailureReason, ModeCounts, TickRecord};
pub use params::ExecutionParams;
pub use recovery::{RecoveryCounts, RecoveryParams, RecoveryState};
pub use run::{Execution, execute};
pub use trace::TraceWriter;
pub use world::{
    ExecWorld, PatrolLine, patrol_pose_at_phase, sim_backend, sim_backend_at, start_pose,
    start_poses,
};
