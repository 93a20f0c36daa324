//! What `amrlab emulate` is asked to do: timing, radio group and the faults to inject.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// What goes wrong on purpose. Probabilities apply to each frame, in each direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Faults {
    /// Chance that a frame is lost (0..=1).
    pub drop_prob: f64,
    /// Chance that one byte of a frame is changed (0..=1).
    pub corrupt_prob: f64,
    /// Every reply leaves this much later.
    pub delay: Duration,
    /// Go silent after this many frames received from the host.
    pub disconnect_after_frames: Option<u64>,
    /// Go silent this long after the emulator started.
    pub disconnect_after: Option<Duration>,
    /// On disconnect, also close the pty and remove the link (a USB unplug) instead of
    /// only going silent (a relay that froze or lost power on its radio side).
    pub hang_up: bool,
    /// Seed of the fault generator.
    pub seed: u64,
    /// Telemetry that lies, as a faulty tracker or a proxy would: from this world time
    /// on, car 0's reported pose stays where it was (the clock advances) ...
    pub freeze_pose_after_s: Option<f64>,
    /// ... or drifts along +x at this speed from world time `drift_after_s`, m/s.
    pub drift_m_s: f64,
    pub drift_after_s: f64,
}

impl Default for Faults {
    fn default() -> Self {
        Faults {
            drop_prob: 0.0,
            corrupt_prob: 0.0,
            delay: Duration::ZERO,
            disconnect_after_frames: None,
            disconnect_after: None,
            hang_up: false,
            seed: 0,
            freeze_pose_after_s: None,
            drift_m_s: 0.0,
            drift_after_s: 0.0,
        }
    }
}

/// The firmware version the emulated cars report (robot/main.ts's `FIRMWARE_VERSION`).
pub const ROBOT_FIRMWARE_VERSION: u8 = 2;

/// What the emulated cars say of themselves, and what goes wrong with them on purpose.
#[derive(Debug, Clone, PartialEq)]
pub struct EmulatedCars {
    /// Car k's micro:bit serial number (default [`EmulatedCars::serial`]).
    pub serials: Vec<u32>,
    /// The firmware version their heartbeats report (default [`ROBOT_FIRMWARE_VERSION`]).
    pub firmware_version: u8,
    /// (car, id): that car's heartbeats claim this id too, as a second car given the
    /// same id with its buttons would.
    pub duplicate_id: Option<(u8, u8)>,
    /// (car, n): the first n marker frames (`L`, `C`) for that car are lost on the radio
    /// (acked by the relay, never shown by the car).
    pub lost_marker_frames: Option<(u8, u32)>,
    /// (car, after): that car dies this long after the emulator started (world time in
    /// lockstep): no heartbeat, no motion.
    pub dies_after: Option<(u8, Duration)>,
}

impl Default for EmulatedCars {
    fn default() -> Self {
        EmulatedCars {
            serials: Vec::new(),
            firmware_version: ROBOT_FIRMWARE_VERSION,
            duplicate_id: None,
            lost_marker_frames: None,
            dies_after: None,
        }
    }
}

impl EmulatedCars {
    /// Car k's serial number.
    pub fn serial(&self, k: usize) -> u32 {
        self.serials
            .get(k)
            .copied()
            .unwrap_or(0x9E37_0000_u32.wrapping_add(0x1111 * k as u32))
    }
}

/// Options of `amrlab emulate`.
#[derive(Debug, Clone)]
pub struct EmulatorOptions {
    /// Symlink to create to the pty's slave side (replaced if it is a symlink already).
    pub link: PathBuf,
    /// Advance the world only on `T` frames (see the module doc).
    pub lockstep: bool,
    /// Real-time mode: world step (default 10 ms).
    pub step: Duration,
    /// Real-time mode: telemetry frames per second for every robot (default 50); sent only
    /// while the host has spoken in the last second.
    pub telemetry_hz: f64,
    pub faults: Faults,
    /// Radio group the emulated relay reports in its pongs (default 42, the firmware's).
    pub radio_group: u8,
    /// Set it to end [`Emulator::run`] (e.g. from a Ctrl-C handler).
    pub stop: Arc<AtomicBool>,
    /// `--camera-dir`: render camera frames there and send no pose telemetry.
    pub camera: Option<super::CameraOptions>,
    pub cars: EmulatedCars,
}

impl EmulatorOptions {
    pub fn new(link: impl Into<PathBuf>) -> Self {
        EmulatorOptions {
            link: link.into(),
            lockstep: false,
            step: Duration::from_millis(10),
            telemetry_hz: 50.0,
            faults: Faults::default(),
            radio_group: crate::link::DEFAULT_RADIO_GROUP,
            stop: Arc::new(AtomicBool::new(false)),
            camera: None,
            cars: EmulatedCars::default(),
        }
    }

    /// Check values that come from the command line; the message names the option.
    pub fn validate(&self) -> Result<(), String> {
        for (name, p) in [
            ("--drop", self.faults.drop_prob),
            ("--corrupt", self.faults.corrupt_prob),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{name} is a probability in 0..=1, found {p}"));
            }
        }
        if !(self.telemetry_hz > 0.0 && self.telemetry_hz <= 1000.0) {
            return Err(format!(
                "--telemetry-hz must be in (0, 1000], found {}",
                self.telemetry_hz
            ));
        }
        if self.step.is_zero() || self.step > Duration::from_secs(1) {
            return Err(format!(
                "--step must be in 1 ms..=1 s, found {:?}",
                self.step
            ));
        }
        Ok(())
    }
}
