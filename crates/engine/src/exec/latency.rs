//! Driving over a slow link (real time; docs/protocol.md "Latency"). A pose from the link
//! is old when it arrives, and the command computed from it takes effect later still: the
//! backend's [`latency_s`](crate::robot::Backend::latency_s), the measured round-trip
//! time. Over that time the robot went on driving the commands it had, so:
//!
//! - **prediction**: the controllers see each robot where its own commanded wheel speeds
//!   (the kinematics of `robot::kinematics`, exact arcs) have taken it by the time the new
//!   command takes effect, not where the pose says it was;
//! - **slower driving**: between a pose and the command that answers it (one latency and
//!   one control period) the AMR drives blind. It may drive at most `blind_cells` cells
//!   so, which caps its speed at `blind_cells x cell / (latency + period)`. The period is
//!   the one measured on the poses' clock when it is longer than `1 / control_rate_hz`: a
//!   stop-and-wait link stretches every tick by the time a motor frame waits for its ack;
//! - **the limit**: it never drives slower than `min_speed_fraction` of its cruise speed
//!   for that (slower, the steering sinks into the motors' dead band and a run outlasts
//!   any time limit). The latency that would need it is the link's limit,
//!   `blind_cells x cell / (min_speed_fraction x cruise) - period`; a longer one aborts
//!   the run as "link too slow" ([`FailureReason::LinkTooSlow`]).
//!
//! With no latency (the simulator, lockstep) nothing here changes a pose or a speed.
//!
//! [`FailureReason::LinkTooSlow`]: super::outcome::FailureReason::LinkTooSlow

use crate::robot::Pose;
use crate::robot::kinematics::{DriveParams, integrate};
use std::collections::VecDeque;

/// The `[execution]` keys of latency handling, in the units the executor uses.
#[derive(Debug, Clone, PartialEq)]
pub struct LagParams {
    /// Predict poses over the latency.
    pub predict: bool,
    /// The most the AMR drives between a pose and the command answering it, m; 0 = the
    /// speed is never lowered (and there is no limit).
    pub blind_m: f64,
    /// The slowest it drives for a slow link, as a fraction of its cruise speed.
    pub min_speed_fraction: f64,
    /// One control period as configured, s (the shortest the period can be).
    pub period_s: f64,
    /// The AMR's cruise speed, m/s.
    pub cruise_mps: f64,
}

/// A latency beyond what the AMR can drive with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TooSlow {
    pub latency_ms: f64,
    pub limit_ms: f64,
    /// The control period the limit is for, ms.
    pub period_ms: f64,
}

impl LagParams {
    /// The longest latency the AMR can drive with at a control period of `period_s`
    /// (the configured one at least), s; infinite without a blind limit.
    pub fn limit_s(&self, period_s: f64) -> f64 {
        if self.blind_m <= 0.0 {
            return f64::INFINITY;
        }
        let slowest = self.min_speed_fraction * self.cruise_mps;
        if slowest <= 0.0 {
            return f64::INFINITY;
        }
        self.blind_m / slowest - period_s.max(self.period_s)
    }

    /// The fraction of its cruise speed the AMR may drive at with `latency_s` and a
    /// control period of `period_s`: 1 when the link is fast enough, never below
    /// `min_speed_fraction`; a latency beyond [`Self::limit_s`] is [`TooSlow`].
    pub fn speed_factor(&self, latency_s: f64, period_s: f64) -> Result<f64, TooSlow> {
        if latency_s <= 0.0 || self.blind_m <= 0.0 || self.cruise_mps <= 0.0 {
            return Ok(1.0);
        }
        let limit = self.limit_s(period_s);
        if latency_s > limit {
            return Err(TooSlow {
                latency_ms: latency_s * 1e3,
                limit_ms: limit.max(0.0) * 1e3,
                period_ms: period_s.max(self.period_s) * 1e3,
            });
        }
        let allowed_mps = self.blind_m / (latency_s + period_s.max(self.period_s));
        Ok((allowed_mps / self.cruise_mps).clamp(self.min_speed_fraction, 1.0))
    }
}

