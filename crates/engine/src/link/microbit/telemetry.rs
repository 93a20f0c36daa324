//! Poses for the backend: the [`PoseSource`] trait and the relay's telemetry table.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::check::{Clock, RESYNC_AFTER, TelemetryFault, TelemetryLimits, check};
use crate::link::protocol::Telemetry;
use crate::robot::{BackendError, Observation, PoseSource};

/// Each robot's latest accepted telemetry, and the stream's clock.
#[derive(Debug, Default)]
pub(super) struct TelemetryTable {
    robots: usize,
    latest: Vec<Option<(Telemetry, Instant)>>,
    clock: Option<Clock>,
    refused_in_row: u32,
}

/// What became of a telemetry frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Stored {
    Taken,
    Refused(TelemetryFault),
    /// Refused by the old reference, but the [`RESYNC_AFTER`]th refusal in a row: the
    /// table started again from this frame.
    Resynced(TelemetryFault),
}

impl TelemetryTable {
    /// Check `t` ([`check`]) and keep it if it passes.
    pub(super) fn store(&mut self, t: Telemetry, limits: &TelemetryLimits) -> Stored {
        let now = Instant::now();
        let last = self
            .latest
            .get(t.robot as usize)
            .and_then(|s| s.as_ref().map(|(l, _)| l));
        let robots = (self.robots > 0).then_some(self.robots as u8);
        let verdict = check(&t, last, self.clock.as_ref(), robots, limits, now);
        let outcome = match verdict {
            Ok(()) => Stored::Taken,
            Err(f @ TelemetryFault::Implausible { .. }) => {
                // Never a reference, however often it comes, nor a sign that ours is wrong.
                return Stored::Refused(f);
            }
            Err(f) if self.refused_in_row + 1 < RESYNC_AFTER => {
                self.refused_in_row += 1;
                return Stored::Refused(f);
            }
            Err(f) => {
                *self = TelemetryTable::default();
                Stored::Resynced(f)
            }
        };
        self.refused_in_row = 0;
        let n = t.robots as usize;
        if n != self.robots {
            self.robots = n;
            self.latest.resize(n, None);
        }
        self.latest[t.robot as usize] = Some((t, now));
        if self.clock.is_none_or(|c| c.time_us <= t.time_us) {
            self.clock = Some(Clock {
                time_us: t.time_us,
                at: now,
                requested_s: 0.0,
            });
        }
        outcome
    }

    /// The host asked the (lockstep) world to advance by `dt_s`: frames may run ahead of
    /// the clock by that much more.
    pub(super) fn requested(&mut self, dt_s: f64) {
        if let Some(c) = &mut self.clock {
            c.requested_s += dt_s;
        }
    }
}

/// The relay's telemetry (`D` frames) as a [`PoseSource`]: the emulator's pose feed.
/// Clones share the table the backend fills.
#[derive(Debug, Clone)]
pub struct TelemetryFeed {
    pub(super) table: Arc<Mutex<TelemetryTable>>,
    pub(super) max_age: Duration,
}

