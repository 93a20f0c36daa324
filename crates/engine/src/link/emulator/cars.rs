//! The emulated cars: held motor commands, their watchdog, telemetry and heartbeats.
//!
//! In real time the watchdog counts wall-clock time, like the firmware. In lockstep it
//! counts the world time the host advanced with `T` frames: the world stands still between
//! frames, so wall-clock time spent on drops and retransmissions must not stop a car, and a
//! lockstep run stays the same run whatever the link did. Once the link is cut (a
//! disconnect fault) the wall-clock watchdog takes over in both modes, as a car's own
//! timer would.

use std::time::{Duration, Instant};

use super::{Emulator, EmulatorError, WATCHDOG, WatchdogStop};
use crate::link::protocol::{CarIdentity, Heartbeat, Message, Telemetry, WireFrame, markers_crc};

/// A car sends a heartbeat this often (robot/main.ts: 190 ms plus 0-20 ms of jitter).
pub const HEARTBEAT: Duration = Duration::from_millis(200);

impl Emulator {
    /// A valid motor frame for robot `k`.
    pub(super) fn motor_frame(
        &mut self,
        k: usize,
        seq: u16,
        left: i16,
        right: i16,
        now: Instant,
    ) -> Result<(), EmulatorError> {
        let (left, right) = if self.dead(k) { (0, 0) } else { (left, right) };
        self.last_cmd[k] = Some(now);
        self.last_cmd_lock[k] = self.lock_time_s;
        self.applied_seq[k] = seq;
        if (self.held[k].left, self.held[k].right) != (left, right) {
            self.held[k].left = left;
            self.held[k].right = right;
            self.world.command(&self.held)?;
        }
        Ok(())
    }

    /// Every wheel to 0; `seq` is the stop frame's (a placement has none).
    pub(super) fn stop_robots(&mut self, seq: Option<u16>) -> Result<(), EmulatorError> {
        for c in &mut self.held {
            c.left = 0;
            c.right = 0;
        }
        if let Some(seq) = seq {
            self.applied_seq.fill(seq);
        }
        self.world.command(&self.held)?;
        Ok(())
    }

    fn moving(&self, k: usize) -> bool {
        self.held[k].left != 0 || self.held[k].right != 0
    }

    fn watchdog_stop(&mut self, k: usize, now: Instant, after: Duration) {
        self.held[k].left = 0;
        self.held[k].right = 0;
        self.report.watchdog_stops.push(WatchdogStop {
            robot: k as u8,
            at: now,
            after,
        });
    }

    /// Real time: stop each car whose last motor frame is [`WATCHDOG`] old.
    pub(super) fn watchdog(&mut self, now: Instant) -> Result<(), EmulatorError> {
        let mut changed = false;
        for k in 0..self.robots {
            let since = self.last_cmd[k].map_or(Duration::MAX, |t| now.duration_since(t));
            if self.moving(k) && since >= WATCHDOG {
                self.watchdog_stop(k, now, since);
                changed = true;
            }
        }
        if changed {
            self.world.command(&self.held)?;
        }
        Ok(())
    }

    /// Lockstep: advance the world by `dt_s`, stopping each car [`WATCHDOG`] of world time
    /// after its last motor frame, at that instant (the step is split there).
    pub(super) fn advance_lockstep(&mut self, dt_s: f64) -> Result<(), EmulatorError> {
        let limit = WATCHDOG.as_secs_f64();
        let mut left = dt_s;
        loop {
            // Cars due now stop before the world moves on.
            let mut changed = false;
            for k in 0..self.robots {
                let since = self.lock_time_s - self.last_cmd_lock[k];
                if self.moving(k) && since >= limit - 1e-9 {
                    self.watchdog_stop(k, Instant::now(), Duration::from_secs_f64(since));
                    changed = true;
                }
            }
            if changed {
                self.world.command(&self.held)?;
            }
            if left <= 1e-12 {
                return Ok(());
            }
            // Cars still moving are not due yet, so the step is positive.
            let next_due = (0..self.robots)
                .filter(|&k| self.moving(k))
                .map(|k| self.last_cmd_lock[k] + limit - self.lock_time_s)
                .fold(f64::INFINITY, f64::min);
            let step = left.min(next_due);
            self.world.advance(step)?;
            self.lock_time_s += step;
            left -= step;
        }
    }

