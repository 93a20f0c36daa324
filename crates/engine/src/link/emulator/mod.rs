//! An emulated micro:bit relay and its robots behind a pseudo-terminal (`amrlab emulate`).
//!
//! The emulator opens a pty, points a symlink (the `--link PATH`) at its slave side and
//! speaks the relay's side of `docs/protocol.md` on the master side. The robots it drives
//! are any [`Backend`] (normally the simulated world): motor frames become
//! [`Backend::command`] calls and the world's poses go back as telemetry, standing in for
//! the camera of the lab (seed sec. 4.1).
//!
//! Two clocks:
//! - real time (default): the world advances by [`EmulatorOptions::step`] each `step` of
//!   wall-clock time and telemetry streams at [`EmulatorOptions::telemetry_hz`];
//! - lockstep (`--lockstep`): the world advances only when the host sends `T,dt_us`, which
//!   the emulator answers with every robot's telemetry and an ack. Runs are then as
//!   deterministic as the world and as fast as the link, which is what tests want.
//!
//! Like the robots' firmware, each robot stops when no valid motor frame for it came for
//! [`WATCHDOG`] (wall clock, in both modes, also after a hang-up). In both modes `W`
//! frames put a robot at a pose ([`Backend::place`]), so one emulated world serves every
//! run of an experiment. Faults ([`Faults`]) are drawn from a seeded generator: dropped
//! and corrupted frames in both directions, reply delay, and a disconnect after N frames
//! or seconds.

mod camera;
mod cars;
mod handle;
mod options;
mod output;
mod pty;
mod report;