impl PoseSource for TelemetryFeed {
    fn poses(&mut self) -> Result<Observation, BackendError> {
        let table = self.table.lock().unwrap_or_else(|p| p.into_inner());
        if table.robots == 0 {
            return Err(BackendError::Other(
                "no telemetry received yet: only `amrlab emulate` sends poses, and with \
                 --lockstep only when asked (run with --lockstep, or `[robot] lockstep = \
                 true`); real cars need a camera (`[tracking] source = \"camera\"`)"
                    .into(),
            ));
        }
        let mut obs = Observation::default();
        for (k, slot) in table.latest.iter().enumerate() {
            let Some((t, at)) = slot else {
                return Err(BackendError::Other(format!(
                    "no telemetry yet for robot {k}"
                )));
            };
            let age = at.elapsed();
            if age > self.max_age {
                return Err(BackendError::Other(format!(
                    "telemetry of robot {k} is stale ({} ms old)",
                    age.as_millis()
                )));
            }
            obs.time_s = obs.time_s.max(t.time_s());
            obs.poses.push(t.pose());
        }
        Ok(obs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn telemetry_feed_needs_every_robot_and_fresh_poses() {
        let table = Arc::new(Mutex::new(TelemetryTable::default()));
        let mut feed = TelemetryFeed {
            table: table.clone(),
            max_age: Duration::from_secs(1),
        };
        assert!(feed.poses().is_err());
        let t = |robot, x_um| Telemetry {
            robot,
            robots: 2,
            x_um,
            y_um: 0,
            heading_urad: 0,
            time_us: 1_000,
        };
        table
            .lock()
            .unwrap()
            .store(t(0, 5), &TelemetryLimits::default());
        assert!(feed.poses().unwrap_err().to_string().contains("robot 1"));
        table
            .lock()
            .unwrap()
            .store(t(1, 7), &TelemetryLimits::default());
        let obs = feed.poses().unwrap();
        assert_eq!(obs.poses.len(), 2);
        assert!((obs.poses[1].x_m - 7e-6).abs() < 1e-12);
        assert!((obs.time_s - 1e-3).abs() < 1e-12);
    }

    fn frame(robot: u8, x_um: i32, time_us: u64) -> Telemetry {
        Telemetry {
            robot,
            robots: 2,
            x_um,
            y_um: 0,
            heading_urad: 0,
            time_us,
        }
    }

    #[test]
    fn refuses_impossible_telemetry_and_keeps_the_last_good_pose() {
        let mut limits = TelemetryLimits {
            map_size_m: Some((1.0, 1.0)),
            ..TelemetryLimits::default()
        };
        let mut t = TelemetryTable::default();
        assert_eq!(
            t.store(frame(0, 100_000, 1_000_000), &limits),
            Stored::Taken
        );
        assert_eq!(
            t.store(frame(1, 200_000, 1_000_000), &limits),
            Stored::Taken
        );
        // The clock: not plausible, backwards, or far ahead of the stream.
        assert!(matches!(
            t.store(frame(0, 100_000, u64::MAX), &limits),
            Stored::Refused(TelemetryFault::Implausible { .. })
        ));
        assert!(matches!(
            t.store(frame(0, 100_000, 999_999), &limits),
            Stored::Refused(TelemetryFault::Backwards { .. })
        ));
        assert!(matches!(
            t.store(frame(0, 100_000, 60_000_000), &limits),
            Stored::Refused(TelemetryFault::ClockJump { .. })
        ));
        // The pose: 0.5 m in 0.1 s is faster than 1.5 m/s; off a 1 m map.
        assert!(matches!(
            t.store(frame(0, 600_000, 1_100_000), &limits),
            Stored::Refused(TelemetryFault::PoseJump { .. })
        ));
        t.refused_in_row = 0; // not a resync test
        let mut off = frame(1, 200_000, 1_100_000);
        off.y_um = -150_000;
        assert!(matches!(
            t.store(off, &limits),
            Stored::Refused(TelemetryFault::OffMap { .. })
        ));
        let mut three = frame(0, 100_000, 1_100_000);
        three.robots = 3;
        assert!(matches!(
            t.store(three, &limits),
            Stored::Refused(TelemetryFault::RobotCount { .. })
        ));
        // A plausible step is taken; the last good pose was kept meanwhile.
        assert_eq!(
            t.store(frame(0, 150_000, 1_100_000), &limits),
            Stored::Taken
        );
        assert_eq!(t.latest[0].unwrap().0.x_um, 150_000);
        // Lockstep time the host asked for widens the clock's window.
        limits.map_size_m = None;
        t.requested(100.0);
        assert_eq!(
            t.store(frame(1, 200_000, 90_000_000), &limits),
            Stored::Taken
        );
    }

    #[test]
    fn a_stream_that_keeps_disagreeing_becomes_the_reference() {
        let limits = TelemetryLimits::default();
        let mut t = TelemetryTable::default();
        // A first frame from a world since restarted.
        assert_eq!(t.store(frame(0, 0, 500_000_000), &limits), Stored::Taken);
        for k in 1..RESYNC_AFTER {
            assert!(
                matches!(
                    t.store(frame(0, 0, k as u64 * 1000), &limits),
                    Stored::Refused(_)
                ),
                "{k}"
            );
        }
        assert!(matches!(
            t.store(frame(0, 0, 9_000), &limits),
            Stored::Resynced(TelemetryFault::Backwards { .. })
        ));
        assert_eq!(t.store(frame(0, 0, 10_000), &limits), Stored::Taken);
        // A u64::MAX clock never becomes the reference, however often it comes.
        for _ in 0..2 * RESYNC_AFTER {
            assert!(matches!(
                t.store(frame(0, 0, u64::MAX), &limits),
                Stored::Refused(TelemetryFault::Implausible { .. })
            ));
        }
    }
}
