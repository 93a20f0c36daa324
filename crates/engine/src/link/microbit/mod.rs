//! [`MicrobitBackend`]: the robots behind a micro:bit relay on a USB serial port (seed
//! sec. 4.1, Fig. 4), speaking `docs/protocol.md`.
//!
//! Every frame the host sends waits for its reply (stop-and-wait): a timeout, a garbled
//! reply or a `BAD_FRAME` error makes the host send the same frame again with the same seq
//! (the relay and emulator treat repeats as idempotent), until [`MicrobitOptions::reply_budget`]
//! has passed without an answer. Then the link counts as lost: the backend closes the port,
//! reopens it (by path, or by USB id for [`PortChoice::Auto`]) and pings; if that fails too
//! the call returns [`BackendError::LinkLost`] with the reason. So a dead link is reported
//! within `reply_budget + reconnect_attempts * (reconnect_wait + reply_budget)`.
//!
//! Held motor commands are sent again every [`MicrobitOptions::refresh`], because the
//! robots stop by themselves when no command came for 300 ms. Poses come from a
//! [`PoseSource`](crate::robot::PoseSource): by default the relay's telemetry feed ([`TelemetryFeed`], which only the
//! emulator fills; a camera tracker is the lab's source).
//!
//! Stopping: [`Backend::stop_all`], `Drop` (also during a panic's unwinding) and
//! [`emergency_stop`], which is async-signal-safe; [`install_signal_stop`] wires it to
//! SIGINT, SIGTERM, SIGHUP and panics.

mod cars;
mod check;
mod estop;
mod plausible;
mod ports;
mod ready;
mod telemetry;
mod transport;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::protocol::{self, LineReader, MAX_RADIO_BAND, MOTOR_MAX, Message, Rgb};
use crate::robot::{
    Backend, BackendError, LinkStatus, MotorCommand, Observation, Pose, PoseSource, TrackingStats,
};

use cars::CarBoard;
pub use cars::CarStatus;
pub use check::{MAX_WORLD_TIME_US, RESYNC_AFTER, TelemetryFault, TelemetryLimits};
pub use estop::{
    STOP_FRAME, emergency_stop, halt, halted, install_signal_stop, keep_running_on_signals,
};
pub use plausible::Plausibility;
pub use ports::{
    DEFAULT_BAUD, MICROBIT_PID, MICROBIT_VID, PortChoice, PortInfo, find_microbit, list_ports,
};
pub use ready::ReadyCheck;
pub use telemetry::TelemetryFeed;
use telemetry::TelemetryTable;

/// Settings of a [`MicrobitBackend`]. The defaults suit a real relay.
#[derive(Debug, Clone)]
pub struct MicrobitOptions {
    pub port: PortChoice,
    /// Default 115200.
    pub baud: u32,
    /// Wait this long for a reply before sending a frame again (default 60 ms).
    pub reply_timeout: Duration,
    /// Give up on a frame (link lost) after this long without its reply (default 400 ms).
    pub reply_budget: Duration,
    /// Ping this often while `advance` waits (default 200 ms): heartbeat and round-trip time.
    pub heartbeat: Duration,
    /// Send held motor commands again this often (default 100 ms; robots stop after 300 ms).
    pub refresh: Duration,
    /// Reopen attempts after the link is lost (default 2), each after `reconnect_wait`.
    pub reconnect_attempts: u32,
    pub reconnect_wait: Duration,
    /// Emulator only: `advance(dt)` sends `T,dt` and the emulated world moves by exactly dt
    /// (no real waiting); see `docs/protocol.md`.
    pub lockstep: bool,
    /// Telemetry older than this is refused by the [`TelemetryFeed`] (default 1 s).
    pub max_pose_age: Duration,
    /// The radio group the experiment expects (`[robot] radio_group`); `open` fails if the
    /// relay's firmware reports another. `None`: accept any.
    pub radio_group: Option<u8>,
    /// The radio band relay and cars use (`[robot] radio_band`, 0..=83, 2400 + band MHz);
    /// `open` moves the relay there (`F`) when its pong reports another. Default
    /// [`crate::link::DEFAULT_RADIO_BAND`].
    pub radio_band: u8,
    /// What telemetry is believed (see [`TelemetryLimits`]); the map size is the
    /// experiment's to fill in.
    pub telemetry_limits: TelemetryLimits,
    /// Compare every pose with the commanded motion ([`Plausibility`]); `None`: off.
    pub plausibility: Option<Plausibility>,
}

