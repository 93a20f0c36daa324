//! The ready check before a run on hardware, and the watch on the cars during it.
//!
//! Ready: every car of the experiment has sent heartbeats with the expected firmware
//! version (and, with `[robot] cars`, its own serial number); no id is claimed by two
//! serial numbers; each car's marker colours are confirmed by the colours' CRC its
//! heartbeat echoes (the `C` frame is sent again until it is); with a camera, the
//! tracker finds every car. Otherwise the run stops before the robots move, naming the
//! car and what is missing.
//!
//! During the run a car silent for longer than [`ReadyCheck::silence_limit`] (world time
//! in lockstep) stops every car and fails the run: a car that browned out or drove out of
//! radio range is not driven blind (PX4's data-link loss habit).

use std::time::{Duration, Instant};

use super::MicrobitBackend;
use crate::link::protocol::{Rgb, markers_crc};
use crate::robot::{Backend, BackendError};

/// What the cars must show before a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadyCheck {
    /// Cars 0..robots of the experiment.
    pub robots: usize,
    /// The robot firmware version their heartbeats must report.
    pub firmware_version: u8,
    /// Car k's micro:bit serial number (`[robot] cars`); empty: any.
    pub serials: Vec<u32>,
    /// Car k's (front, rear) marker colours to confirm; empty: none (telemetry poses).
    pub markers: Vec<(Rgb, Rgb)>,
    /// With a camera pose source: the tracker must find every car.
    pub camera: bool,
    /// Give up after this long (default 3 s).
    pub timeout: Duration,
    /// During the run, a car silent this long stops every car (default 0.5 s).
    pub silence_limit: Duration,
}

impl ReadyCheck {
    pub fn new(robots: usize, firmware_version: u8) -> ReadyCheck {
        ReadyCheck {
            robots,
            firmware_version,
            serials: Vec::new(),
            markers: Vec::new(),
            camera: false,
            timeout: Duration::from_secs(3),
            silence_limit: Duration::from_millis(500),
        }
    }
}

/// How often an unconfirmed `C` frame is sent again.
const MARKERS_AGAIN: Duration = Duration::from_millis(150);

fn refuse(m: String) -> BackendError {
    BackendError::Other(format!("ready check: {m}"))
}

impl MicrobitBackend {
    /// Wait until the cars are ready (see the module doc), then watch them during the run.
    pub fn ready(&mut self, check: &ReadyCheck) -> Result<(), BackendError> {
        let start = Instant::now();
        let mut sent: Vec<Option<Instant>> = vec![None; check.robots];
        loop {
            let now = Instant::now();
            let cars = self.cars();
            let mut missing = Vec::new();
            for (k, sent_at) in sent.iter_mut().enumerate() {
                let car = cars.iter().find(|c| usize::from(c.robot) == k);
                let Some(car) = car.filter(|c| c.age.is_some()) else {
                    missing.push(format!(
                        "robot {k} sent no heartbeat (is it on, with id {k} chosen, on this relay?)"
                    ));
                    continue;
                };
                let Some(id) = car.identity else {
                    return Err(refuse(format!(
                        "robot {k} runs firmware older than version 2 (no serial number in its \
                         heartbeat): flash robot.hex from `amrlab firmware --out DIR`"
                    )));
                };
                if id.version != check.firmware_version {
                    return Err(refuse(format!(
                        "robot {k} (serial {:08X}) runs firmware version {}, this amrlab needs \
                         {}: flash robot.hex from `amrlab firmware --out DIR`",
                        id.serial, id.version, check.firmware_version
                    )));
                }
                if let Some(other) = car.also_claimed_by.first() {
                    return Err(refuse(format!(
                        "id {k} is claimed by two cars, serials {:08X} and {other:08X}: give \
                         each car its own id with its buttons",
                        id.serial
                    )));
                }
                if let Some(want) = check.serials.get(k)
                    && *want != id.serial
                {
                    return Err(refuse(format!(
                        "robot {k} is the car of serial {:08X}, but [robot] cars says {want:08X}: \
                         choose id {k} on that car, or correct `cars`",
                        id.serial
                    )));
                }
                if let Some(&(front, rear)) = check.markers.get(k)
                    && id.markers_crc != markers_crc(front, rear)
                {
                    if sent_at.is_none_or(|t| now.duration_since(t) >= MARKERS_AGAIN) {
                        self.set_markers(k as u8, front, rear)?;
                        *sent_at = Some(now);
                    }
                    missing.push(format!(
                        "robot {k} (serial {:08X}) does not confirm its marker colours \
                         (its heartbeat echoes other colours than sent)",
                        id.serial
                    ));
                }
            }
            if missing.is_empty() {
                break;
            }
            if now.duration_since(start) >= check.timeout {
                return Err(refuse(format!(
                    "{} after {:.1} s",
                    missing.join("; "),
                    check.timeout.as_secs_f64()
                )));
            }
            // (In lockstep the emulator's world stands still; it answers a ping with
            // the cars' heartbeats.)
            self.ping()?;
            self.service(Duration::from_millis(20))?;
        }
        if check.camera {
            self.observe().map_err(|e| {
                refuse(format!(
                    "the camera does not see every car: {e}; check the light, the markers \
                     and [tracking] markers"
                ))
            })?;
        }
        self.watch = Some((check.robots, check.silence_limit));
        Ok(())
    }

    /// During a run: stop every car and fail when one went silent for too long.
    pub(super) fn check_silence(&mut self) -> Result<(), BackendError> {
        let Some((robots, limit)) = self.watch else {
            return Ok(());
        };
        let now = Instant::now();
        for k in 0..robots {
            let silent_s = match self.cars.last_heard(k) {
                Some((_, world_s)) if self.opts.lockstep => self.world_s - world_s,
                Some((at, _)) => now.saturating_duration_since(at).as_secs_f64(),
                None => f64::INFINITY,
            };
            if silent_s > limit.as_secs_f64() {
                self.watch = None;
                self.stop_all();
                let serial = self
                    .cars()
                    .iter()
                    .find(|c| usize::from(c.robot) == k)
                    .and_then(|c| c.identity)
                    .map_or(String::new(), |i| format!(" (serial {:08X})", i.serial));
                return Err(BackendError::LinkLost(format!(
                    "robot {k}{serial} silent for {silent_s:.2} s (more than {:.2} s): every \
                     car was stopped",
                    limit.as_secs_f64()
                )));
            }
        }
        Ok(())
    }

    /// The held commands are void (a reconnect, a stop): forget them, and tell the pose
    /// source the wheels stand.
    pub(super) fn forget_held(&mut self) {
        let stopped: Vec<_> = self
            .held
            .iter()
            .map(|h| crate::robot::MotorCommand {
                left: 0,
                right: 0,
                ..h.cmd
            })
            .collect();
        self.poses.commanded(&stopped);
        self.held.clear();
    }
}