/// The control period as it happens, on the poses' clock, smoothed (weight 1/8, as the
/// link's round-trip time) so one slow tick does not jerk the speed.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cadence {
    last_s: Option<f64>,
    period_s: Option<f64>,
}

impl Cadence {
    /// A tick whose pose is of time `t_s`; returns the smoothed period so far, s (0
    /// before two ticks).
    pub fn tick(&mut self, t_s: f64) -> f64 {
        if let Some(last) = self.last_s
            && t_s > last
        {
            let d = t_s - last;
            self.period_s = Some(self.period_s.map_or(d, |p| p + (d - p) / 8.0));
        }
        self.last_s = Some(t_s);
        self.period_s.unwrap_or(0.0)
    }
}

/// One robot's commanded wheel speeds since the oldest pose that may still arrive, each
/// from the world time it took effect.
#[derive(Debug, Clone, Default)]
pub struct CommandLog {
    /// (effective from, s of world time; left, right wheel speed, m/s), oldest first.
    log: VecDeque<(f64, f64, f64)>,
}

impl CommandLog {
    /// The command `(left, right)` computed from a pose of time `pose_time_s` with
    /// `latency_s`: it takes effect when that pose is `latency_s` old.
    pub fn commanded(
        &mut self,
        drive: &DriveParams,
        pose_time_s: f64,
        latency_s: f64,
        left: i16,
        right: i16,
    ) {
        let at = pose_time_s + latency_s.max(0.0);
        // A command cannot take effect before the one sent earlier (a latency that fell).
        while self.log.back().is_some_and(|&(t, _, _)| t > at) {
            self.log.pop_back();
        }
        self.log.push_back((
            at,
            drive.wheel_speed_mps(left),
            drive.wheel_speed_mps(right),
        ));
        // Keep the command in force at the pose's time and everything after it: later
        // poses are no older than this one.
        while self.log.len() > 1 && self.log[1].0 <= pose_time_s {
            self.log.pop_front();
        }
    }

    /// `pose`, observed at `pose_time_s`, carried `latency_s` forward on the logged
    /// commands (standing still before the first one).
    pub fn predict(
        &self,
        drive: &DriveParams,
        pose: Pose,
        pose_time_s: f64,
        latency_s: f64,
    ) -> Pose {
        if latency_s <= 0.0 {
            return pose;
        }
        let end = pose_time_s + latency_s;
        let mut p = pose;
        let mut t = pose_time_s;
        let mut wheels = (0.0, 0.0);
        for &(at, l, r) in &self.log {
            if at >= end {
                break;
            }
            if at > t {
                p = arc(drive, p, wheels, at - t);
                t = at;
            }
            wheels = (l, r);
        }
        arc(drive, p, wheels, end - t)
    }
}

