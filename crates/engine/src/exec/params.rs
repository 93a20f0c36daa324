//! The `[execution]` table, one sub-table per role of the execution level (follow,
//! patrol, controller, prediction, recovery, monitor, link), each with its defaults and its ranges.
//! The robots themselves (drive train, simulator noise) are the `[robot]` table's.
//!
//! ```toml
//! [execution]
//! control_rate_hz = 20.0
//! [execution.controller]
//! kind = "cone"          # or "dwa"; the kind's own keys below it
//! max_turn_rad = 0.785
//! [execution.prediction]
//! kind = "observed"      # or "lines": the patrols' known lines (the host's knowledge)
//! ```

use super::recovery::RecoveryParams;
use crate::control::follow::FollowParams;
use crate::control::monitor::MonitorParams;
use crate::control::pid::PidGains;
use crate::control::registry::Registry as Controllers;
use crate::predict::PredictionParams;
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::kinematics::DriveParams;

/// The `[execution]` table of an experiment file. Every key has a default; units are in
/// the names or the docs. SEED = seed paper value, CHOICE = ours (docs/algorithms.md).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExecutionParams {
    /// Control ticks per second, Hz (CHOICE 20).
    pub control_rate_hz: f64,
    /// A run that has not reached the target after this long fails, s (CHOICE 120).
    pub time_limit_s: f64,
    /// Target area radius around the goal cell's centre, m (CHOICE 0.05).
    pub target_radius_m: f64,
    /// Disc radius of the AMR, m (CHOICE 0.05, the Tiny:bit's half width).
    pub amr_radius_m: f64,
    /// Disc radius of a dynamic obstacle, m (CHOICE 0.05).
    pub obstacle_radius_m: f64,
    /// The gap kept between the AMR's disc and an obstacle's, by the controller, the
    /// planner's view of the obstacles and recovery alike, m (CHOICE 0.03: the sum of the
    /// discs enlarged by this is seed sec. 4.5's rho).
    pub safety_margin_m: f64,
    /// The AMR's line follower.
    pub follow: FollowParams,
    /// The dynamic obstacles' line followers.
    pub patrol: PatrolParams,
    /// The AMR's local controller: `kind` and the kind's own keys.
    pub controller: ControllerTable,
    /// How obstacles are predicted.
    pub prediction: PredictionParams,
    /// What the AMR does when it cannot go on.
    pub recovery: RecoveryParams,
    /// The safety layer under the controller: no command into a wall.
    pub monitor: MonitorParams,
    /// Driving over a slow real-time link.
    pub link: LinkParams,
}

impl Default for ExecutionParams {
    fn default() -> Self {
        ExecutionParams {
            control_rate_hz: 20.0,
            time_limit_s: 120.0,
            target_radius_m: 0.05,
            amr_radius_m: 0.05,
            obstacle_radius_m: 0.05,
            safety_margin_m: 0.03,
            follow: FollowParams::default(),
            patrol: PatrolParams::default(),
            controller: ControllerTable::default(),
            prediction: PredictionParams::default(),
            recovery: RecoveryParams::default(),
            monitor: MonitorParams::default(),
            link: LinkParams::default(),
        }
    }
}

/// `[execution.patrol]`: a dynamic obstacle's line follower (seed sec. 4.4, Eq. 13-14,
/// Table 4) and its sensor row.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PatrolParams {
    /// SEED Table 4: Kp 20, Ki 0, Kd 3, motor initial 70 (the speed of a patrol without a
    /// `speed` of its own).
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub motor_initial: f64,
    /// The sensor row's distance ahead of the centre, px (CHOICE 8).
    pub sensor_front_px: f64,
    /// Spacing of the 6 sensors, px (CHOICE 2).
    pub sensor_spacing_px: f64,
    /// Half length of the end markers across the line, px (CHOICE 10).
    pub marker_half_px: f64,
    /// Depth of the end markers beyond the line's end, px (CHOICE 10: a patrol moving up to
    /// one cell a tick cannot jump over it).
    pub marker_depth_px: f64,
}

impl Default for PatrolParams {
    fn default() -> Self {
        PatrolParams {
            kp: PidGains::OBSTACLE.kp,
            ki: PidGains::OBSTACLE.ki,
            kd: PidGains::OBSTACLE.kd,
            motor_initial: PidGains::OBSTACLE.motor_initial,
            sensor_front_px: 8.0,
            sensor_spacing_px: 2.0,
            marker_half_px: 10.0,
            marker_depth_px: 10.0,
        }
    }
}

impl PatrolParams {
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::real("kp", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("ki", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("kd", 0.0, 10_000.0, "PID gain"),
            KeyRange::above("motor_initial", 0.0, 255.0, "motor units"),
            KeyRange::real("sensor_front_px", 0.0, 100.0, "px"),
            KeyRange::above("sensor_spacing_px", 0.0, 100.0, "px"),
            KeyRange::real("marker_half_px", 0.0, 100.0, "px"),
            KeyRange::real("marker_depth_px", 0.0, 100.0, "px"),
        ],
        tables: &[],
    };