impl MicrobitOptions {
    pub fn new(port: PortChoice) -> Self {
        MicrobitOptions {
            port,
            baud: DEFAULT_BAUD,
            reply_timeout: Duration::from_millis(60),
            reply_budget: Duration::from_millis(400),
            heartbeat: Duration::from_millis(200),
            refresh: Duration::from_millis(100),
            reconnect_attempts: 2,
            reconnect_wait: Duration::from_millis(200),
            lockstep: false,
            max_pose_age: Duration::from_secs(1),
            radio_group: None,
            radio_band: crate::link::DEFAULT_RADIO_BAND,
            telemetry_limits: TelemetryLimits::default(),
            plausibility: None,
        }
    }

    pub fn path(path: impl Into<PathBuf>) -> Self {
        Self::new(PortChoice::Path(path.into()))
    }
}

/// Counters of a link, for the status bar and the tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinkStats {
    pub frames_sent: u64,
    /// Frames sent again (timeout, garbled reply or BAD_FRAME).
    pub retransmits: u64,
    pub timeouts: u64,
    pub replies: u64,
    /// Received lines that failed the checksum, syntax or length.
    pub bad_rx: u64,
    /// BAD_FRAME errors from the relay (our frame arrived garbled).
    pub naks: u64,
    pub telemetry: u64,
    pub reconnects: u64,
    pub rtt_last_ms: Option<f64>,
    /// Exponentially smoothed round-trip time (weight 1/8 per sample, as TCP).
    pub rtt_smoothed_ms: Option<f64>,
    pub rtt_max_ms: f64,
    pub rtt_samples: u64,
    /// Radio group, band and uptime from the relay's last pong.
    pub relay_radio_group: Option<u8>,
    pub relay_radio_band: Option<u8>,
    pub relay_uptime_ms: Option<u32>,
    /// Heartbeats (`H`) received from the cars.
    pub heartbeats: u64,
    /// Telemetry frames refused by the checks ([`TelemetryLimits`]): link faults, not
    /// poses.
    pub telemetry_faults: u64,
    /// Times the telemetry table started again after [`RESYNC_AFTER`] refusals in a row.
    pub telemetry_resyncs: u64,
    pub last_telemetry_fault: Option<TelemetryFault>,
}

impl LinkStats {
    fn rtt(&mut self, d: Duration) {
        let ms = d.as_secs_f64() * 1e3;
        self.rtt_last_ms = Some(ms);
        self.rtt_smoothed_ms = Some(self.rtt_smoothed_ms.map_or(ms, |s| s + (ms - s) / 8.0));
        self.rtt_max_ms = self.rtt_max_ms.max(ms);
        self.rtt_samples += 1;
    }
}

/// The micro:bit link as a [`Backend`]. See the module doc for the protocol and timing.
pub struct MicrobitBackend {
    opts: MicrobitOptions,
    port: Option<serialport::TTYPort>,
    path: PathBuf,
    reader: LineReader,
    seq: u16,
    held: Vec<Held>,
    last_ping: Instant,
    /// Real time: when the last `advance` ended, so the next one ends a period later
    /// (see [`Backend::advance`]).
    paced_until: Option<Instant>,
    table: Arc<Mutex<TelemetryTable>>,
    poses: Box<dyn PoseSource>,
    /// Poses come from the relay's telemetry (not a camera): a lockstep `T` is then
    /// complete only with every robot's telemetry, and a pose is a round trip old when
    /// the command it yields takes effect.
    telemetry_poses: bool,
    cars: CarBoard,
    stats: LinkStats,
    lost: Option<String>,
    slot: Option<estop::StopSlot>,
    /// After the ready check: the cars 0..n watched for silence, and the limit.
    watch: Option<(usize, Duration)>,
    /// Lockstep: world time advanced so far, s.
    world_s: f64,
    pose_check: Option<plausible::PoseCheck>,
}