fn arc(drive: &DriveParams, p: Pose, (l, r): (f64, f64), dt_s: f64) -> Pose {
    if dt_s <= 0.0 || (l == 0.0 && r == 0.0) {
        return p;
    }
    let (v, omega) = drive.body_velocity(l, r);
    integrate(p, v, omega, dt_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(blind_m: f64) -> LagParams {
        LagParams {
            predict: true,
            blind_m,
            min_speed_fraction: 0.25,
            period_s: 0.05,
            cruise_mps: 0.44,
        }
    }

    #[test]
    fn no_latency_changes_nothing() {
        let p = params(0.025);
        assert_eq!(p.speed_factor(0.0, 0.05), Ok(1.0));
        let drive = DriveParams::default();
        let mut log = CommandLog::default();
        log.commanded(&drive, 1.0, 0.0, 100, 100);
        let pose = Pose {
            x_m: 0.3,
            y_m: 0.2,
            heading_rad: 0.5,
        };
        assert_eq!(log.predict(&drive, pose, 1.0, 0.0), pose);
    }

    #[test]
    fn speed_falls_with_latency_down_to_the_limit() {
        let p = params(0.025);
        // 0.025 m / (0.05 + 0.03) s = 0.3125 m/s of 0.44.
        let f30 = p.speed_factor(0.03, 0.0).unwrap();
        assert!((f30 - 0.3125 / 0.44).abs() < 1e-12, "{f30}");
        let f70 = p.speed_factor(0.07, 0.05).unwrap();
        assert!(f70 < f30 && f70 > 0.25, "{f70}");
        // A fast link does not speed it up.
        assert_eq!(p.speed_factor(0.001, 0.05), Ok(1.0));
        // A tick stretched to 0.12 s counts: 0.025 / 0.15 = 0.167 m/s.
        let slow_ticks = p.speed_factor(0.03, 0.12).unwrap();
        assert!(
            (slow_ticks - 0.025 / 0.15 / 0.44).abs() < 1e-12,
            "{slow_ticks}"
        );
        // The limit: 0.025 / (0.25 x 0.44) - 0.05 = 0.1773 s.
        let limit = p.limit_s(0.0);
        assert!((limit - (0.025 / 0.11 - 0.05)).abs() < 1e-12);
        assert!((p.limit_s(0.1) - (limit - 0.05)).abs() < 1e-12);
        assert!((p.speed_factor(limit, 0.05).unwrap() - 0.25).abs() < 1e-9);
        let e = p.speed_factor(limit + 0.01, 0.05).unwrap_err();
        assert!((e.limit_ms - limit * 1e3).abs() < 1e-9 && e.latency_ms > e.limit_ms);
        // No blind limit: never slowed, never too slow.
        assert_eq!(params(0.0).speed_factor(5.0, 0.05), Ok(1.0));
        assert!(params(0.0).limit_s(0.05).is_infinite());
    }

    #[test]
    fn the_cadence_is_the_smoothed_period_of_the_poses() {
        let mut c = Cadence::default();
        assert_eq!(c.tick(1.0), 0.0);
        assert!((c.tick(1.1) - 0.1).abs() < 1e-12);
        // A repeated pose (no new telemetry) changes nothing; a long tick moves it by 1/8.
        assert!((c.tick(1.1) - 0.1).abs() < 1e-12);
        assert!((c.tick(1.5) - (0.1 + 0.3 / 8.0)).abs() < 1e-12);
    }

    #[test]
    fn prediction_follows_the_commands_in_force() {
        let drive = DriveParams::default();
        let v = drive.wheel_speed_mps(100);
        let pose = Pose {
            x_m: 1.0,
            y_m: 1.0,
            heading_rad: 0.0,
        };
        let mut log = CommandLog::default();
        // Straight ahead since t = 0.1 (a command of the pose at 0.07, 30 ms latency).
        log.commanded(&drive, 0.07, 0.03, 100, 100);
        let p = log.predict(&drive, pose, 0.2, 0.03);
        assert!(
            (p.x_m - (1.0 + v * 0.03)).abs() < 1e-12 && p.y_m == 1.0,
            "{p:?}"
        );
        // A stop taking effect at 0.21: 10 ms of driving, then standing.
        log.commanded(&drive, 0.18, 0.03, 0, 0);
        let p = log.predict(&drive, pose, 0.2, 0.03);
        assert!((p.x_m - (1.0 + v * 0.01)).abs() < 1e-12, "{p:?}");
        // A turn (left wheel faster: right turn, +y in this frame) bends the prediction.
        let mut log = CommandLog::default();
        log.commanded(&drive, 0.0, 0.05, 150, 50);
        let p = log.predict(&drive, pose, 0.1, 0.05);
        assert!(p.heading_rad > 0.0 && p.y_m > 1.0 && p.x_m > 1.0, "{p:?}");
        // Before any command the robot stands where it was seen.
        assert_eq!(CommandLog::default().predict(&drive, pose, 0.1, 0.05), pose);
    }

    #[test]
    fn the_log_keeps_only_what_later_poses_need() {
        let drive = DriveParams::default();
        let mut log = CommandLog::default();
        for k in 0..100 {
            log.commanded(&drive, f64::from(k) * 0.05, 0.03, 100, 100);
        }
        assert!(log.log.len() <= 2, "{}", log.log.len());
    }
}