    pub fn gains(&self) -> PidGains {
        PidGains {
            kp: self.kp,
            ki: self.ki,
            kd: self.kd,
            motor_initial: self.motor_initial,
        }
    }
}

/// `[execution.controller]`: the local controller's kind and its own keys, read through
/// the controller registry when the experiment loads (`control::registry`).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
pub struct ControllerTable {
    #[serde(default = "default_controller")]
    pub kind: String,
    #[serde(flatten)]
    pub params: toml::Table,
}

fn default_controller() -> String {
    Controllers::DEFAULT.to_string()
}

impl Default for ControllerTable {
    fn default() -> Self {
        ControllerTable {
            kind: default_controller(),
            params: toml::Table::new(),
        }
    }
}

/// `[execution.link]`: a real-time link (`exec::latency`, docs/protocol.md "Latency"); no
/// effect on the simulator or in lockstep.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkParams {
    /// The controllers see each robot where its commanded wheel speeds take it over the
    /// link's measured round-trip time (CHOICE true).
    pub predict_latency: bool,
    /// The most the AMR drives between a pose and the command that answers it (one
    /// round trip and one control period), cells: a slow link lowers its speed to keep to
    /// it (CHOICE 0.5; 0 = never slowed, no limit).
    pub blind_cells: f64,
    /// The slowest the AMR drives for a slow link, as a fraction of its cruise speed; a
    /// link that would need slower aborts the run as "link too slow" (CHOICE 0.25).
    pub min_speed_fraction: f64,
}

impl Default for LinkParams {
    fn default() -> Self {
        LinkParams {
            predict_latency: true,
            blind_cells: 0.5,
            min_speed_fraction: 0.25,
        }
    }
}

impl ExecutionParams {
    /// The valid range of every key (checked by the experiment loader at the key, listed in
    /// docs/ranges.md). `[execution.controller]`'s keys are its kind's
    /// ([`crate::control::registry`]). Wide enough for any sensible setup; they keep the
    /// tick and image sizes finite, not tuned to an experiment.
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::real("control_rate_hz", 0.1, 1000.0, "Hz"),
            KeyRange::above("time_limit_s", 0.0, 3600.0, "s"),
            KeyRange::above("target_radius_m", 0.0, 100.0, "m"),
            KeyRange::real("amr_radius_m", 0.0, 10.0, "m"),
            KeyRange::real("obstacle_radius_m", 0.0, 10.0, "m"),
            KeyRange::real("safety_margin_m", 0.0, 10.0, "m"),
        ],
        tables: &[
            ("follow", &FollowParams::RANGES),
            ("patrol", &PatrolParams::RANGES),
            ("prediction", &PredictionParams::RANGES),
            ("recovery", &RecoveryParams::RANGES),
            ("monitor", &MonitorParams::RANGES),
            ("link", &LinkParams::RANGES),
        ],
    };

    /// The AMR's cruise speed: the wheel speed of its motor initial (Table 3's 100), m/s.
    pub fn amr_speed_mps(&self, drive: &DriveParams) -> f64 {
        drive.wheel_speed_mps(self.follow.motor_initial.round() as i16)
    }

    /// The duration of one grid step at execution level, s: the time the AMR needs to
    /// cross one cell at its cruise speed (CHOICE). On the grid the robot moves one cell a
    /// step (seed sec. 3.1, assumption ii), so this keeps every speed ratio of the grid:
    /// the planner's online decisions come once a step, and a patrol of `speed` cells per
    /// step drives at `speed` times the AMR's cruise speed.
    pub fn grid_step_s(&self, drive: &DriveParams, cell_size_m: f64) -> f64 {
        cell_size_m / self.amr_speed_mps(drive).max(1e-9)
    }

    /// A patrol's cruise speed, m/s: `speed` cells per grid step (see
    /// [`Self::grid_step_s`]), or without one Table 4's motor initial.
    pub fn patrol_speed_mps(&self, drive: &DriveParams, speed: Option<f64>) -> f64 {
        match speed {
            Some(s) => s * self.amr_speed_mps(drive),
            None => drive.wheel_speed_mps(self.patrol.motor_initial.round() as i16),
        }
    }

    /// A patrol without a `speed` of its own, in cells per grid step: Table 4's motor
    /// initial against Table 3's (0.625 with the defaults).
    pub fn default_patrol_cells_per_step(&self, drive: &DriveParams) -> f64 {
        self.patrol_speed_mps(drive, None) / self.amr_speed_mps(drive).max(1e-9)
    }

    /// Latency handling for a world of `cell_size_m` cells (see `exec::latency`).
    pub fn lag_params(&self, drive: &DriveParams, cell_size_m: f64) -> super::latency::LagParams {
        super::latency::LagParams {
            predict: self.link.predict_latency,
            blind_m: self.link.blind_cells * cell_size_m,
            min_speed_fraction: self.link.min_speed_fraction,
            period_s: 1.0 / self.control_rate_hz,
            cruise_mps: self.amr_speed_mps(drive),
        }
    }
}

impl LinkParams {
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::real("blind_cells", 0.0, 100.0, "cells; 0 = never slowed"),
            KeyRange::above("min_speed_fraction", 0.0, 1.0, "of the cruise speed"),
        ],
        tables: &[],
    };
}
