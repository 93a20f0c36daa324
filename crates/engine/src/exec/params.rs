//! The `[execution]` table: every parameter of the execution level, with its default and
//! its range check.

use crate::control::amr::AmrParams;
use crate::control::avoid::AvoidParams;
use crate::control::pid::PidGains;
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::kinematics::DriveParams;
use crate::robot::kinematics::DriveParams as Drive;
use crate::robot::sim::SimParams;
use std::f64::consts::PI;

/// The `[execution]` table of an experiment file. Every field has a default; units are in
/// the names or the docs. SEED = seed paper value, CHOICE = ours (docs/algorithms.md).
///
/// ```toml
/// [execution]
/// control_rate_hz = 20.0
/// time_limit_s = 120.0
/// amr_motor_initial = 100.0
/// [execution.avoid]
/// max_turn_rad = 0.785
/// ```
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExecutionParams {
    /// Control ticks per second, Hz (CHOICE 20).
    pub control_rate_hz: f64,
    /// A run that has not reached the target after this long fails, s (CHOICE 120).
    pub time_limit_s: f64,
    /// Image pixels per grid cell of the "final image" (CHOICE 10).
    pub px_per_cell: f64,
    /// Width of the drawn path lines, px (CHOICE 4).
    pub line_width_px: f64,
    /// Radius of the AMR's 24-sensor ring, px (CHOICE 10, one cell).
    pub ring_radius_px: f64,
    /// The AMR's line continues this far past the target, px; negative = the ring radius
    /// (CHOICE -1, so the ring radius).
    pub end_extension_px: f64,
    /// When no ring sensor sees the line (the AMR is off the path by more than the ring
    /// radius, e.g. after avoiding), it heads for the planned path's point this far ahead
    /// of its nearest point, m; 0 = keep the last error, a search turn (CHOICE 0.1).
    pub rejoin_lookahead_m: f64,
    /// With the rejoin on, the ring's direction (Eq. 9) is also replaced by the rejoin's
    /// when they differ by more than this, rad: the ring alone would follow a path that
    /// doubles back (a dodge walked on the grid) back toward the start (CHOICE 1.571, 90
    /// degrees).
    pub ring_override_rad: f64,
    /// The command guard: a wheel command whose arc would carry the AMR's centre into a
    /// blocked cell or off the map, or within rho of a patrol where standing would not,
    /// within this becomes a turn on the spot, s (CHOICE 0.1, two control periods at
    /// 20 Hz; 0 = off). See docs/algorithms.md.
    pub guard_s: f64,
    /// The command guard judges patrols as well as static cells (CHOICE true).
    pub guard_patrols: bool,
    /// ... and, when standing would be within rho of a patrol too, refuses a command that
    /// comes closer to it than standing would (CHOICE true).
    pub guard_closer: bool,
    /// Target area radius around the goal cell's centre, m (CHOICE 0.05).
    pub target_radius_m: f64,
    /// Disc radius of the AMR for robot-robot contacts and the cone, m (CHOICE 0.05).
    pub amr_radius_m: f64,
    /// Disc radius of a dynamic obstacle, m (CHOICE 0.05).
    pub obstacle_radius_m: f64,
    /// AMR PID (SEED Table 3: 20, 0, 3, motor initial 100).
    pub amr_kp: f64,
    pub amr_ki: f64,
    pub amr_kd: f64,
    pub amr_motor_initial: f64,
    /// Dynamic obstacle PID (SEED Table 4: 20, 0, 3, motor initial 70; a patrol line's
    /// own `speed_mps` overrides the motor initial).
    pub obstacle_kp: f64,
    pub obstacle_ki: f64,
    pub obstacle_kd: f64,
    pub obstacle_motor_initial: f64,
    /// The obstacle's sensor row: distance ahead of its centre, px (CHOICE 8).
    pub obstacle_sensor_front_px: f64,
    /// Spacing of the obstacle's 6 sensors, px (CHOICE 2).
    pub obstacle_sensor_spacing_px: f64,
    /// Half length of the end markers across a patrol line, px (CHOICE 10).
    pub marker_half_px: f64,
    /// Depth of the end markers beyond a patrol line's end, px (CHOICE 10: a patrol moving
    /// up to one cell a tick cannot jump over it).
    pub marker_depth_px: f64,
    /// Simulator: longest integration sub-step, s (CHOICE 0.005).
    pub substep_s: f64,
    /// Simulator: relative wheel-speed noise, standard deviation (CHOICE 0).
    pub wheel_noise_rel: f64,
    /// Simulator: observed position noise per axis, m (CHOICE 0).
    pub pose_noise_m: f64,
    /// Simulator: observed heading noise, rad (CHOICE 0).
    pub heading_noise_rad: f64,
    /// Simulator: disc radius checked against static cells, m (CHOICE 0: C-space grid).
    pub static_radius_m: f64,
    /// Simulator: real-time pacing factor for the console, 0 = off (CHOICE 0).
    pub pacing: f64,
    /// Drop the zigzags of the route before driving it: a cell whose predecessor and
    /// successor are 8-neighbours (a diagonal step only where both cells beside it are
    /// free, as A* moves) is a detour the line follower overshoots, near a block's corner
    /// into the block (CHOICE true). Start and goal are kept.
    pub smooth_zigzags: bool,
    /// The planner sees each patrol as the cells its disc, enlarged by the AMR's and the
    /// cone's safety margin, covers (C-space, as seed sec. 4.2 enlarges the static
    /// obstacles), not as its centre cell alone (CHOICE false, see docs/algorithms.md).
    pub footprint: bool,
    /// The safety layer judges every route the planner's online decision proposes: a
    /// route predicted to meet a patrol within this, and sooner than the route driven, is
    /// refused, s (CHOICE 1; 0 = never refused).
    pub veto_s: f64,
    /// The bounded wait (CHOICE): once the AMR has stood still for a patrol this long, s,
    /// it takes another way around that patrol's corridor; with no other way, it stops
    /// yielding to that patrol and crosses when the collision cone lets it (default 10;
    /// 0 = wait for ever).
    pub max_wait_s: f64,
    /// The bounded wait also counts the time the AMR has not got nearer the goal (by the
    /// shortest grid length), moving or not: a robot dodging back and forth in front of a
    /// patrol it cannot pass waits as surely as one standing still (CHOICE true; false =
    /// standing still only).
    pub wait_without_progress: bool,
    /// Real-time links (`exec::latency`, docs/protocol.md "Latency"): the controllers see
    /// each robot where its commanded wheel speeds take it over the link's measured
    /// round-trip time (CHOICE true). No effect without latency (simulator, lockstep).
    pub predict_latency: bool,
    /// The most the AMR drives between a pose and the command that answers it (one
    /// round-trip time and one control period), cells: a slow link lowers its speed to
    /// keep to it (CHOICE 0.5, the clearance of a route past a block's side; 0 = never
    /// slowed, no limit).
    pub blind_cells: f64,
    /// The slowest the AMR drives for a slow link, as a fraction of its cruise speed; a
    /// link that would need slower aborts the run as "link too slow" (CHOICE 0.25: the
    /// limit is then 177 ms at the default speed and control rate).
    pub min_speed_fraction: f64,
    /// Drive train (Tiny:bit).
    pub drive: DriveParams,
    /// Collision cone.
    pub avoid: AvoidParams,
}