impl MicrobitBackend {
    /// Open the port and ping the relay. Poses come from the relay's telemetry; use
    /// [`MicrobitBackend::with_pose_source`] for a camera.
    pub fn open(opts: MicrobitOptions) -> Result<Self, BackendError> {
        let table = Arc::new(Mutex::new(TelemetryTable::default()));
        let feed = TelemetryFeed {
            table: table.clone(),
            max_age: opts.max_pose_age,
        };
        let mut b = MicrobitBackend {
            path: PathBuf::new(),
            port: None,
            reader: LineReader::new(),
            seq: 0,
            held: Vec::new(),
            last_ping: Instant::now(),
            paced_until: None,
            table,
            poses: Box::new(feed),
            telemetry_poses: true,
            cars: CarBoard::default(),
            stats: LinkStats::default(),
            lost: None,
            slot: None,
            watch: None,
            world_s: 0.0,
            pose_check: opts.plausibility.clone().map(plausible::PoseCheck::new),
            opts,
        };
        b.connect()?;
        b.ping().map_err(|e| {
            BackendError::LinkLost(format!(
                "relay on {} does not answer: {e}",
                b.path.display()
            ))
        })?;
        if let (Some(want), Some(got)) = (b.opts.radio_group, b.stats.relay_radio_group)
            && want != got
        {
            return Err(BackendError::Other(format!(
                "the relay on {} uses radio group {got} but the experiment says {want}: \
                 set RADIO_GROUP = {want} in firmware/microbit/relay/main.ts and robot/main.ts, \
                 rebuild (firmware/microbit/build.sh) and reflash, or change radio_group",
                b.path.display()
            )));
        }
        if b.stats.relay_radio_band != Some(b.opts.radio_band) {
            let band = b.opts.radio_band;
            b.set_radio_band(band)?;
        }
        Ok(b)
    }

    /// Whether the other end advances its world only on `T` frames (`amrlab emulate
    /// --lockstep`): asked with a `T` of 0 µs, which such an emulator answers without
    /// advancing and anything else refuses (a real relay, an emulator in real time). So
    /// a host can take up the emulator's mode instead of waiting for telemetry that a
    /// lockstep emulator sends only when asked.
    pub fn is_lockstep_emulator(&mut self) -> Result<bool, BackendError> {
        // The ack is the answer: a camera-filming emulator sends no `D` with it.
        let telemetry = std::mem::replace(&mut self.telemetry_poses, false);
        let answer = self.exchange(Message::Tick { dt_us: 0 });
        self.telemetry_poses = telemetry;
        match answer {
            Ok(()) => Ok(true),
            Err(Err(BackendError::Other(_))) => Ok(false),
            Err(Err(e)) => Err(e),
            Err(Ok(transport::LinkFail(reason))) => Err(BackendError::LinkLost(reason)),
        }
    }

    /// Take poses from `source` instead of the relay's telemetry (a lockstep `T` then
    /// waits for its ack only).
    pub fn with_pose_source(mut self, source: Box<dyn PoseSource>) -> Self {
        self.poses = source;
        self.telemetry_poses = false;
        self
    }

    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    pub fn port_path(&self) -> &Path {
        &self.path
    }

    /// Ping the relay; returns the round-trip time.
    pub fn ping(&mut self) -> Result<Duration, BackendError> {
        let t0 = Instant::now();
        self.request(Message::Ping)?;
        self.last_ping = Instant::now();
        Ok(t0.elapsed())
    }

    /// Set both of robot `robot`'s marker LEDs to one colour.
    pub fn set_led(&mut self, robot: u8, r: u8, g: u8, b: u8) -> Result<(), BackendError> {
        self.request(Message::Led { robot, r, g, b })
    }

    /// Light robot `robot`'s front marker LED (LED 0 of its chain) and rear one (LED 1)
    /// in two colours, so a camera sees its heading (`C` frame).
    pub fn set_markers(&mut self, robot: u8, front: Rgb, rear: Rgb) -> Result<(), BackendError> {
        self.request(Message::Markers { robot, front, rear })
    }

