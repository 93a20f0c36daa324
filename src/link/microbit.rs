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
//! [`PoseSource`]: by default the relay's telemetry feed ([`TelemetryFeed`], which only the
//! emulator fills; a camera tracker is the lab's source).
//!
//! Stopping: [`Backend::stop_all`], `Drop` (also during a panic's unwinding) and
//! [`emergency_stop`], which is async-signal-safe; [`install_signal_stop`] wires it to
//! SIGINT, SIGTERM, SIGHUP and panics.

use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serialport::SerialPort;

use super::protocol::{self, ErrorCode, Frame, LineReader, MOTOR_MAX, Message, Telemetry};
use crate::robot::{Backend, BackendError, LinkStatus, MotorCommand, Observation, Pose};

/// USB vendor id of the micro:bit's interface chip (ARM mbed / DAPLink).
pub const MICROBIT_VID: u16 = 0x0D28;
/// USB product id of the micro:bit's DAPLink CMSIS-DAP interface.
pub const MICROBIT_PID: u16 = 0x0204;
/// The micro:bit's USB serial speed.
pub const DEFAULT_BAUD: u32 = 115_200;

/// One serial port, for `amrlab ports`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortInfo {
    pub path: String,
    /// USB VID:PID is 0D28:0204.
    pub is_microbit: bool,
    /// "USB 0d28:0204 ARM BBC micro:bit CMSIS-DAP", "PCI", ...
    pub description: String,
}

impl std::fmt::Display for PortInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mark = if self.is_microbit { "micro:bit" } else { "" };
        write!(f, "{:<20} {:<10} {}", self.path, mark, self.description)
    }
}

/// Every serial port of the machine, micro:bits first. USB ids come from sysfs (no libudev).
pub fn list_ports() -> Vec<PortInfo> {
    #[cfg(target_os = "linux")]
    if !Path::new("/sys/class/tty").is_dir() {
        return Vec::new(); // serialport panics without it (containers)
    }
    let ports = serialport::available_ports().unwrap_or_default();
    let mut rows: Vec<PortInfo> = ports.into_iter().map(port_info).collect();
    rows.sort_by(|a, b| b.is_microbit.cmp(&a.is_microbit).then(a.path.cmp(&b.path)));
    rows
}

fn port_info(p: serialport::SerialPortInfo) -> PortInfo {
    use serialport::SerialPortType::*;
    let (is_microbit, description) = match &p.port_type {
        UsbPort(u) => {
            let mut d = format!("USB {:04x}:{:04x}", u.vid, u.pid);
            for s in [&u.manufacturer, &u.product].into_iter().flatten() {
                d.push(' ');
                d.push_str(s);
            }
            if let Some(s) = &u.serial_number {
                d.push_str(&format!(" (serial {s})"));
            }
            (u.vid == MICROBIT_VID && u.pid == MICROBIT_PID, d)
        }
        PciPort => (false, "PCI".into()),
        BluetoothPort => (false, "Bluetooth".into()),
        Unknown => (false, "serial".into()),
    };
    PortInfo {
        path: p.port_name,
        is_microbit,
        description,
    }
}

/// The path of the first micro:bit found by USB id.
pub fn find_microbit() -> Result<PathBuf, BackendError> {
    list_ports()
        .into_iter()
        .find(|p| p.is_microbit)
        .map(|p| PathBuf::from(p.path))
        .ok_or_else(|| {
            BackendError::Other(format!(
                "no micro:bit found (USB {MICROBIT_VID:04x}:{MICROBIT_PID:04x}); plug it in or give --port PATH"
            ))
        })
}

/// Which port to open.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PortChoice {
    Path(PathBuf),
    /// The first micro:bit by USB id, looked up again on every reconnect.
    Auto,
}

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
        }
    }

    pub fn path(path: impl Into<PathBuf>) -> Self {
        Self::new(PortChoice::Path(path.into()))
    }
}

/// Where the robots' poses come from (in the lab: a camera and a colour tracker).
pub trait PoseSource: Send {
    /// The latest poses, robot 0 first, with their clock.
    fn poses(&mut self) -> Result<Observation, BackendError>;
}

#[derive(Debug, Default)]
struct TelemetryTable {
    robots: usize,
    latest: Vec<Option<(Telemetry, Instant)>>,
}

