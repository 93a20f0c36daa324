//! What happened during a run of the emulator.

use std::time::{Duration, Instant};

use crate::link::protocol::Rgb;

/// A robot stopped by the watchdog.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogStop {
    pub robot: u8,
    pub at: Instant,
    /// Time between the robot's last valid motor frame and the stop: wall-clock time, or
    /// world time in lockstep.
    pub after: Duration,
}

/// What happened during [`Emulator::run`].
#[derive(Debug, Clone, Default)]
pub struct EmulatorReport {
    /// Lines received from the host (valid or not).
    pub lines_in: u64,
    pub frames_valid: u64,
    /// Lines refused (checksum, syntax, length), after injected corruption.
    pub frames_bad: u64,
    pub dropped_in: u64,
    pub corrupted_in: u64,
    pub frames_out: u64,
    pub dropped_out: u64,
    pub corrupted_out: u64,
    /// Bytes not written because the host was not reading.
    pub overflow_bytes: u64,
    pub ticks: u64,
    pub motor_frames: u64,
    /// `W` frames carried out (robots put at a run's start).
    pub placements: u64,
    pub watchdog_stops: Vec<WatchdogStop>,
    /// Marker LED colours of each robot (front, rear), as last set.
    pub markers: Vec<[Rgb; 2]>,
    /// The radio band the host last asked for (`F`).
    pub radio_band: u8,
    /// Heartbeats (`H`) sent.
    pub heartbeats: u64,
    /// Camera frames written (`--camera-dir`).
    pub camera_frames: u64,
    pub last_valid_frame_at: Option<Instant>,
    pub disconnected_at: Option<Instant>,
}