    /// Every robot's pose as telemetry; none with a camera, which stands in for it.
    pub(super) fn send_telemetry(&mut self, seq: u16) -> Result<(), EmulatorError> {
        if self.camera.is_some() {
            return Ok(());
        }
        let obs = self.world.observe()?;
        let robots = obs.poses.len().min(255) as u8;
        for (k, pose) in obs.poses.iter().enumerate().take(255) {
            let pose = if k == 0 {
                self.lie(*pose, obs.time_s)
            } else {
                *pose
            };
            let t = Telemetry::from_pose(k as u8, robots, &pose, obs.time_s);
            self.send(WireFrame::new(seq, Message::Telemetry(t)));
        }
        Ok(())
    }

    /// Car 0's pose as the lying telemetry of [`super::Faults`] reports it.
    fn lie(&mut self, pose: crate::robot::Pose, time_s: f64) -> crate::robot::Pose {
        let f = &self.opts.faults;
        if let Some(after) = f.freeze_pose_after_s
            && time_s >= after
        {
            return *self.frozen_pose.get_or_insert(pose);
        }
        if f.drift_m_s != 0.0 && time_s > f.drift_after_s {
            return crate::robot::Pose {
                x_m: pose.x_m + f.drift_m_s * (time_s - f.drift_after_s),
                ..pose
            };
        }
        pose
    }

    /// Real time: every car's heartbeat every [`HEARTBEAT`] of wall-clock time.
    pub(super) fn realtime_heartbeats(&mut self, now: Instant) {
        if now >= self.next_beat {
            self.next_beat = now + HEARTBEAT;
            self.send_heartbeats();
        }
    }

    /// Lockstep: every car's heartbeat each time the world clock passes a multiple of
    /// [`HEARTBEAT`], so they come at the same points of every run.
    pub(super) fn lockstep_heartbeats(&mut self) {
        if self.lock_time_s + 1e-9 >= self.next_beat_lock_s {
            let period = HEARTBEAT.as_secs_f64();
            while self.next_beat_lock_s <= self.lock_time_s + 1e-9 {
                self.next_beat_lock_s += period;
            }
            self.send_heartbeats();
        }
    }

    /// Whether car `k` has died ([`super::EmulatedCars::dies_after`]).
    pub(super) fn dead(&self, k: usize) -> bool {
        match self.opts.cars.dies_after {
            Some((car, after)) if usize::from(car) == k => {
                if self.opts.lockstep {
                    self.lock_time_s >= after.as_secs_f64()
                } else {
                    self.started.elapsed() >= after
                }
            }
            _ => false,
        }
    }

    /// Whether a marker frame for car `k` is lost on the radio
    /// ([`super::EmulatedCars::lost_marker_frames`]); counts it.
    pub(super) fn marker_frame_lost(&mut self, k: usize) -> bool {
        match self.opts.cars.lost_marker_frames {
            Some((car, n)) if usize::from(car) == k && self.markers_lost < n => {
                self.markers_lost += 1;
                true
            }
            _ => false,
        }
    }

    pub(super) fn send_heartbeats(&mut self) {
        for k in 0..self.robots {
            if self.dead(k) {
                continue;
            }
            let [front, rear] = self.report.markers[k];
            let car = Some(CarIdentity {
                serial: self.opts.cars.serial(k),
                version: self.opts.cars.firmware_version,
                markers_crc: markers_crc(front, rear),
            });
            let mut ids = vec![k as u8];
            if let Some((c, id)) = self.opts.cars.duplicate_id
                && usize::from(c) == k
            {
                ids.push(id);
            }
            for robot in ids {
                self.out_seq = self.out_seq.wrapping_add(1);
                let beat = Heartbeat {
                    robot,
                    seq: self.applied_seq[k],
                    battery_mv: 0,
                    car,
                };
                self.report.heartbeats += 1;
                self.send(WireFrame::new(self.out_seq, Message::Heartbeat(beat)));
            }
        }
    }
}
