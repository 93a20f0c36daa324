//! Checking telemetry before it becomes a pose: a frame that passed the CRC can still be
//! wrong (a buggy tracker, a forged or replayed frame, a world restarted under the host).
//! A refused frame is a link fault, counted in [`super::LinkStats`]; the robot keeps its
//! last good pose, which goes stale (and the run stops for that reason) if no good frame
//! follows. Values are finite by construction: the wire carries integers.

use std::time::{Duration, Instant};

use crate::link::protocol::Telemetry;

/// A world clock beyond this (about 11.6 days) is not a clock: the emulator's starts at 0,
/// a tracker's at its start.
pub const MAX_WORLD_TIME_US: u64 = 1_000_000_000_000;

/// After this many refusals in a row the stream is right and our reference wrong (the
/// world was restarted, or the first frame we took was the bad one): start again from the
/// next frame.
pub const RESYNC_AFTER: u32 = 5;

/// What telemetry the host believes.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryLimits {
    /// Fastest a robot can go (default 1.5 m/s; the Tiny:bit's top speed is 1.30 m/s,
    /// seed sec. 4.1): a pose further from the robot's last than this speed allows over
    /// the world time between them, plus `jump_slack_m`, is refused.
    pub max_speed_mps: f64,
    /// Default 0.05 m (tracker noise, quantisation).
    pub jump_slack_m: f64,
    /// The map's width and height in metres (world frame, origin at a corner): poses more
    /// than `map_margin_m` outside are refused. `None` (default): not checked.
    pub map_size_m: Option<(f64, f64)>,
    /// Default 0.1 m.
    pub map_margin_m: f64,
    /// A frame's clock may run ahead of the newest accepted one by the wall-clock time
    /// since it, plus the lockstep time the host asked for since, plus this (default 1 s).
    pub clock_slack: Duration,
}

impl Default for TelemetryLimits {
    fn default() -> Self {
        TelemetryLimits {
            max_speed_mps: 1.5,
            jump_slack_m: 0.05,
            map_size_m: None,
            map_margin_m: 0.1,
            clock_slack: Duration::from_secs(1),
        }
    }
}

/// Why a telemetry frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum TelemetryFault {
    #[error("robot {robot}: world clock {time_us} us is not plausible")]
    Implausible { robot: u8, time_us: u64 },
    #[error("robot {robot}: the clock went back ({time_us} us after {last_us} us)")]
    Backwards {
        robot: u8,
        time_us: u64,
        last_us: u64,
    },
    #[error("robot {robot}: the clock jumped to {time_us} us from {last_us} us")]
    ClockJump {
        robot: u8,
        time_us: u64,
        last_us: u64,
    },
    #[error("robot {robot}: moved {moved_mm} mm in {dt_ms} ms")]
    PoseJump {
        robot: u8,
        moved_mm: u64,
        dt_ms: u64,
    },
    #[error("robot {robot}: pose off the map")]
    OffMap { robot: u8 },
    #[error("robot {robot}: {robots} robots, the stream had {had}")]
    RobotCount { robot: u8, robots: u8, had: u8 },
}

/// The newest accepted frame's clock: where the next frames must fit.
#[derive(Debug, Clone, Copy)]
pub(super) struct Clock {
    pub time_us: u64,
    pub at: Instant,
    /// Lockstep world time the host asked for (`T`) since.
    pub requested_s: f64,
}

/// Check frame `t` against the robot's last accepted frame `last` and the stream's clock.
pub(super) fn check(
    t: &Telemetry,
    last: Option<&Telemetry>,
    clock: Option<&Clock>,
    robots: Option<u8>,
    limits: &TelemetryLimits,
    now: Instant,
) -> Result<(), TelemetryFault> {
    let robot = t.robot;
    if t.time_us > MAX_WORLD_TIME_US {
        return Err(TelemetryFault::Implausible {
            robot,
            time_us: t.time_us,
        });
    }
    if let Some(had) = robots
        && had != t.robots
    {
        return Err(TelemetryFault::RobotCount {
            robot,
            robots: t.robots,
            had,
        });
    }
    if let Some(c) = clock {
        let ahead = now.saturating_duration_since(c.at).as_secs_f64()
            + c.requested_s
            + limits.clock_slack.as_secs_f64();
        if t.time_us as f64 > c.time_us as f64 + ahead * 1e6 {
            return Err(TelemetryFault::ClockJump {
                robot,
                time_us: t.time_us,
                last_us: c.time_us,
            });
        }
        if (t.time_us as f64) < c.time_us as f64 - limits.clock_slack.as_secs_f64() * 1e6 {
            return Err(TelemetryFault::Backwards {
                robot,
                time_us: t.time_us,
                last_us: c.time_us,
            });
        }
    }
    if let Some(l) = last {
        if t.time_us < l.time_us {
            return Err(TelemetryFault::Backwards {
                robot,
                time_us: t.time_us,
                last_us: l.time_us,
            });
        }
        let (p, q) = (t.pose(), l.pose());
        let moved = (p.x_m - q.x_m).hypot(p.y_m - q.y_m);
        let dt = (t.time_us - l.time_us) as f64 * 1e-6;
        if moved > limits.max_speed_mps * dt + limits.jump_slack_m {
            return Err(TelemetryFault::PoseJump {
                robot,
                moved_mm: (moved * 1e3).round() as u64,
                dt_ms: (dt * 1e3).round() as u64,
            });
        }
    }
    if let Some((w, h)) = limits.map_size_m {
        let p = t.pose();
        let m = limits.map_margin_m;
        if !(-m..=w + m).contains(&p.x_m) || !(-m..=h + m).contains(&p.y_m) {
            return Err(TelemetryFault::OffMap { robot });
        }
    }
    Ok(())
}
