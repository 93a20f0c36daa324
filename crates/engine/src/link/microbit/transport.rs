//! Stop-and-wait over the serial port: send a frame, wait for its reply, send it again on
//! a timeout or a garbled answer, and reconnect when the link is lost.

use std::io::Read;
use std::os::fd::{AsRawFd, BorrowedFd};
use std::time::{Duration, Instant};

use serialport::SerialPort;

use super::estop::{guarded_write, register_port};
use super::ports::find_microbit;
use super::telemetry::Stored;
use super::{MicrobitBackend, PortChoice};
use crate::link::protocol::{self, ErrorCode, Message, WireFrame};
use crate::robot::BackendError;

/// A reason the link failed, before any reconnect.
pub(super) struct LinkFail(pub(super) String);

impl MicrobitBackend {
    pub(super) fn connect(&mut self) -> Result<(), BackendError> {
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
        // SAFETY: `port` is open for this whole call (serialport's TTYPort has no AsFd).
        self.slot = register_port(unsafe { BorrowedFd::borrow_raw(port.as_raw_fd()) });
        self.port = Some(port);
        self.path = path;
        self.reader.clear();
        Ok(())
    }

    pub(super) fn disconnect(&mut self) {
        self.port = None;
        self.slot = None; // out of the stop registry once no stop can be using its fd
    }

    pub(super) fn next_seq(&mut self) -> u16 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    /// Send `msg` reliably; on link failure reconnect once and try again.
    pub(super) fn request(&mut self, msg: Message) -> Result<(), BackendError> {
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

    pub(super) fn lose(&mut self, reason: String) -> BackendError {
        self.disconnect();
        self.lost = Some(reason.clone());
        BackendError::LinkLost(reason)
    }

    pub(super) fn reconnect(&mut self, reason: &str) -> Result<(), BackendError> {
        let mut last = String::new();
        for _ in 0..self.opts.reconnect_attempts {
            std::thread::sleep(self.opts.reconnect_wait);
            self.stats.reconnects += 1;
            match self.connect() {
                Ok(()) => match self.exchange(Message::Ping) {
                    Ok(()) => {
                        self.lost = None;
                        // The robots stopped meanwhile, and the held commands are as
                        // old as the outage: stop, and let the next tick command anew
                        // from a fresh observation.
                        let _ = self.exchange(Message::StopAll);
                        self.forget_held();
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
    pub(super) fn exchange(&mut self, msg: Message) -> Result<(), Result<LinkFail, BackendError>> {
        let seq = self.next_seq();
        let bytes = WireFrame::new(seq, msg).encode();
        let is_tick = matches!(msg, Message::Tick { .. });
        // The round-trip time counts from the first send: a reply slower than the reply
        // timeout answers the first copy, and timing it from the repeat would make a slow
        // link look fast (a lost first copy makes it look slower: the safe side).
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
            self.write(&bytes, matches!(msg, Message::StopAll))?;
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
                                radio_band,
                            } if f.seq == seq => {
                                self.stats.relay_uptime_ms = Some(uptime_ms);
                                self.stats.relay_radio_group = Some(radio_group);
                                self.stats.relay_radio_band = Some(radio_band);
                                self.stats.replies += 1;
                                self.stats.rtt(start.elapsed());
                                acked = true;
                            }
                            Message::Ack if f.seq == seq => {
                                self.stats.replies += 1;
                                self.stats.rtt(start.elapsed());
                                acked = true;
                            }
                            Message::Error { code } if code == ErrorCode::BAD_FRAME => {
                                self.stats.naks += 1;
                                resend = true;
                            }
                            Message::Error { code } if f.seq == seq => {
                                // A lockstep host on a link in real time: say which.
                                let hint = if is_tick && code == ErrorCode::UNSUPPORTED {
                                    "; it does not run in lockstep (a real relay, or \
                                     `amrlab emulate` without --lockstep): run without \
                                     --lockstep and with `[robot] lockstep = false`"
                                } else {
                                    ""
                                };
                                return Err(Err(BackendError::Other(format!(
                                    "the relay refused '{}' (seq {seq}): {code}{hint}",
                                    msg.letter() as char
                                ))));
                            }
                            _ => {}
                        },
                    }
                }
                if acked {
                    let complete = !got.is_empty() && got.iter().all(|&g| g);
                    if !is_tick || !self.telemetry_poses || complete {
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

    /// Write one frame; after a stop signal, only a stop (`Err(Err(_))` otherwise: no
    /// reconnect helps).
    pub(super) fn write(
        &mut self,
        bytes: &[u8],
        is_stop: bool,
    ) -> Result<(), Result<LinkFail, BackendError>> {
        let path = self.path.display().to_string();
        let port = self
            .port
            .as_mut()
            .ok_or_else(|| Ok(LinkFail(format!("port {path} is closed"))))?;
        match guarded_write(port, bytes, is_stop) {
            Ok(true) => Ok(()),
            Ok(false) => Err(Err(BackendError::LinkLost(
                "stopped by a signal: every robot was sent stop, and nothing else is sent".into(),
            ))),
            Err(e) => Err(Ok(LinkFail(format!("write to {path} failed: {e}")))),
        }
    }

    /// Read what arrives within `wait` (at least one poll), decode it, store telemetry.
    pub(super) fn read_some(
        &mut self,
        wait: Duration,
        events: &mut Vec<Result<WireFrame, protocol::DecodeError>>,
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
        let cars = &mut self.cars;
        let limits = &self.opts.telemetry_limits;
        let now = Instant::now();
        let world_s = self.world_s;
        let mut table = self.table.lock().unwrap_or_else(|p| p.into_inner());
        self.reader.feed(&buf[..n], |r| {
            match &r {
                Ok(WireFrame {
                    msg: Message::Telemetry(t),
                    ..
                }) => {
                    stats.telemetry += 1;
                    match table.store(*t, limits) {
                        Stored::Taken => {}
                        Stored::Refused(f) => {
                            stats.telemetry_faults += 1;
                            stats.last_telemetry_fault = Some(f);
                        }
                        Stored::Resynced(f) => {
                            stats.telemetry_faults += 1;
                            stats.telemetry_resyncs += 1;
                            stats.last_telemetry_fault = Some(f);
                        }
                    }
                }
                Ok(WireFrame {
                    msg: Message::Heartbeat(h),
                    ..
                }) => {
                    stats.heartbeats += 1;
                    cars.heartbeat(*h, now, world_s);
                }
                Err(_) => stats.bad_rx += 1,
                _ => {}
            }
            events.push(r);
        });
        Ok(())
    }

    /// Read and store whatever arrives for `wait` (telemetry), no request outstanding.
    pub(super) fn service(&mut self, wait: Duration) -> Result<(), BackendError> {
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

    /// Send each held motor command again once `refresh` passed since it was last sent:
    /// wall-clock time, or world time in lockstep (where wall-clock time spent on retries
    /// must not change the run).
    pub(super) fn refresh_due(&mut self) -> Result<(), BackendError> {
        let refresh = self.opts.refresh;
        for k in 0..self.held.len() {
            let h = self.held[k];
            let due = if self.opts.lockstep {
                h.lock_since_s >= refresh.as_secs_f64() - 1e-9
            } else {
                h.sent_at.elapsed() >= refresh
            };
            if due {
                self.send_motors(h.cmd)?;
                self.held[k].sent_at = Instant::now();
                self.held[k].lock_since_s = 0.0;
            }
        }
        Ok(())
    }
}