impl Default for ExecutionParams {
    fn default() -> Self {
        let sim = SimParams::default();
        ExecutionParams {
            control_rate_hz: 20.0,
            time_limit_s: 120.0,
            px_per_cell: 10.0,
            line_width_px: 4.0,
            ring_radius_px: 10.0,
            end_extension_px: -1.0,
            rejoin_lookahead_m: 0.1,
            ring_override_rad: std::f64::consts::FRAC_PI_2,
            guard_s: 0.1,
            guard_patrols: true,
            guard_closer: true,
            target_radius_m: 0.05,
            amr_radius_m: 0.05,
            obstacle_radius_m: 0.05,
            amr_kp: PidGains::AMR.kp,
            amr_ki: PidGains::AMR.ki,
            amr_kd: PidGains::AMR.kd,
            amr_motor_initial: PidGains::AMR.motor_initial,
            obstacle_kp: PidGains::OBSTACLE.kp,
            obstacle_ki: PidGains::OBSTACLE.ki,
            obstacle_kd: PidGains::OBSTACLE.kd,
            obstacle_motor_initial: PidGains::OBSTACLE.motor_initial,
            obstacle_sensor_front_px: 8.0,
            obstacle_sensor_spacing_px: 2.0,
            marker_half_px: 10.0,
            marker_depth_px: 10.0,
            substep_s: sim.substep_s,
            wheel_noise_rel: sim.wheel_noise_rel,
            pose_noise_m: sim.pose_noise_m,
            heading_noise_rad: sim.heading_noise_rad,
            static_radius_m: sim.static_radius_m,
            pacing: sim.pacing,
            smooth_zigzags: true,
            max_wait_s: 10.0,
            wait_without_progress: true,
            footprint: true,
            veto_s: 1.0,
            predict_latency: true,
            blind_cells: 0.5,
            min_speed_fraction: 0.25,
            drive: DriveParams::default(),
            avoid: AvoidParams::default(),
        }
    }
}

