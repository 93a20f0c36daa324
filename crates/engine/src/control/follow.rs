//! The AMR's path follower (seed sec. 4.4): the 24-sensor ring (Eq. 8-9) feeds the PID of
//! Eq. 10-12 with the gains of Table 3 (Kp 20, Ki 0, Kd 3, motor initial 100).
//!
//! A positive error means the path is to the robot's right (higher sensor numbers); the
//! PID value is then positive, the left motor runs faster (Eq. 12) and the robot turns
//! right, which is clockwise in the y-down world frame: the loop closes with this sign.
//!
//! CHOICES (listed in docs/algorithms.md):
//! - No sensor detects (the robot has left the line by more than the ring radius): the
//!   last error is kept, so the robot keeps turning toward where it last saw the line (a
//!   search turn); before any detection the error is 0.
//! - End of path: the image line is extended past the target by `end_extension_px`
//!   (default: the ring radius), so that the ring keeps seeing a line ahead while the robot
//!   enters the target area instead of turning toward the line behind it.
//! - Target area: reached when the robot's centre is within `target_radius_m` of the goal
//!   cell's centre; the executor then stops the motors.

use super::pid::{Pid, PidGains, motor_commands};
use super::sensors::{PATH, Raster, read_ring, ring_error};
use crate::robot::Pose;

/// The follower's output for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowStep {
    /// Eq. 9 error measured now, or `None` when no sensor detects.
    pub measured: Option<f64>,
    /// The error fed to the PID (the measured one, else the last one).
    pub error: f64,
    pub left: i16,
    pub right: i16,
}

/// The AMR controller state.
#[derive(Debug, Clone)]
pub struct Follower {
    pid: Pid,
    ring_radius_px: f64,
    last_error: f64,
}

impl Follower {
    pub fn new(gains: PidGains, ring_radius_px: f64) -> Self {
        Follower {
            pid: Pid::new(gains),
            ring_radius_px,
            last_error: 0.0,
        }
    }

    pub fn gains(&self) -> PidGains {
        self.pid.gains
    }

    /// Read the ring (Eq. 8-9).
    pub fn sense(&self, raster: &Raster, pose: Pose) -> Option<f64> {
        ring_error(&read_ring(raster, pose, self.ring_radius_px, PATH))
    }

    /// The error to steer by: the measured one (Eq. 9), else the last one. Returns
    /// (measured, used).
    pub fn error(&mut self, raster: &Raster, pose: Pose) -> (Option<f64>, f64) {
        let measured = self.sense(raster, pose);
        let error = measured.unwrap_or(self.last_error);
        self.last_error = error;
        (measured, error)
    }

    /// Eq. 10-12 for `error` at base command `motor_initial`, the PID value scaled by
    /// `scale` (CHOICE: the avoider's slow-down scales the steering with the base speed,
    /// so the path curvature stays the same and a stopped robot does not spin).
    pub fn steer_scaled(&mut self, error: f64, motor_initial: f64, scale: f64) -> (i16, i16) {
        motor_commands(motor_initial, scale * self.pid.update(error))
    }

    /// Steer by an error in sensor units (also the avoider's heading change), Eq. 10-12.
    pub fn steer(&mut self, error: f64, motor_initial: f64) -> (i16, i16) {
        self.steer_scaled(error, motor_initial, 1.0)
    }

    /// One control tick at the Table 3 base speed: Eq. 8-12.
    pub fn step(&mut self, raster: &Raster, pose: Pose) -> FollowStep {
        let (measured, error) = self.error(raster, pose);
        let (left, right) = self.steer(error, self.pid.gains.motor_initial);
        FollowStep {
            measured,
            error,
            left,
            right,
        }
    }

    /// Replace the error kept for a lost line (the executor's rejoin aims it).
    pub fn set_last_error(&mut self, error: f64) {
        self.last_error = error;
    }

    /// A mode switch: restart the PID memory at `error` so D does not kick.
    pub fn reset_to(&mut self, error: f64) {
        self.pid.reset_to(error);
    }
}

/// Whether the robot is in the target area.
pub fn target_reached(pose: Pose, goal_x_m: f64, goal_y_m: f64, radius_m: f64) -> bool {
    (pose.x_m - goal_x_m).hypot(pose.y_m - goal_y_m) <= radius_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Cell;

    fn raster(path: &[Cell]) -> Raster {
        Raster::for_path(20, 20, 10.0, 0.05, path, 4.0, 10.0)
    }

    #[test]
    fn straight_path_gives_error_0_and_equal_motors() {
        let path: Vec<Cell> = (2..15).map(|x| Cell::new(x, 5)).collect();
        let mut f = Follower::new(PidGains::AMR, 10.0);
        let s = f.step(
            &raster(&path),
            Pose {
                x_m: 0.325,
                y_m: 0.275,
                heading_rad: 0.0,
            },
        );
        assert_eq!(s.measured, Some(0.0));
        assert_eq!((s.left, s.right), (100, 100));
    }

    #[test]
    fn path_to_the_right_turns_right() {
        // The robot at (5, 5) facing east; the path goes from it south-east, then south:
        // to the robot's right in the y-down frame.
        let path = [
            Cell::new(5, 5),
            Cell::new(6, 6),
            Cell::new(6, 7),
            Cell::new(6, 8),
            Cell::new(6, 9),
        ];
        let mut f = Follower::new(PidGains::AMR, 10.0);
        let s = f.step(
            &raster(&path),
            Pose {
                x_m: 0.275,
                y_m: 0.275,
                heading_rad: 0.0,
            },
        );
        // The SE diagonal crosses the ring at +45 degrees: sensor 15, error 3.
        assert_eq!(s.measured, Some(3.0));
        // PID = 20 * 3 + 3 * (3 - 0) = 69: left 169, right 31.
        assert_eq!((s.left, s.right), (169, 31));
        assert!(s.left > s.right, "left motor faster turns right");
    }

    #[test]
    fn lost_line_keeps_the_last_error() {
        let path: Vec<Cell> = (2..15).map(|x| Cell::new(x, 5)).collect();
        let r = raster(&path);
        let mut f = Follower::new(PidGains::AMR, 10.0);
        let on = f.step(
            &r,
            Pose {
                x_m: 0.325,
                y_m: 0.275 + 0.03,
                heading_rad: 0.0,
            },
        );
        assert!(on.measured.unwrap() < 0.0);
        let off = f.step(
            &r,
            Pose {
                x_m: 0.325,
                y_m: 0.8,
                heading_rad: 0.0,
            },
        );
        assert_eq!(off.measured, None);
        assert_eq!(off.error, on.error);
    }

    #[test]
    fn target_area() {
        let p = Pose {
            x_m: 1.0,
            y_m: 1.0,
            heading_rad: 0.0,
        };
        assert!(target_reached(p, 1.02, 1.04, 0.05));
        assert!(!target_reached(p, 1.04, 1.04, 0.05));
    }
}
