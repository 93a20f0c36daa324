//! The relay's side of a frame: check it, act on the world, answer.

use std::time::Instant;

use rand::RngExt;

use super::{Emulator, EmulatorError};
use crate::link::protocol::{self, DecodeError, ErrorCode, MAX_LINE, Message, Rgb, WireFrame};

impl Emulator {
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
            protocol::decode(&copy[..len])
        };
        self.on_line_result(decoded, now)
    }

    pub(super) fn on_line_result(
        &mut self,
        decoded: Result<WireFrame, DecodeError>,
        now: Instant,
    ) -> Result<(), EmulatorError> {
        let frame = match decoded {
            Ok(f) => f,
            Err(e) => {
                self.report.frames_bad += 1;
                let (seq, code) = e.reply();
                self.send(WireFrame::new(seq, Message::Error { code }));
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
                self.motor_frame(k, seq, left, right, now)?;
                self.send(WireFrame::new(seq, Message::Ack));
            }
            Message::StopAll => {
                self.stop_robots(Some(seq))?;
                self.send(WireFrame::new(seq, Message::Ack));
            }
            Message::Led { robot, r, g, b } => {
                let Some(k) = self.known_robot(seq, robot) else {
                    return Ok(());
                };
                if !self.marker_frame_lost(k) {
                    self.report.markers[k] = [Rgb::new(r, g, b); 2];
                }
                self.send(WireFrame::new(seq, Message::Ack));
            }
            Message::Markers { robot, front, rear } => {
                let Some(k) = self.known_robot(seq, robot) else {
                    return Ok(());
                };
                if !self.marker_frame_lost(k) {
                    self.report.markers[k] = [front, rear];
                }
                self.send(WireFrame::new(seq, Message::Ack));
            }
            Message::Band { band } => {
                self.report.radio_band = band;
                self.send(WireFrame::new(seq, Message::Ack));
            }
            Message::Ping => {
                if self.opts.lockstep {
                    // The world stands still between ticks: a host waiting on it (its
                    // ready check pings) hears the cars as it would real ones.
                    self.send_heartbeats();
                }
                let uptime_ms = self.started.elapsed().as_millis().min(u32::MAX as u128) as u32;
                self.send(WireFrame::new(
                    seq,
                    Message::Pong {
                        uptime_ms,
                        radio_group: self.opts.radio_group,
                        radio_band: self.report.radio_band,
                    },
                ));
            }
            Message::Tick { dt_us } => {
                if !self.opts.lockstep {
                    self.send(WireFrame::new(
                        seq,
                        Message::Error {
                            code: ErrorCode::UNSUPPORTED,
                        },
                    ));
                    return Ok(());
                }
                if self.last_tick_seq != Some(seq) {
                    self.last_tick_seq = Some(seq);
                    self.advance_lockstep(dt_us as f64 * 1e-6)?;
                    self.report.ticks += 1;
                    // Before the ack: the host reads this frame once the ack is in
                    // (camera::live, "Sync in lockstep").
                    self.capture_frame()?;
                }
                self.send_telemetry(seq)?;
                self.lockstep_heartbeats();
                self.send(WireFrame::new(seq, Message::Ack));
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
                poses[k] = protocol::pose_of(x_um, y_um, heading_urad);
                if self.world.place(&poses).is_err() {
                    self.send(WireFrame::new(
                        seq,
                        Message::Error {
                            code: ErrorCode::UNSUPPORTED,
                        },
                    ));
                    return Ok(());
                }
                // Placed robots stand still; the world stopped every wheel.
                self.stop_robots(None)?;
                if let Some(c) = &mut self.camera {
                    c.placed();
                }
                self.report.placements += 1;
                self.send(WireFrame::new(seq, Message::Ack));
            }
            Message::Ack
            | Message::Pong { .. }
            | Message::Telemetry(_)
            | Message::Heartbeat(_)
            | Message::Error { .. } => {
                self.send(WireFrame::new(
                    seq,
                    Message::Error {
                        code: ErrorCode::UNSUPPORTED,
                    },
                ));
            }
        }
        Ok(())
    }

    pub(super) fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.rng.random::<f64>() < p
    }

    /// The index of `robot`, or `None` after answering the frame `seq` with
    /// "unknown robot" (E,4).
    pub(super) fn known_robot(&mut self, seq: u16, robot: u8) -> Option<usize> {
        let k = usize::from(robot);
        if k < self.robots {
            return Some(k);
        }
        self.send(WireFrame::new(
            seq,
            Message::Error {
                code: ErrorCode::UNKNOWN_ROBOT,
            },
        ));
        None
    }
}