impl ExecutionParams {
    /// The valid range of every key of `[execution]` (checked by the experiment loader at
    /// the key, listed in docs/ranges.md). Wide enough for any sensible setup; they keep
    /// the tick and image sizes finite, not tuned to an experiment.
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::real("control_rate_hz", 0.1, 1000.0, "Hz"),
            KeyRange::above("time_limit_s", 0.0, 3600.0, "s"),
            KeyRange::real("px_per_cell", 1.0, 100.0, "image px per cell"),
            KeyRange::above("line_width_px", 0.0, 1000.0, "px"),
            KeyRange::above("ring_radius_px", 0.0, 1000.0, "px"),
            KeyRange::real(
                "end_extension_px",
                -1000.0,
                1000.0,
                "px; negative = the ring radius",
            ),
            KeyRange::real("rejoin_lookahead_m", 0.0, 100.0, "m; 0 = off"),
            KeyRange::real("ring_override_rad", 0.0, PI, "rad"),
            KeyRange::real("guard_s", 0.0, 10.0, "s; 0 = off"),
            KeyRange::above("target_radius_m", 0.0, 100.0, "m"),
            KeyRange::real("amr_radius_m", 0.0, 10.0, "m"),
            KeyRange::real("obstacle_radius_m", 0.0, 10.0, "m"),
            KeyRange::real("amr_kp", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("amr_ki", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("amr_kd", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("amr_motor_initial", 0.0, 255.0, "motor units"),
            KeyRange::real("obstacle_kp", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("obstacle_ki", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("obstacle_kd", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("obstacle_motor_initial", 0.0, 255.0, "motor units"),
            KeyRange::real("obstacle_sensor_front_px", 0.0, 1000.0, "px"),
            KeyRange::above("obstacle_sensor_spacing_px", 0.0, 1000.0, "px"),
            KeyRange::real("marker_half_px", 0.0, 1000.0, "px"),
            KeyRange::real("marker_depth_px", 0.0, 1000.0, "px"),
            KeyRange::real("substep_s", 0.00001, 1.0, "s"),
            KeyRange::real("wheel_noise_rel", 0.0, 1.0, "relative std"),
            KeyRange::real("pose_noise_m", 0.0, 10.0, "m"),
            KeyRange::real("heading_noise_rad", 0.0, PI, "rad"),
            KeyRange::real("static_radius_m", 0.0, 10.0, "m"),
            KeyRange::real("pacing", 0.01, 1000.0, "x real time; 0 = off").or_zero(),
            KeyRange::real("max_wait_s", 0.0, 3600.0, "s; 0 = wait for ever"),
            KeyRange::real("veto_s", 0.0, 3600.0, "s; 0 = never refused"),
            KeyRange::real("blind_cells", 0.0, 100.0, "cells; 0 = never slowed"),
            KeyRange::above("min_speed_fraction", 0.0, 1.0, "of the cruise speed"),
        ],
        tables: &[("drive", &Drive::RANGES), ("avoid", &AvoidParams::RANGES)],
    };

    pub fn amr_gains(&self) -> PidGains {
        PidGains {
            kp: self.amr_kp,
            ki: self.amr_ki,
            kd: self.amr_kd,
            motor_initial: self.amr_motor_initial,
        }
    }

    pub fn obstacle_gains(&self) -> PidGains {
        PidGains {
            kp: self.obstacle_kp,
            ki: self.obstacle_ki,
            kd: self.obstacle_kd,
            motor_initial: self.obstacle_motor_initial,
        }
    }

    /// The AMR controller's share of the table.
    pub fn amr_params(&self) -> AmrParams {
        AmrParams {
            gains: self.amr_gains(),
            ring_radius_px: self.ring_radius_px,
            px_per_cell: self.px_per_cell,
            line_width_px: self.line_width_px,
            end_extension_px: self.end_extension(),
            rejoin_lookahead_m: self.rejoin_lookahead_m,
            ring_override_rad: self.ring_override_rad,
            amr_radius_m: self.amr_radius_m,
            guard_s: self.guard_s,
            guard_patrols: self.guard_patrols,
            guard_closer: self.guard_closer,
            avoid: self.avoid.clone(),
            drive: self.drive.clone(),
        }
    }

    /// Latency handling for a world of `cell_size_m` cells (see `exec::latency`).
    pub fn lag_params(&self, cell_size_m: f64) -> super::latency::LagParams {
        super::latency::LagParams {
            predict: self.predict_latency,
            blind_m: self.blind_cells * cell_size_m,
            min_speed_fraction: self.min_speed_fraction,
            period_s: 1.0 / self.control_rate_hz,
            cruise_mps: self.amr_speed_mps(),
        }
    }

    pub fn sim_params(&self) -> SimParams {
        SimParams {
            substep_s: self.substep_s,
            wheel_noise_rel: self.wheel_noise_rel,
            pose_noise_m: self.pose_noise_m,
            heading_noise_rad: self.heading_noise_rad,
            static_radius_m: self.static_radius_m,
            pacing: self.pacing,
        }
    }

    /// Check ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("control_rate_hz", self.control_rate_hz),
            ("time_limit_s", self.time_limit_s),
            ("px_per_cell", self.px_per_cell),
            ("line_width_px", self.line_width_px),
            ("ring_radius_px", self.ring_radius_px),
            ("target_radius_m", self.target_radius_m),
            ("substep_s", self.substep_s),
            ("drive.max_speed_mps", self.drive.max_speed_mps),
            ("drive.wheel_base_m", self.drive.wheel_base_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("execution.{name} must be > 0, found {v}"));
            }
        }
        let non_negative = [
            ("amr_radius_m", self.amr_radius_m),
            ("obstacle_radius_m", self.obstacle_radius_m),
            ("wheel_noise_rel", self.wheel_noise_rel),
            ("pose_noise_m", self.pose_noise_m),
            ("heading_noise_rad", self.heading_noise_rad),
            ("static_radius_m", self.static_radius_m),
            ("pacing", self.pacing),
            ("rejoin_lookahead_m", self.rejoin_lookahead_m),
            ("max_wait_s", self.max_wait_s),
            ("veto_s", self.veto_s),
            ("blind_cells", self.blind_cells),
            ("ring_override_rad", self.ring_override_rad),
            ("guard_s", self.guard_s),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("execution.{name} must be >= 0, found {v}"));
            }
        }
        if !(self.min_speed_fraction > 0.0 && self.min_speed_fraction <= 1.0) {
            return Err(format!(
                "execution.min_speed_fraction must be in 0 < value <= 1 (of the cruise speed), found {}",
                self.min_speed_fraction
            ));
        }
        if !(0..255).contains(&self.drive.dead_band) {
            return Err(format!(
                "execution.drive.dead_band must be in 0..=254, found {}",
                self.drive.dead_band
            ));
        }
        Ok(())
    }

    /// The AMR's cruise speed: the wheel speed of its motor initial (Table 3's 100), m/s.
    pub fn amr_speed_mps(&self) -> f64 {
        self.drive
            .wheel_speed_mps(self.amr_motor_initial.round() as i16)
    }

    /// The duration of one grid step at execution level, s: the time the AMR needs to
    /// cross one cell at its cruise speed (CHOICE). On the grid the robot moves one cell a
    /// step (seed sec. 3.1, assumption ii), so this keeps every speed ratio of the grid:
    /// the planner's online decisions come once a step, and a patrol of `speed` cells per
    /// step drives at `speed` times the AMR's cruise speed.
    pub fn grid_step_s(&self, cell_size_m: f64) -> f64 {
        cell_size_m / self.amr_speed_mps().max(1e-9)
    }

    /// A patrol's cruise speed for `speed` cells per grid step, m/s (see
    /// [`Self::grid_step_s`]).
    pub fn patrol_speed_mps(&self, speed: f64) -> f64 {
        speed * self.amr_speed_mps()
    }

    pub(crate) fn end_extension(&self) -> f64 {
        if self.end_extension_px < 0.0 {
            self.ring_radius_px
        } else {
            self.end_extension_px
        }
    }
}