    /// Move relay and cars to radio band `band` (0..=83): the relay tells the cars on the
    /// old band, then follows (docs/protocol.md, "Radio band").
    pub fn set_radio_band(&mut self, band: u8) -> Result<(), BackendError> {
        if band > MAX_RADIO_BAND {
            return Err(BackendError::Other(format!(
                "radio band {band} does not exist: the micro:bit tunes bands 0..={MAX_RADIO_BAND} (2400 + band MHz)"
            )));
        }
        self.request(Message::Band { band }).map_err(|e| match e {
            BackendError::Other(m) if m.contains("unknown frame type") => BackendError::Other(format!(
                "{m}: the relay's firmware is older than this amrlab; flash relay.hex and robot.hex \
                 from `amrlab firmware --out DIR`"
            )),
            e => e,
        })?;
        self.stats.relay_radio_band = Some(band);
        Ok(())
    }

    /// Every car heard from (heartbeats) or commanded, by id: what each last carried out,
    /// how long ago it spoke.
    pub fn cars(&self) -> Vec<CarStatus> {
        self.cars.status(Instant::now())
    }

    /// Send robot `c`'s motor frame and remember its seq for [`MicrobitBackend::cars`].
    fn send_motors(&mut self, c: MotorCommand) -> Result<(), BackendError> {
        self.request(motors(c))?;
        self.cars.commanded(c.robot, self.seq);
        Ok(())
    }
}

/// A motor command the robot holds until replaced, and when it was last sent: robots stop
/// by themselves after 300 ms without one, so each is sent again every `refresh`.
#[derive(Debug, Clone, Copy)]
struct Held {
    cmd: MotorCommand,
    sent_at: Instant,
    /// Lockstep: world time advanced since it was sent (the emulator's watchdog counts
    /// world time there, so the refresh does too).
    lock_since_s: f64,
}

fn motors(c: MotorCommand) -> Message {
    Message::Motors {
        robot: c.robot,
        left: c.left,
        right: c.right,
    }
}

