//! Controllers of the execution level (seed sec. 4.4-4.5): the AMR's local controllers
//! behind one trait ([`LocalController`]), the PID (Eq. 10-12), the virtual sensors over
//! the final image (Eq. 8-9, 13-14), the route line, and the dynamic obstacles' own line
//! followers. They read poses and the tick's [`Prediction`] and write motor commands only,
//! so the simulated world and the micro:bit link share them.
//!
//! A local controller turns the route the planner chose into wheel commands, avoiding the
//! predicted obstacles. The kinds ([`registry`]):
//! - [`cone`]: the seed's sec. 4.5 as written: the PID line follower of sec. 4.4, and for
//!   an obstacle whose collision cone holds the relative velocity (gamma < mu, Eq. 15-16)
//!   the speed and heading change of Eq. 21 that brings gamma back above mu. The default.
//! - [`dwa`]: a dynamic window (Fox, Burgard & Thrun 1997; Nav2's DWB): sampled wheel
//!   speeds rolled out with the kinematics, arcs that leave the free cells or meet a
//!   predicted obstacle rejected, the rest scored by a few named weights; the cone's Eq. 21
//!   answers are among the samples.
//!
//! A controller does not plan and does not recover: when nothing it can command is safe it
//! stops and says which obstacle blocks it ([`ControlOutput::blocked`]); the executor's
//! recovery decides what then.

pub mod clearance;
pub mod collision_cone;
pub mod cone;
pub mod dwa;
pub mod follow;
pub mod line_image;
pub mod monitor;
pub mod patrol;
pub mod pid;
pub mod registry;
pub mod route;
pub mod sensors;

use crate::grid::Grid;
use crate::predict::Prediction;
use crate::robot::Pose;
use crate::robot::kinematics::DriveParams;
use follow::FollowParams;
use nalgebra::Vector2;
use route::Route;

/// What the AMR's controller did in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlMode {
    /// Following the route; no obstacle changed the command.
    Follow,
    /// A predicted obstacle changed the command (the cone's Eq. 21 speed or heading
    /// change; the dynamic window's choice).
    Avoid,
    /// Nothing safe to command: stopped ([`ControlOutput::blocked`] says for whom).
    Stop,
    /// Told to stand (the planner waits, or recovery holds it).
    Hold,
    /// Recovery drives the wheels (a back-off), not the controller.
    Recover,
}

impl ControlMode {
    /// A predicted obstacle decided this tick.
    pub fn is_avoiding(self) -> bool {
        matches!(self, ControlMode::Avoid | ControlMode::Stop)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            ControlMode::Follow => "follow",
            ControlMode::Avoid => "avoid",
            ControlMode::Stop => "stop",
            ControlMode::Hold => "hold",
            ControlMode::Recover => "recover",
        }
    }
}

/// What a controller is built with, for one execution.
#[derive(Debug, Clone)]
pub struct ControllerSetup {
    /// The line follower (`[execution.follow]`).
    pub follow: FollowParams,
    /// The AMR's drive train (`[robot.drive]`).
    pub drive: DriveParams,
    /// The AMR's disc, m.
    pub amr_radius_m: f64,
    /// Kept between the AMR's disc and an obstacle's, m (`[execution] safety_margin_m`).
    pub safety_margin_m: f64,
    /// The control period, s.
    pub period_s: f64,
}

impl ControllerSetup {
    /// How near an obstacle's disc the AMR's centre may come, m.
    pub fn reach_m(&self) -> f64 {
        self.amr_radius_m + self.safety_margin_m
    }
}

/// What the AMR's controller knows in one tick.
pub struct ControlInput<'a> {
    /// The AMR where its command takes effect (the observed pose, carried over a slow
    /// link's round trip).
    pub pose: Pose,
    /// Its velocity from the tracked poses, m/s.
    pub velocity: Vector2<f64>,
    /// The route to follow; its progress is updated for this pose.
    pub route: &'a Route,
    /// The obstacles over the horizon.
    pub prediction: &'a Prediction,
    /// The static cells (C-space) and their size.
    pub grid: &'a Grid,
    pub cell_size_m: f64,
    /// The fastest the AMR may drive now (its cruise speed, or less on a slow link), m/s.
    pub speed_mps: f64,
    /// Stand still this tick (the planner's wait, recovery's hold).
    pub hold: bool,
}

/// A controller's wheel commands for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    pub left: i16,
    pub right: i16,
    pub mode: ControlMode,
    /// Eq. 9's error as the ring measured it (`None`: no sensor detects, or not read).
    pub measured: Option<f64>,
    /// The obstacle the command answered (avoided, or stopped for).
    pub obstacle: Option<usize>,
}

impl ControlOutput {
    /// Stopped for an obstacle: nothing safe to command.
    pub fn blocked(&self) -> Option<usize> {
        (self.mode == ControlMode::Stop)
            .then_some(self.obstacle)
            .flatten()
    }

    fn stand(mode: ControlMode, measured: Option<f64>, obstacle: Option<usize>) -> Self {
        ControlOutput {
            left: 0,
            right: 0,
            mode,
            measured,
            obstacle,
        }
    }
}

/// A local controller: one tick's wheel commands toward the route, avoiding the
/// predicted obstacles. Deterministic given its inputs and its own state.
pub trait LocalController: Send {
    fn command(&mut self, input: &ControlInput<'_>) -> ControlOutput;
}

/// Wheel commands that drive forward at `v` m/s turning at `omega` rad/s (positive =
/// right, clockwise on the screen), in the drive's own units.
pub fn wheel_commands(drive: &DriveParams, v: f64, omega: f64) -> (i16, i16) {
    let half = 0.5 * omega * drive.wheel_base_m;
    let cmd = |s: f64| (s.signum() * drive.command_for_speed(s.abs())).round() as i16;
    (cmd(v + half), cmd(v - half))
}

/// Whether the straight run of `length_m` from `pose` along `heading` keeps its centre on
/// free cells (C-space: the grid's obstacles are already enlarged by the robot's size).
pub fn heading_free(
    grid: &Grid,
    cell_size_m: f64,
    pose: Pose,
    heading: f64,
    length_m: f64,
) -> bool {
    let steps = (length_m / (0.25 * cell_size_m)).ceil().max(1.0) as u32;
    (1..=steps).all(|i| {
        let d = length_m * f64::from(i) / f64::from(steps);
        let (x, y) = (pose.x_m + d * heading.cos(), pose.y_m + d * heading.sin());
        let c = crate::grid::Cell::containing(x, y, cell_size_m);
        grid.is_free(c)
    })
}

/// A controller kind's parameters, as its `[execution.controller]` table holds them
/// (serde, unknown keys refused, every field defaulted), and how to build one.
pub trait ControllerParams:
    serde::de::DeserializeOwned
    + serde::Serialize
    + Clone
    + std::fmt::Debug
    + PartialEq
    + Send
    + Sync
    + 'static
{
    /// A fresh controller for one execution.
    fn build(&self, setup: &ControllerSetup) -> Box<dyn LocalController>;

    /// The valid range of each numeric key (see [`crate::ranges`]); none by default.
    fn ranges() -> &'static crate::ranges::RangeTable {
        &crate::ranges::RangeTable::EMPTY
    }
}
