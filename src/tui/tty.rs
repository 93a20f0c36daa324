//! Whether the console's terminal is still there. crossterm's reader loops without end on
//! a terminal that is gone (a read of 0 bytes, or EIO, is retried at once), so the console
//! never lets it read one: it waits on the terminal itself ([`Tty::wait`]) and hands a
//! key to crossterm only when bytes are there. A hang-up, an error or the end of input
//! ends the console the way `q` does (the experiment and the robots stopped first); and a
//! watchdog ([`Tty::watchdog`]) stops the robots and ends the process if the console has
//! not ended half a second after its terminal went.

use std::fs::File;
use std::os::fd::{AsRawFd, RawFd};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The console's terminal as input: stdin when it is one, else `/dev/tty` (as crossterm
/// picks it).
pub struct Tty {
    fd: RawFd,
    /// `/dev/tty`, kept open while the fd is in use.
    _own: Option<File>,
}

/// What [`Tty::wait`] saw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TtyState {
    /// Bytes to read.
    Ready,
    /// Nothing within the wait (or a signal arrived).
    Idle,
    /// The terminal is gone: why.
    Lost(String),
}

/// Poll `fd` for `wait`; `events` 0 asks only for hang-ups and errors.
fn poll_fd(fd: RawFd, events: libc::c_short, wait: Duration) -> TtyState {
    let mut p = libc::pollfd {
        fd,
        events,
        revents: 0,
    };
    let ms = wait.as_millis().min(i32::MAX as u128) as libc::c_int;
    // SAFETY: one valid pollfd, its count 1.
    let rc = unsafe { libc::poll(&mut p, 1, ms) };
    if rc < 0 {
        let e = std::io::Error::last_os_error();
        return if e.kind() == std::io::ErrorKind::Interrupted {
            TtyState::Idle
        } else {
            TtyState::Lost(format!("cannot wait for the terminal: {e}"))
        };
    }
    if rc == 0 {
        return TtyState::Idle;
    }
    if p.revents & libc::POLLNVAL != 0 {
        return TtyState::Lost("the terminal was closed".into());
    }
    if p.revents & (libc::POLLHUP | libc::POLLERR) != 0 {
        return TtyState::Lost("the terminal hung up".into());
    }
    if p.revents & libc::POLLIN == 0 {
        return TtyState::Idle;
    }
    let mut n: libc::c_int = 0;
    // SAFETY: FIONREAD writes one int.
    let rc = unsafe { libc::ioctl(fd, libc::FIONREAD, &mut n) };
    match (rc, n) {
        (0, 0) => TtyState::Lost("the terminal's input ended".into()),
        (0, _) => TtyState::Ready,
        _ => TtyState::Lost(format!(
            "cannot read the terminal: {}",
            std::io::Error::last_os_error()
        )),
    }
}

impl Tty {
    pub fn open() -> std::io::Result<Tty> {
        // SAFETY: isatty only inspects the fd.
        if unsafe { libc::isatty(libc::STDIN_FILENO) } == 1 {
            return Ok(Tty {
                fd: libc::STDIN_FILENO,
                _own: None,
            });
        }
        let f = File::open("/dev/tty")?;
        Ok(Tty {
            fd: f.as_raw_fd(),
            _own: Some(f),
        })
    }

    /// Wait up to `wait` for input.
    pub fn wait(&self, wait: Duration) -> TtyState {
        poll_fd(self.fd, libc::POLLIN, wait)
    }

    /// A thread that watches the terminal while `running`: once it is gone (or
    /// `stop_signal` says a stop signal came) and the console has not ended within half
    /// a second, it stops every robot on a micro:bit link and ends the process (with 128
    /// + the signal, else 1).
    pub fn watchdog(
        &self,
        running: Arc<AtomicBool>,
        stop_signal: impl Fn() -> Option<i32> + Send + 'static,
    ) {
        const EVERY: Duration = Duration::from_millis(100);
        const GRACE: Duration = Duration::from_millis(500);
        let fd = self.fd;
        let _ = std::thread::Builder::new()
            .name("amrlab-tty-watch".into())
            .spawn(move || {
                let mut gone_since: Option<Instant> = None;
                while running.load(Ordering::SeqCst) {
                    let lost = matches!(poll_fd(fd, 0, Duration::ZERO), TtyState::Lost(_));
                    let signal = stop_signal();
                    if lost || signal.is_some() {
                        let since = *gone_since.get_or_insert_with(Instant::now);
                        if since.elapsed() >= GRACE {
                            amrlab_engine::link::emergency_stop();
                            let code = signal.map_or(1, |s| 128 + s);
                            // SAFETY: ends the process at once; nothing is left to flush
                            // to a terminal that is gone.
                            unsafe { libc::_exit(code) };
                        }
                    }
                    std::thread::sleep(EVERY);
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_pipe_is_the_end_of_input() {
        let mut fds = [0; 2];
        // SAFETY: pipe writes two fds into the array.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        let (r, w) = (fds[0], fds[1]);
        assert_eq!(poll_fd(r, libc::POLLIN, Duration::ZERO), TtyState::Idle);
        // SAFETY: writes one byte from a live buffer to our pipe.
        assert_eq!(unsafe { libc::write(w, b"q".as_ptr().cast(), 1) }, 1);
        assert_eq!(poll_fd(r, libc::POLLIN, Duration::ZERO), TtyState::Ready);
        let mut b = [0u8; 1];
        // SAFETY: reads one byte into a live buffer; then closes our write end.
        unsafe {
            libc::read(r, b.as_mut_ptr().cast(), 1);
            libc::close(w);
        }
        assert!(matches!(
            poll_fd(r, libc::POLLIN, Duration::ZERO),
            TtyState::Lost(_)
        ));
        // SAFETY: closes our read end.
        unsafe { libc::close(r) };
    }
}