impl Backend for MicrobitBackend {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        self.check_silence()?;
        let obs = self.observe_poses()?;
        let held = &self.held;
        let checked = match self.pose_check.as_mut() {
            Some(c) => c.observe(&obs, &|k| {
                held.iter()
                    .find(|h| usize::from(h.cmd.robot) == k)
                    .map(|h| h.cmd)
            }),
            None => Ok(()),
        };
        if let Err(e) = checked {
            self.pose_check = None;
            self.stop_all();
            return Err(e);
        }
        Ok(obs)
    }

    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        for c in cmds {
            if c.left.abs() > MOTOR_MAX || c.right.abs() > MOTOR_MAX {
                return Err(BackendError::Other(format!(
                    "motor command out of range for robot {}: ({}, {}) not in -255..=255",
                    c.robot, c.left, c.right
                )));
            }
            let scale = self.poses.speed_scale(usize::from(c.robot));
            let c = &MotorCommand {
                left: (f64::from(c.left) * scale).round() as i16,
                right: (f64::from(c.right) * scale).round() as i16,
                ..*c
            };
            self.send_motors(*c)?;
            self.poses.commanded(std::slice::from_ref(c));
            let fresh = Held {
                cmd: *c,
                sent_at: Instant::now(),
                lock_since_s: 0.0,
            };
            match self.held.iter_mut().find(|h| h.cmd.robot == c.robot) {
                Some(h) => *h = fresh,
                None => self.held.push(fresh),
            }
        }
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        let dt = Duration::from_secs_f64(dt_s.max(0.0));
        if self.opts.lockstep {
            self.refresh_due()?;
            let dt_us = (dt_s.max(0.0) * 1e6).round().min(u32::MAX as f64) as u32;
            self.table
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .requested(dt_us as f64 * 1e-6);
            self.request(Message::Tick { dt_us })?;
            self.world_s += dt_us as f64 * 1e-6;
            for h in &mut self.held {
                h.lock_since_s += dt_us as f64 * 1e-6;
            }
            return self.check_silence();
        }
        // Ticks keep to their period: the time the tick's own frames waited for their
        // acks (about one round trip each on a slow link) is part of it, not added to it.
        // A tick already late ends now; the first of a run (the last ended long ago)
        // waits a whole dt.
        let now = Instant::now();
        let end = match self.paced_until {
            Some(prev) if now.duration_since(prev) < Duration::from_secs(1) => (prev + dt).max(now),
            _ => now + dt,
        };
        self.paced_until = Some(end);
        loop {
            self.check_silence()?;
            self.refresh_due()?;
            if self.last_ping.elapsed() >= self.opts.heartbeat {
                self.ping()?;
            }
            let now = Instant::now();
            if now >= end {
                return Ok(());
            }
            let next = self
                .held
                .iter()
                .map(|h| h.sent_at + self.opts.refresh)
                .fold(self.last_ping + self.opts.heartbeat, Instant::min);
            self.service(
                end.min(next)
                    .saturating_duration_since(now)
                    .max(Duration::from_millis(1)),
            )?;
        }
    }

    fn stop_all(&mut self) {
        self.forget_held();
        if self.port.is_some() && self.lost.is_none() {
            let _ = self.exchange(Message::StopAll);
        } else {
            // Best effort on a link we gave up on: the robots' watchdogs stop them anyway.
            if let Some(p) = self.port.as_mut() {
                let _ = estop::guarded_write(p, &STOP_FRAME, true);
            }
        }
    }

    /// One `W` frame per robot (emulator only: a real relay refuses with `E,5`, which
    /// comes back as [`BackendError::Other`]). Afterwards the robots stand still and the
    /// telemetry from before is forgotten, so the next observation shows the new poses.
    fn place(&mut self, poses: &[Pose]) -> Result<(), BackendError> {
        if poses.len() > 255 {
            return Err(BackendError::Other(format!(
                "cannot place {} robots: the protocol numbers at most 255",
                poses.len()
            )));
        }
        for (k, p) in poses.iter().enumerate() {
            let (x_um, y_um, heading_urad) = protocol::quantise_pose(p);
            self.request(Message::Place {
                robot: k as u8,
                x_um,
                y_um,
                heading_urad,
            })?;
        }
        self.held.clear();
        if let Some(c) = self.pose_check.as_mut() {
            c.reset();
        }
        *self.table.lock().unwrap_or_else(|p| p.into_inner()) = TelemetryTable::default();
        self.poses.placed()
    }

    fn tracking(&self) -> Option<TrackingStats> {
        self.poses.tracking()
    }

    /// With the relay's telemetry, the smoothed round-trip time: a telemetry frame's way
    /// here plus a motor frame's way out. Another pose source (a camera) has already
    /// carried its poses forward to the moment they are read, so only the way out is
    /// left: half the round trip. In lockstep the world stands still while frames travel: 0.
    fn latency_s(&self) -> f64 {
        if self.opts.lockstep {
            return 0.0;
        }
        let rtt_s = self.stats.rtt_smoothed_ms.map_or(0.0, |ms| ms * 1e-3);
        if self.telemetry_poses {
            rtt_s
        } else {
            rtt_s / 2.0
        }
    }

    fn status(&self) -> LinkStatus {
        LinkStatus {
            name: format!("microbit {}", self.path.display()),
            connected: self.port.is_some() && self.lost.is_none(),
            round_trip_ms: self.stats.rtt_smoothed_ms,
            frames_dropped: self.stats.retransmits + self.stats.bad_rx,
            cars: self.cars().iter().map(CarStatus::health).collect(),
        }
    }
}

impl MicrobitBackend {
    /// The pose source's observation, fetched as the mode needs.
    fn observe_poses(&mut self) -> Result<Observation, BackendError> {
        if self.opts.lockstep {
            if let Ok(o) = self.poses.poses() {
                return Ok(o);
            }
            self.request(Message::Tick { dt_us: 0 })?; // fetches every robot's telemetry
            return self.poses.poses();
        }
        self.service(Duration::ZERO)?;
        let end = Instant::now() + self.opts.reply_budget;
        loop {
            match self.poses.poses() {
                Ok(o) => return Ok(o),
                Err(e) if Instant::now() >= end => return Err(e),
                Err(_) => {
                    self.ping()?; // tells the emulator a host listens
                    self.service(Duration::from_millis(20))?;
                }
            }
        }
    }
}

impl Drop for MicrobitBackend {
    fn drop(&mut self) {
        self.stop_all();
        self.disconnect();
    }
}