use std::collections::VecDeque;
use std::io;
use std::os::fd::{AsRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rand::SeedableRng;

use super::protocol::{DecodeError, LineReader, Rgb};
use crate::Rng;
use crate::robot::{Backend, BackendError, MotorCommand};

pub use camera::{CameraOptions, CameraRealism, REALTIME_FPS};
pub use cars::HEARTBEAT;
pub use options::{EmulatedCars, EmulatorOptions, Faults, ROBOT_FIRMWARE_VERSION};
pub use report::{EmulatorReport, WatchdogStop};

/// A robot stops once no valid motor frame for it came for this long. 250 ms so that,
/// with the firmware's 20 ms loop and scheduling slack, motors are off within 300 ms.
pub const WATCHDOG: Duration = Duration::from_millis(250);

#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    #[error("{0}")]
    Options(String),
    #[error("cannot open a pseudo-terminal: {0}")]
    Pty(io::Error),
    #[error("cannot create the link {path}: {source}")]
    Link { path: PathBuf, source: io::Error },
    #[error("pseudo-terminal I/O: {0}")]
    Io(io::Error),
    #[error("emulated world: {0}")]
    World(#[from] BackendError),
    #[error("emulated camera: {0}")]
    Camera(String),
}

/// An emulator whose pty and link exist; [`Emulator::run`] serves it.
pub struct Emulator {
    opts: EmulatorOptions,
    world: Box<dyn Backend>,
    master: Option<OwnedFd>,
    /// Held open so the master never sees a hang-up while the host reconnects.
    slave: Option<OwnedFd>,
    slave_path: PathBuf,
    robots: usize,
    held: Vec<MotorCommand>,
    last_cmd: Vec<Option<Instant>>,
    /// Lockstep: the world time (s) the host's `T` frames advanced, and each robot's last
    /// motor frame on that clock (see `cars`).
    lock_time_s: f64,
    last_cmd_lock: Vec<f64>,
    /// Per robot: host seq of the last motion frame applied (for heartbeats).
    applied_seq: Vec<u16>,
    /// Marker frames lost on purpose so far ([`EmulatedCars::lost_marker_frames`]).
    markers_lost: u32,
    /// Where lying telemetry froze car 0 ([`Faults::freeze_pose_after_s`]).
    frozen_pose: Option<crate::robot::Pose>,
    next_beat: Instant,
    next_beat_lock_s: f64,
    last_tick_seq: Option<u16>,
    out_seq: u16,
    rng: Rng,
    started: Instant,
    last_host_frame: Option<Instant>,
    /// Frames waiting for their delay, with their release time.
    delayed: VecDeque<(Instant, Vec<u8>)>,
    pending: Vec<u8>,
    silent: bool,
    /// `--camera-dir`: films the world instead of sending telemetry.
    camera: Option<camera::CameraWriter>,
    report: EmulatorReport,
}

/// Open a pty, create the link and serve `world` until `opts.stop` is set.
/// This is the body of `amrlab emulate --link PATH`.
pub fn run_emulator(
    opts: EmulatorOptions,
    world: Box<dyn Backend>,
) -> Result<EmulatorReport, EmulatorError> {
    Emulator::start(opts, world)?.run()
}

impl Emulator {
    /// Open the pty and create the link; the host may open the link as soon as this returns.
    pub fn start(
        opts: EmulatorOptions,
        mut world: Box<dyn Backend>,
    ) -> Result<Self, EmulatorError> {
        opts.validate().map_err(EmulatorError::Options)?;
        let (master, slave, slave_path) = pty::open_pty().map_err(EmulatorError::Pty)?;
        pty::make_link(&slave_path, &opts.link).map_err(|source| EmulatorError::Link {
            path: opts.link.clone(),
            source,
        })?;
        let robots = world.observe()?.poses.len().min(255);
        let held: Vec<MotorCommand> = (0..robots)
            .map(|k| MotorCommand {
                robot: k as u8,
                left: 0,
                right: 0,
            })
            .collect();
        world.command(&held)?;
        let rng = Rng::seed_from_u64(opts.faults.seed);
        let camera = opts
            .camera
            .clone()
            .map(camera::CameraWriter::new)
            .transpose()?;
        Ok(Emulator {
            camera,
            report: EmulatorReport {
                markers: vec![[Rgb::default(); 2]; robots],
                radio_band: crate::link::DEFAULT_RADIO_BAND,
                ..Default::default()
            },
            opts,
            world,
            master: Some(master),
            slave: Some(slave),
            slave_path,
            robots,
            held,
            last_cmd: vec![None; robots],
            lock_time_s: 0.0,
            last_cmd_lock: vec![0.0; robots],
            applied_seq: vec![0; robots],
            markers_lost: 0,
            frozen_pose: None,
            next_beat: Instant::now(),
            next_beat_lock_s: 0.0,
            last_tick_seq: None,
            out_seq: 0,
            rng,
            started: Instant::now(),
            last_host_frame: None,
            delayed: VecDeque::new(),
            pending: Vec::new(),
            silent: false,
        })
    }

    /// The pty's slave device (the link points here).
    pub fn device(&self) -> &Path {
        &self.slave_path
    }

    pub fn stop_handle(&self) -> Arc<AtomicBool> {
        self.opts.stop.clone()
    }

    /// Serve the host until the stop flag is set; then stop the world and remove the link.
    pub fn run(mut self) -> Result<EmulatorReport, EmulatorError> {
        let result = self.serve();
        self.world.stop_all();
        self.close();
        result.map(|()| std::mem::take(&mut self.report))
    }

    fn serve(&mut self) -> Result<(), EmulatorError> {
        let mut reader = LineReader::new();
        let mut buf = [0u8; 1024];
        let step = self.opts.step.max(Duration::from_millis(1));
        let tele_every = Duration::from_secs_f64(1.0 / self.opts.telemetry_hz.clamp(0.1, 1000.0));
        let mut next_step = Instant::now() + step;
        let mut next_tele = Instant::now();
        while !self.opts.stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            self.check_disconnect(now);
            self.release_delayed(now);
            self.flush()?;
            let Some(master) = self.master.as_ref().map(|m| m.as_raw_fd()) else {
                // Hung up: the cars keep their own watchdogs.
                self.watchdog(now)?;
                std::thread::sleep(Duration::from_millis(5));
                continue;
            };
            let mut pfd = libc::pollfd {
                fd: master,
                events: libc::POLLIN
                    | if self.pending.is_empty() {
                        0
                    } else {
                        libc::POLLOUT
                    },
                revents: 0,
            };
            // SAFETY: one valid pollfd for the duration of the call.
            unsafe { libc::poll(&mut pfd, 1, 2) };
            if pfd.revents & libc::POLLIN != 0 {
                // SAFETY: buf is valid for buf.len() bytes.
                let n = unsafe { libc::read(master, buf.as_mut_ptr().cast(), buf.len()) };
                if n > 0 {
                    let mut lines: Vec<Vec<u8>> = Vec::new();
                    let mut too_long = 0;
                    reader.feed_raw(&buf[..n as usize], |l| match l {
                        Ok(l) => lines.push(l.to_vec()),
                        Err(_) => too_long += 1,
                    });
                    for _ in 0..too_long {
                        self.report.lines_in += 1;
                        self.on_line_result(Err(DecodeError::TooLong), Instant::now())?;
                    }
                    for line in lines {
                        self.on_raw_line(&line)?;
                    }
                }
            }
            let now = Instant::now();
            if !self.opts.lockstep || self.silent {
                // In lockstep the cars count world time while the link lives (see
                // `cars`); once it is cut, their own clocks are all that is left.
                self.watchdog(now)?;
            }
            if !self.opts.lockstep {
                if now >= next_step {
                    let mut steps = 0;
                    while now >= next_step && steps < 10 {
                        self.world.advance(step.as_secs_f64())?;
                        next_step += step;
                        steps += 1;
                    }
                    if now >= next_step {
                        next_step = now + step; // fell far behind (loaded machine): skip
                    }
                }
                let host_active = self
                    .last_host_frame
                    .is_some_and(|t| now.duration_since(t) < Duration::from_secs(1));
                if now >= next_tele {
                    next_tele = now + tele_every;
                    if host_active && !self.silent {
                        self.out_seq = self.out_seq.wrapping_add(1);
                        self.send_telemetry(self.out_seq)?;
                    }
                }
                if host_active && !self.silent {
                    self.realtime_frame(now)?;
                }
                if host_active && !self.silent {
                    self.realtime_heartbeats(now);
                }
            }
        }
        Ok(())
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.close();
    }
}
