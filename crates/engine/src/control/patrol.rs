//! A dynamic obstacle's line follower (seed sec. 4.4): 6 sensors across its front
//! (Eq. 13-14) feed the PID of Eq. 10-12 with the gains of Table 4 (Kp 20, Ki 0, Kd 3,
//! motor initial 70). When a sensor meets an end marker (the green lines across both ends
//! of its red path) it turns around.
//!
//! CHOICES (docs/algorithms.md):
//! - Turnaround: spin on the spot clockwise (left = +motor initial, right = -motor
//!   initial) until the heading is within `TURN_TOLERANCE_RAD` of the reversed heading at
//!   the moment the marker was seen, then follow the line again; markers are ignored until
//!   no sensor sees one (so the robot does not turn twice on the same marker).
//! - No sensor on the line: the last error is kept (as the AMR does).

use super::pid::{Pid, PidGains, motor_commands};
use super::sensors::{LINE_SENSORS, MARKER, PATH, Raster, line_error, read_line};
use crate::robot::Pose;
use crate::robot::kinematics::wrap_angle;
use std::f64::consts::PI;

/// Heading tolerance that ends a turnaround, rad (0.3, about 17 degrees; the line
/// follower removes the rest).
pub const TURN_TOLERANCE_RAD: f64 = 0.3;

/// What a patrolling obstacle is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PatrolMode {
    Follow,
    /// Spinning toward this heading.
    TurnAround {
        target_heading_rad: f64,
    },
}

/// One tick of the patroller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatrolStep {
    /// Eq. 14 error measured now (None: nothing under the sensors, or turning).
    pub measured: Option<f64>,
    pub left: i16,
    pub right: i16,
    pub mode: PatrolMode,
    /// The number of turnarounds so far.
    pub turns: u32,
}

/// Sensor geometry of the obstacle's row (image pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineGeometry {
    pub front_px: f64,
    pub spacing_px: f64,
}

#[derive(Debug, Clone)]
pub struct Patroller {
    pid: Pid,
    geometry: LineGeometry,
    mode: PatrolMode,
    last_error: f64,
    marker_armed: bool,
    turns: u32,
}

impl Patroller {
    pub fn new(gains: PidGains, geometry: LineGeometry) -> Self {
        Patroller {
            pid: Pid::new(gains),
            geometry,
            mode: PatrolMode::Follow,
            last_error: 0.0,
            marker_armed: true,
            turns: 0,
        }
    }

    pub fn mode(&self) -> PatrolMode {
        self.mode
    }

    pub fn turns(&self) -> u32 {
        self.turns
    }

    pub fn step(&mut self, raster: &Raster, pose: Pose) -> PatrolStep {
        let g = self.geometry;
        let markers = read_line(raster, pose, g.front_px, g.spacing_px, MARKER);
        let on_marker = markers.iter().any(|&m| m);
        if !on_marker {
            self.marker_armed = true;
        }
        if self.mode == PatrolMode::Follow && on_marker && self.marker_armed {
            self.marker_armed = false;
            self.turns += 1;
            self.mode = PatrolMode::TurnAround {
                target_heading_rad: wrap_angle(pose.heading_rad + PI),
            };
        }
        let base = self.pid.gains.motor_initial;
        if let PatrolMode::TurnAround { target_heading_rad } = self.mode {
            if wrap_angle(target_heading_rad - pose.heading_rad).abs() > TURN_TOLERANCE_RAD {
                let (l, r) = motor_commands(0.0, base);
                return PatrolStep {
                    measured: None,
                    left: l,
                    right: r,
                    mode: self.mode,
                    turns: self.turns,
                };
            }
            self.mode = PatrolMode::Follow;
            self.pid.reset_to(0.0);
            self.last_error = 0.0;
        }
        let det: [bool; LINE_SENSORS] = read_line(raster, pose, g.front_px, g.spacing_px, PATH);
        let measured = line_error(&det);
        let error = measured.unwrap_or(self.last_error);
        self.last_error = error;
        let (left, right) = motor_commands(base, self.pid.update(error));
        PatrolStep {
            measured,
            left,
            right,
            mode: self.mode,
            turns: self.turns,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Cell, Grid};
    use crate::robot::sim::{SimBackend, SimParams, SimRobot};
    use crate::robot::{Backend, MotorCommand};

    #[test]
    fn turns_around_at_both_line_ends() {
        // A 10-cell line along row 3 of a 16x8 grid, 0.05 m cells.
        let line: Vec<Cell> = (3..13).map(|x| Cell::new(x, 3)).collect();
        let raster = Raster::for_patrol(16, 8, 10.0, 0.05, &line, 4.0, 10.0, 10.0);
        let start = Pose {
            x_m: 0.175,
            y_m: 0.175,
            heading_rad: 0.0,
        };
        let mut sim = SimBackend::new(
            Grid::new(16, 8),
            0.05,
            SimParams::default(),
            vec![SimRobot::new(start, 0.04)],
            1,
        );
        let geometry = LineGeometry {
            front_px: 8.0,
            spacing_px: 2.0,
        };
        let mut p = Patroller::new(PidGains::OBSTACLE, geometry);
        let (mut min_x, mut max_x) = (f64::MAX, f64::MIN);
        let mut turn_at = Vec::new();
        for _ in 0..200 {
            let pose = sim.observe().unwrap().poses[0];
            min_x = min_x.min(pose.x_m);
            max_x = max_x.max(pose.x_m);
            let s = p.step(&raster, pose);
            if turn_at.len() < s.turns as usize {
                turn_at.push(pose.x_m);
            }
            sim.command(&[MotorCommand {
                robot: 0,
                left: s.left,
                right: s.right,
            }])
            .unwrap();
            sim.advance(0.05).unwrap();
            assert!(
                (pose.y_m - 0.175).abs() < 0.02,
                "stays on its line: {pose:?}"
            );
        }
        // 10 s at ~0.28 m/s over a 0.45 m line: several turns, alternating ends.
        assert!(p.turns() >= 4, "{}", p.turns());
        // The row of sensors is 8 px = 0.04 m ahead: the first turn starts when the centre
        // is within about 0.04 m (plus a tick of travel) of the far end at x = 0.625 m.
        assert!((turn_at[0] - (0.625 - 0.04)).abs() < 0.02, "{turn_at:?}");
        assert!((turn_at[1] - (0.175 + 0.04)).abs() < 0.03, "{turn_at:?}");
        assert!(max_x < 0.64 && min_x > 0.15, "{min_x} {max_x}");
    }
}
