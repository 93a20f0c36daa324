//! Frames out to the host: outbound faults, reply delay, the pty's write side, and the
//! disconnects.

use std::io;
use std::os::fd::AsRawFd;
use std::time::Instant;

use rand::RngExt;

use super::{Emulator, EmulatorError};
use crate::link::protocol::WireFrame;

impl Emulator {
    /// Queue a reply, through the outbound faults.
    pub(super) fn send(&mut self, frame: WireFrame) {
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

    pub(super) fn release_delayed(&mut self, now: Instant) {
        while let Some((at, _)) = self.delayed.front() {
            if *at > now {
                break;
            }
            if let Some((_, bytes)) = self.delayed.pop_front() {
                self.pending.extend_from_slice(&bytes);
            }
        }
    }

    pub(super) fn flush(&mut self) -> Result<(), EmulatorError> {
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

    pub(super) fn check_disconnect(&mut self, now: Instant) {
        if let Some(after) = self.opts.faults.disconnect_after
            && !self.silent
            && now.duration_since(self.started) >= after
        {
            self.disconnect(now);
        }
    }

    pub(super) fn disconnect(&mut self, now: Instant) {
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
    pub(super) fn close(&mut self) {
        self.master = None;
        self.slave = None;
        if std::fs::read_link(&self.opts.link).is_ok_and(|t| t == self.slave_path) {
            let _ = std::fs::remove_file(&self.opts.link);
        }
    }
}