impl TelemetryTable {
    fn store(&mut self, t: Telemetry) {
        let n = t.robots as usize;
        if n != self.robots {
            self.robots = n;
            self.latest.resize(n, None);
        }
        let slot = &mut self.latest[t.robot as usize];
        if slot.is_none_or(|(old, _)| old.time_us <= t.time_us) {
            *slot = Some((t, Instant::now()));
        }
    }
}

/// The relay's telemetry (`D` frames) as a [`PoseSource`]: the emulator's pose feed.
/// Clones share the table the backend fills.
#[derive(Debug, Clone)]
pub struct TelemetryFeed {
    table: Arc<Mutex<TelemetryTable>>,
    max_age: Duration,
}

impl PoseSource for TelemetryFeed {
    fn poses(&mut self) -> Result<Observation, BackendError> {
        let table = self.table.lock().unwrap_or_else(|p| p.into_inner());
        if table.robots == 0 {
            return Err(BackendError::Other("no telemetry received yet".into()));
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
    /// Radio group and uptime from the relay's last pong.
    pub relay_radio_group: Option<u8>,
    pub relay_uptime_ms: Option<u32>,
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

/// A reason the link failed, before any reconnect.
struct LinkFail(String);

/// The micro:bit link as a [`Backend`]. See the module doc for the protocol and timing.
pub struct MicrobitBackend {
    opts: MicrobitOptions,
    port: Option<serialport::TTYPort>,
    path: PathBuf,
    reader: LineReader,
    seq: u16,
    held: Vec<MotorCommand>,
    last_refresh: Instant,
    last_ping: Instant,
    table: Arc<Mutex<TelemetryTable>>,
    poses: Box<dyn PoseSource>,
    stats: LinkStats,
    lost: Option<String>,
    slot: Option<usize>,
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
            last_refresh: Instant::now(),
            last_ping: Instant::now(),
            table,
            poses: Box::new(feed),
            stats: LinkStats::default(),
            lost: None,
            slot: None,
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
                 set RADIO_GROUP = {want} in firmware/microbit/relay.ts and robot.ts and reflash, \
                 or change radio_group",
                b.path.display()
            )));
        }
        Ok(b)
    }

    /// Take poses from `source` instead of the relay's telemetry.
    pub fn with_pose_source(mut self, source: Box<dyn PoseSource>) -> Self {
        self.poses = source;
        self
    }

    /// A handle on the relay's telemetry (the default pose source).
    pub fn telemetry_feed(&self) -> TelemetryFeed {
        TelemetryFeed {
            table: self.table.clone(),
            max_age: self.opts.max_pose_age,
        }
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

    /// Set robot `robot`'s marker LED colour.
    pub fn set_led(&mut self, robot: u8, r: u8, g: u8, b: u8) -> Result<(), BackendError> {
        self.request(Message::Led { robot, r, g, b })
    }

    fn connect(&mut self) -> Result<(), BackendError> {
        self.disconnect();
        let path = match &self.opts.port {
            PortChoice::Path(p) => p.clone(),
            PortChoice::Auto => find_microbit()?,
        };
        let port = serialport::new(path.to_string_lossy(), self.opts.baud)
            .timeout(Duration::from_millis(5))
            .open_native()
            .map_err(|e| BackendError::LinkLost(format!("cannot open {}: {e}", path.display())))?;
        // Bytes of a previous session are noise now.
        let _ = port.clear(serialport::ClearBuffer::All);
        self.slot = register_fd(port.as_raw_fd());
        self.port = Some(port);
        self.path = path;
        self.reader.clear();
        Ok(())
    }

    fn disconnect(&mut self) {
        if let Some(slot) = self.slot.take() {
            unregister_fd(slot);
        }
        self.port = None;
    }

    fn next_seq(&mut self) -> u16 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    /// Send `msg` reliably; on link failure reconnect once and try again.
    fn request(&mut self, msg: Message) -> Result<(), BackendError> {
        if let Some(reason) = &self.lost {
            // A later call may find the link back (relay replugged).
            let reason = reason.clone();
            self.reconnect(&reason)?;
        }
        match self.exchange(msg) {
            Ok(()) => Ok(()),
            Err(Ok(LinkFail(reason))) => {
                self.reconnect(&reason)?;
                self.exchange(msg).map_err(|e| match e {
                    Ok(LinkFail(r)) => self.lose(r),
                    Err(e) => e,
                })
            }
            Err(Err(e)) => Err(e),
        }
    }

    fn lose(&mut self, reason: String) -> BackendError {
        self.disconnect();
        self.lost = Some(reason.clone());
        BackendError::LinkLost(reason)
    }

    fn reconnect(&mut self, reason: &str) -> Result<(), BackendError> {
        let mut last = String::new();
        for _ in 0..self.opts.reconnect_attempts {
            std::thread::sleep(self.opts.reconnect_wait);
            self.stats.reconnects += 1;
            match self.connect() {
                Ok(()) => match self.exchange(Message::Ping) {
                    Ok(()) => {
                        self.lost = None;
                        // The robots stopped meanwhile: give them their commands again.
                        for c in self.held.clone() {
                            let _ = self.exchange(motors(c));
                        }
                        return Ok(());
                    }
                    Err(Ok(LinkFail(r))) => last = r,
                    Err(Err(e)) => last = e.to_string(),
                },
                Err(e) => last = e.to_string(),
            }
        }
        let msg = if self.opts.reconnect_attempts == 0 {
            reason.to_string()
        } else {
            format!(
                "{reason}; {} reconnect attempt(s) failed: {last}",
                self.opts.reconnect_attempts
            )
        };
        Err(self.lose(msg))
    }

    /// One stop-and-wait exchange. `Err(Ok(_))` is a link failure (reconnect may help),
    /// `Err(Err(_))` a refusal by the relay (it will not help).
    fn exchange(&mut self, msg: Message) -> Result<(), Result<LinkFail, BackendError>> {
        let seq = self.next_seq();
        let bytes = Frame::new(seq, msg).encode();
        let is_tick = matches!(msg, Message::Tick { .. });
        let start = Instant::now();
        let mut sends = 0u32;
        let mut got = Vec::<bool>::new();
        let mut acked = false;
        'send: loop {
            let elapsed = start.elapsed();
            if elapsed >= self.opts.reply_budget && sends > 0 {
                return Err(Ok(LinkFail(format!(
                    "no reply from the relay on {} to '{}' (seq {seq}) in {} ms ({sends} tries)",
                    self.path.display(),
                    msg.letter() as char,
                    elapsed.as_millis()
                ))));
            }
            if sends > 0 {
                self.stats.retransmits += 1;
            }
            sends += 1;
            let sent_at = Instant::now();
            self.write(&bytes).map_err(Ok)?;
            self.stats.frames_sent += 1;
            let deadline = (sent_at + self.opts.reply_timeout).min(start + self.opts.reply_budget);
            loop {
                let now = Instant::now();
                if now >= deadline {
                    self.stats.timeouts += 1;
                    continue 'send;
                }
                let mut events = Vec::new();
                self.read_some(deadline - now, &mut events).map_err(Ok)?;
                let mut resend = false;
                for ev in events {
                    match ev {
                        Err(_) => resend = true,
                        Ok(f) => match f.msg {
                            Message::Telemetry(t) if is_tick && f.seq == seq => {
                                if got.len() != t.robots as usize {
                                    got = vec![false; t.robots as usize];
                                }
                                got[t.robot as usize] = true;
                            }
                            Message::Pong {
                                uptime_ms,
                                radio_group,
                            } if f.seq == seq => {
                                self.stats.relay_uptime_ms = Some(uptime_ms);
                                self.stats.relay_radio_group = Some(radio_group);
                                self.stats.replies += 1;
                                self.stats.rtt(sent_at.elapsed());
                                acked = true;
                            }
                            Message::Ack if f.seq == seq => {
                                self.stats.replies += 1;
                                self.stats.rtt(sent_at.elapsed());
                                acked = true;
                            }
                            Message::Error { code } if code == ErrorCode::BAD_FRAME => {
                                self.stats.naks += 1;
                                resend = true;
                            }
                            Message::Error { code } if f.seq == seq => {
                                return Err(Err(BackendError::Other(format!(
                                    "the relay refused '{}' (seq {seq}): {code}",
                                    msg.letter() as char
                                ))));
                            }
                            _ => {}
                        },
                    }
                }
                if acked {
                    if !is_tick || (!got.is_empty() && got.iter().all(|&g| g)) {
                        return Ok(());
                    }
                    acked = false; // telemetry incomplete: ask again
                    resend = true;
                }
                if resend {
                    continue 'send;
                }
            }
        }
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), LinkFail> {
        let path = self.path.display().to_string();
        let port = self
            .port
            .as_mut()
            .ok_or_else(|| LinkFail(format!("port {path} is closed")))?;
        port.write_all(bytes)
            .map_err(|e| LinkFail(format!("write to {path} failed: {e}")))
    }

    /// Read what arrives within `wait` (at least one poll), decode it, store telemetry.
    fn read_some(
        &mut self,
        wait: Duration,
        events: &mut Vec<Result<Frame, protocol::DecodeError>>,
    ) -> Result<(), LinkFail> {
        let path = self.path.display().to_string();
        let port = self
            .port
            .as_mut()
            .ok_or_else(|| LinkFail(format!("port {path} is closed")))?;
        let _ = port.set_timeout(wait.max(Duration::from_millis(1)));
        let mut buf = [0u8; 512];
        let n = match port.read(&mut buf) {
            Ok(0) => return Err(LinkFail(format!("{path} hung up"))),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => return Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => return Ok(()),
            Err(e) => return Err(LinkFail(format!("read from {path} failed: {e}"))),
        };
        let stats = &mut self.stats;
        let mut table = self.table.lock().unwrap_or_else(|p| p.into_inner());
        self.reader.feed(&buf[..n], |r| {
            match &r {
                Ok(Frame {
                    msg: Message::Telemetry(t),
                    ..
                }) => {
                    stats.telemetry += 1;
                    table.store(*t);
                }
                Err(_) => stats.bad_rx += 1,
                _ => {}
            }
            events.push(r);
        });
        Ok(())
    }

    /// Read and store whatever arrives for `wait` (telemetry), no request outstanding.
    fn service(&mut self, wait: Duration) -> Result<(), BackendError> {
        let end = Instant::now() + wait;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            let mut events = Vec::new();
            if let Err(LinkFail(r)) = self.read_some(left, &mut events) {
                self.reconnect(&r)?;
            }
            if Instant::now() >= end {
                return Ok(());
            }
        }
    }

    fn refresh_due(&mut self) -> Result<(), BackendError> {
        if self.last_refresh.elapsed() >= self.opts.refresh {
            for c in self.held.clone() {
                self.request(motors(c))?;
            }
            self.last_refresh = Instant::now();
        }
        Ok(())
    }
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

    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        for c in cmds {
            if c.left.abs() > MOTOR_MAX || c.right.abs() > MOTOR_MAX {
                return Err(BackendError::Other(format!(
                    "motor command out of range for robot {}: ({}, {}) not in -255..=255",
                    c.robot, c.left, c.right
                )));
            }
            self.request(motors(*c))?;
            match self.held.iter_mut().find(|h| h.robot == c.robot) {
                Some(h) => *h = *c,
                None => self.held.push(*c),
            }
        }
        self.last_refresh = Instant::now();
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        let dt = Duration::from_secs_f64(dt_s.max(0.0));
        if self.opts.lockstep {
            self.refresh_due()?;
            let dt_us = (dt_s.max(0.0) * 1e6).round().min(u32::MAX as f64) as u32;
            return self.request(Message::Tick { dt_us });
        }
        let end = Instant::now() + dt;
        loop {
            self.refresh_due()?;
            if self.last_ping.elapsed() >= self.opts.heartbeat {
                self.ping()?;
            }
            let now = Instant::now();
            if now >= end {
                return Ok(());
            }
            let next =
                (self.last_refresh + self.opts.refresh).min(self.last_ping + self.opts.heartbeat);
            self.service(
                end.min(next)
                    .saturating_duration_since(now)
                    .max(Duration::from_millis(1)),
            )?;
        }
    }

    fn stop_all(&mut self) {
        for h in &mut self.held {
            h.left = 0;
            h.right = 0;
        }
        self.held.clear();
        if self.port.is_some() && self.lost.is_none() {
            let _ = self.exchange(Message::StopAll);
        } else {
            // Best effort on a link we gave up on: the robots' watchdogs stop them anyway.
            if let Some(p) = self.port.as_mut() {
                let _ = p.write_all(&STOP_FRAME);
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
        *self.table.lock().unwrap_or_else(|p| p.into_inner()) = TelemetryTable::default();
        Ok(())
    }

    fn status(&self) -> LinkStatus {
        LinkStatus {
            name: format!("microbit {}", self.path.display()),
            connected: self.port.is_some() && self.lost.is_none(),
            round_trip_ms: self.stats.rtt_smoothed_ms,
            frames_dropped: self.stats.retransmits + self.stats.bad_rx,
        }
    }
}

impl Drop for MicrobitBackend {
    fn drop(&mut self) {
        self.stop_all();
        self.disconnect();
    }
}

// ---- Emergency stop (signal handlers) ----

const fn stop_frame() -> [u8; 10] {
    // "$0,S*XXXX\n" with the CRC of "0,S", computed at compile time.
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let crc = protocol::crc16(b"0,S");
    [
        b'$',
        b'0',
        b',',
        b'S',
        b'*',
        HEX[(crc >> 12) as usize & 15],
        HEX[(crc >> 8) as usize & 15],
        HEX[(crc >> 4) as usize & 15],
        HEX[crc as usize & 15],
        b'\n',
    ]
}

/// The stop-all frame [`emergency_stop`] writes (seq 0).
pub const STOP_FRAME: [u8; 10] = stop_frame();

static OPEN_PORTS: [AtomicI32; 8] = [const { AtomicI32::new(-1) }; 8];

fn register_fd(fd: i32) -> Option<usize> {
    OPEN_PORTS.iter().position(|s| {
        s.compare_exchange(-1, fd, Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
    })
}

fn unregister_fd(slot: usize) {
    OPEN_PORTS[slot].store(-1, Ordering::SeqCst);
}

/// Write a stop-all frame to every open micro:bit port. Async-signal-safe (atomics and
/// `write(2)` only), so a signal handler may call it; also fine from ordinary code.
pub fn emergency_stop() {
    for slot in &OPEN_PORTS {
        let fd = slot.load(Ordering::SeqCst);
        if fd >= 0 {
            // SAFETY: STOP_FRAME is a static buffer; a stale fd at worst fails with EBADF.
            unsafe { libc::write(fd, STOP_FRAME.as_ptr().cast(), STOP_FRAME.len()) };
        }
    }
}

extern "C" fn on_signal(sig: libc::c_int) {
    emergency_stop();
    // SAFETY: signal and raise are async-signal-safe; the default action then ends us.
    unsafe {
        libc::signal(sig, libc::SIG_DFL);
        libc::raise(sig);
    }
}

/// Stop every robot on SIGINT, SIGTERM and SIGHUP (then die of the signal as usual) and
/// on any panic (then run the previous panic hook). For headless runs; the console, whose
/// raw mode turns Ctrl-C into a key, calls [`Backend::stop_all`] on quit instead.
pub fn install_signal_stop() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: on_signal only calls async-signal-safe functions.
        unsafe {
            libc::signal(sig, on_signal as *const () as libc::sighandler_t);
        }
    }
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        emergency_stop();
        previous(info);
    }));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_microbits_by_usb_id() {
        let usb = |vid, pid| serialport::SerialPortInfo {
            port_name: "/dev/ttyACM0".into(),
            port_type: serialport::SerialPortType::UsbPort(serialport::UsbPortInfo {
                vid,
                pid,
                serial_number: Some("9904".into()),
                manufacturer: Some("ARM".into()),
                product: Some("BBC micro:bit CMSIS-DAP".into()),
            }),
        };
        let p = port_info(usb(0x0D28, 0x0204));
        assert!(p.is_microbit);
        assert_eq!(
            p.description,
            "USB 0d28:0204 ARM BBC micro:bit CMSIS-DAP (serial 9904)"
        );
        assert!(p.to_string().contains("micro:bit"));
        assert!(!port_info(usb(0x0403, 0x6001)).is_microbit);
    }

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
        table.lock().unwrap().store(t(0, 5));
        assert!(feed.poses().unwrap_err().to_string().contains("robot 1"));
        table.lock().unwrap().store(t(1, 7));
        let obs = feed.poses().unwrap();
        assert_eq!(obs.poses.len(), 2);
        assert!((obs.poses[1].x_m - 7e-6).abs() < 1e-12);
        assert!((obs.time_s - 1e-3).abs() < 1e-12);
    }
}
