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

use std::collections::VecDeque;
use std::ffi::CStr;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};

use super::protocol::{DecodeError, ErrorCode, Frame, LineReader, MAX_LINE, Message, Telemetry};
use crate::Rng;
use crate::robot::{Backend, BackendError, MotorCommand};

/// A robot stops once no valid motor frame for it came for this long. 250 ms so that,
/// with the firmware's 20 ms loop and scheduling slack, motors are off within 300 ms.
pub const WATCHDOG: Duration = Duration::from_millis(250);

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
        }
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
}

impl EmulatorOptions {
    pub fn new(link: impl Into<PathBuf>) -> Self {
        EmulatorOptions {
            link: link.into(),
            lockstep: false,
            step: Duration::from_millis(10),
            telemetry_hz: 50.0,
            faults: Faults::default(),
            radio_group: super::DEFAULT_RADIO_GROUP,
            stop: Arc::new(AtomicBool::new(false)),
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

/// A robot stopped by the watchdog.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogStop {
    pub robot: u8,
    pub at: Instant,
    /// Time between the robot's last valid motor frame and the stop.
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
    /// Marker LED colour of each robot, as last set.
    pub leds: Vec<(u8, u8, u8)>,
    pub last_valid_frame_at: Option<Instant>,
    pub disconnected_at: Option<Instant>,
}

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
    last_tick_seq: Option<u16>,
    out_seq: u16,
    rng: Rng,
    started: Instant,
    last_host_frame: Option<Instant>,
    /// Frames waiting for their delay, with their release time.
    delayed: VecDeque<(Instant, Vec<u8>)>,
    pending: Vec<u8>,
    silent: bool,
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

fn cvt(r: libc::c_int) -> io::Result<libc::c_int> {
    if r < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(r)
    }
}

impl Emulator {
    /// Open the pty and create the link; the host may open the link as soon as this returns.
    pub fn start(
        opts: EmulatorOptions,
        mut world: Box<dyn Backend>,
    ) -> Result<Self, EmulatorError> {
        opts.validate().map_err(EmulatorError::Options)?;
        let (master, slave) = open_pty().map_err(EmulatorError::Pty)?;
        let slave_path = tty_name(&slave).map_err(EmulatorError::Pty)?;
        make_link(&slave_path, &opts.link).map_err(|source| EmulatorError::Link {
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
        Ok(Emulator {
            report: EmulatorReport {
                leds: vec![(0, 0, 0); robots],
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
            self.watchdog(now)?;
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
            }
        }
        Ok(())
    }

    /// Feed one line as if it came from the host (faults included). Public so tests can
    /// push random garbage through the emulator's input path without a pty.
    pub fn on_raw_line(&mut self, line: &[u8]) -> Result<(), EmulatorError> {
        let now = Instant::now();
        self.report.lines_in += 1;
        if self.silent {
            return Ok(());
        }
        if let Some(n) = self.opts.faults.disconnect_after_frames
            && self.report.lines_in > n
        {
            self.disconnect(now);
            return Ok(());
        }
        if self.chance(self.opts.faults.drop_prob) {
            self.report.dropped_in += 1;
            return Ok(());
        }
        let mut copy = [0u8; MAX_LINE];
        let len = line.len().min(MAX_LINE);
        copy[..len].copy_from_slice(&line[..len]);
        if self.chance(self.opts.faults.corrupt_prob) && len > 0 {
            self.report.corrupted_in += 1;
            let at = self.rng.random_range(0..len);
            copy[at] ^= self.rng.random_range(1..=255u8);
        }
        let decoded = if line.len() > MAX_LINE {
            Err(DecodeError::TooLong)
        } else {
            super::protocol::decode(&copy[..len])
        };
        self.on_line_result(decoded, now)
    }

    fn on_line_result(
        &mut self,
        decoded: Result<Frame, DecodeError>,
        now: Instant,
    ) -> Result<(), EmulatorError> {
        let frame = match decoded {
            Ok(f) => f,
            Err(e) => {
                self.report.frames_bad += 1;
                let (seq, code) = e.reply();
                self.send(Frame::new(seq, Message::Error { code }));
                return Ok(());
            }
        };
        self.report.frames_valid += 1;
        self.report.last_valid_frame_at = Some(now);
        self.last_host_frame = Some(now);
        let seq = frame.seq;
        match frame.msg {
            Message::Motors { robot, left, right } => {
                let Some(k) = self.known_robot(seq, robot) else {
                    return Ok(());
                };
                self.report.motor_frames += 1;
                self.last_cmd[k] = Some(now);
                if (self.held[k].left, self.held[k].right) != (left, right) {
                    self.held[k].left = left;
                    self.held[k].right = right;
                    self.world.command(&self.held)?;
                }
                self.send(Frame::new(seq, Message::Ack));
            }
            Message::StopAll => {
                self.stop_robots()?;
                self.send(Frame::new(seq, Message::Ack));
            }
            Message::Led { robot, r, g, b } => {
                let Some(k) = self.known_robot(seq, robot) else {
                    return Ok(());
                };
                self.report.leds[k] = (r, g, b);
                self.send(Frame::new(seq, Message::Ack));
            }
            Message::Ping => {
                let uptime_ms = self.started.elapsed().as_millis().min(u32::MAX as u128) as u32;
                let radio_group = self.opts.radio_group;
                self.send(Frame::new(
                    seq,
                    Message::Pong {
                        uptime_ms,
                        radio_group,
                    },
                ));
            }
            Message::Tick { dt_us } => {
                if !self.opts.lockstep {
                    self.send(Frame::new(
                        seq,
                        Message::Error {
                            code: ErrorCode::UNSUPPORTED,
                        },
                    ));
                    return Ok(());
                }
                if self.last_tick_seq != Some(seq) {
                    self.last_tick_seq = Some(seq);
                    if dt_us > 0 {
                        self.world.advance(dt_us as f64 * 1e-6)?;
                    }
                    self.report.ticks += 1;
                }
                self.send_telemetry(seq)?;
                self.send(Frame::new(seq, Message::Ack));
            }
            Message::Place {
                robot,
                x_um,
                y_um,
                heading_urad,
            } => {
                let Some(k) = self.known_robot(seq, robot) else {
                    return Ok(());
                };
                // The others stay where they are: place them at their current poses.
                let mut poses = self.world.observe()?.poses;
                poses.truncate(self.robots);
                poses[k] = super::protocol::pose_of(x_um, y_um, heading_urad);
                if self.world.place(&poses).is_err() {
                    self.send(Frame::new(
                        seq,
                        Message::Error {
                            code: ErrorCode::UNSUPPORTED,
                        },
                    ));
                    return Ok(());
                }
                // Placed robots stand still; the world stopped every wheel.
                self.stop_robots()?;
                self.report.placements += 1;
                self.send(Frame::new(seq, Message::Ack));
            }
            Message::Ack | Message::Pong { .. } | Message::Telemetry(_) | Message::Error { .. } => {
                self.send(Frame::new(
                    seq,
                    Message::Error {
                        code: ErrorCode::UNSUPPORTED,
                    },
                ));
            }
        }
        Ok(())
    }

    fn stop_robots(&mut self) -> Result<(), EmulatorError> {
        for c in &mut self.held {
            c.left = 0;
            c.right = 0;
        }
        self.world.command(&self.held)?;
        Ok(())
    }

    fn watchdog(&mut self, now: Instant) -> Result<(), EmulatorError> {
        let mut changed = false;
        for k in 0..self.robots {
            let moving = self.held[k].left != 0 || self.held[k].right != 0;
            let since = self.last_cmd[k].map_or(Duration::MAX, |t| now.duration_since(t));
            if moving && since >= WATCHDOG {
                self.held[k].left = 0;
                self.held[k].right = 0;
                changed = true;
                self.report.watchdog_stops.push(WatchdogStop {
                    robot: k as u8,
                    at: now,
                    after: since,
                });
            }
        }
        if changed {
            self.world.command(&self.held)?;
        }
        Ok(())
    }

    fn send_telemetry(&mut self, seq: u16) -> Result<(), EmulatorError> {
        let obs = self.world.observe()?;
        let robots = obs.poses.len().min(255) as u8;
        for (k, pose) in obs.poses.iter().enumerate().take(255) {
            let t = Telemetry::from_pose(k as u8, robots, pose, obs.time_s);
            self.send(Frame::new(seq, Message::Telemetry(t)));
        }
        Ok(())
    }

    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.rng.random::<f64>() < p
    }

    /// Queue a reply, through the outbound faults.
    /// The index of `robot`, or `None` after answering the frame `seq` with
    /// "unknown robot" (E,4).
    fn known_robot(&mut self, seq: u16, robot: u8) -> Option<usize> {
        let k = usize::from(robot);
        if k < self.robots {
            return Some(k);
        }
        self.send(Frame::new(
            seq,
            Message::Error {
                code: ErrorCode::UNKNOWN_ROBOT,
            },
        ));
        None
    }

    fn send(&mut self, frame: Frame) {
        if self.silent {
            return;
        }
        if self.chance(self.opts.faults.drop_prob) {
            self.report.dropped_out += 1;
            return;
        }
        let mut bytes = frame.encode().to_vec();
        if self.chance(self.opts.faults.corrupt_prob) {
            self.report.corrupted_out += 1;
            let at = self.rng.random_range(0..bytes.len() - 1); // keep the '\n'
            bytes[at] ^= self.rng.random_range(1..=255u8);
        }
        self.report.frames_out += 1;
        if self.opts.faults.delay.is_zero() {
            self.pending.extend_from_slice(&bytes);
        } else {
            self.delayed
                .push_back((Instant::now() + self.opts.faults.delay, bytes));
        }
    }

    fn release_delayed(&mut self, now: Instant) {
        while let Some((at, _)) = self.delayed.front() {
            if *at > now {
                break;
            }
            if let Some((_, bytes)) = self.delayed.pop_front() {
                self.pending.extend_from_slice(&bytes);
            }
        }
    }

    fn flush(&mut self) -> Result<(), EmulatorError> {
        let Some(master) = self.master.as_ref().map(|m| m.as_raw_fd()) else {
            self.pending.clear();
            return Ok(());
        };
        while !self.pending.is_empty() {
            // SAFETY: pending is valid for its length.
            let n =
                unsafe { libc::write(master, self.pending.as_ptr().cast(), self.pending.len()) };
            if n > 0 {
                self.pending.drain(..n as usize);
                continue;
            }
            let err = io::Error::last_os_error();
            match err.kind() {
                io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted => break,
                _ => return Err(EmulatorError::Io(err)),
            }
        }
        if self.pending.len() > 64 * 1024 {
            // Nobody reads the slave side: forget the backlog like a full UART would.
            self.report.overflow_bytes += self.pending.len() as u64;
            self.pending.clear();
        }
        Ok(())
    }

    fn check_disconnect(&mut self, now: Instant) {
        if let Some(after) = self.opts.faults.disconnect_after
            && !self.silent
            && now.duration_since(self.started) >= after
        {
            self.disconnect(now);
        }
    }

    fn disconnect(&mut self, now: Instant) {
        if self.silent {
            return;
        }
        self.silent = true;
        self.report.disconnected_at = Some(now);
        self.delayed.clear();
        self.pending.clear();
        if self.opts.faults.hang_up {
            self.close();
        }
    }

    /// Close the pty (the host sees a hang-up) and remove the link if it is still ours.
    fn close(&mut self) {
        self.master = None;
        self.slave = None;
        if std::fs::read_link(&self.opts.link).is_ok_and(|t| t == self.slave_path) {
            let _ = std::fs::remove_file(&self.opts.link);
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.close();
    }
}

fn open_pty() -> io::Result<(OwnedFd, OwnedFd)> {
    let mut master: libc::c_int = -1;
    let mut slave: libc::c_int = -1;
    // SAFETY: openpty writes two fds; name, termios and winsize may be null.
    cvt(unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    })?;
    // SAFETY: openpty succeeded, so both fds are open and ours.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
    // Raw mode on the line discipline: no echo, no CR/LF translation, bytes as they come.
    // SAFETY: termios is plain data filled by tcgetattr before use.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        cvt(libc::tcgetattr(slave.as_raw_fd(), &mut t))?;
        libc::cfmakeraw(&mut t);
        cvt(libc::tcsetattr(slave.as_raw_fd(), libc::TCSANOW, &t))?;
        for fd in [master.as_raw_fd(), slave.as_raw_fd()] {
            let fl = cvt(libc::fcntl(fd, libc::F_GETFD))?;
            cvt(libc::fcntl(fd, libc::F_SETFD, fl | libc::FD_CLOEXEC))?;
        }
        let fl = cvt(libc::fcntl(master.as_raw_fd(), libc::F_GETFL))?;
        cvt(libc::fcntl(
            master.as_raw_fd(),
            libc::F_SETFL,
            fl | libc::O_NONBLOCK,
        ))?;
    }
    Ok((master, slave))
}

fn tty_name(fd: &OwnedFd) -> io::Result<PathBuf> {
    let mut buf = [0 as libc::c_char; 256];
    // SAFETY: buf is valid for its length; ttyname_r NUL-terminates on success.
    let r = unsafe { libc::ttyname_r(fd.as_raw_fd(), buf.as_mut_ptr(), buf.len()) };
    if r != 0 {
        return Err(io::Error::from_raw_os_error(r));
    }
    // SAFETY: NUL-terminated by ttyname_r.
    let name = unsafe { CStr::from_ptr(buf.as_ptr()) };
    Ok(PathBuf::from(name.to_string_lossy().into_owned()))
}

fn make_link(target: &Path, link: &Path) -> io::Result<()> {
    match std::fs::symlink_metadata(link) {
        Ok(m) if m.file_type().is_symlink() => std::fs::remove_file(link)?,
        Ok(_) => {
            return Err(io::Error::new(
                io::ErrorKind::AlreadyExists,
                "exists and is not a symlink (refusing to replace it)",
            ));
        }
        Err(_) => {}
    }
    std::os::unix::fs::symlink(target, link)
}
