//! Stopping every robot from a signal handler: the stop frame and the open ports' fds.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, Once, OnceLock};

use crate::link::protocol;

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

pub(super) fn register_fd(fd: i32) -> Option<usize> {
    OPEN_PORTS.iter().position(|s| {
        s.compare_exchange(-1, fd, Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
    })
}

pub(super) fn unregister_fd(slot: usize) {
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

/// Whether a stop signal still ends the process after the robots are stopped (unless a
/// caller stops gracefully itself: [`keep_running_on_signals`]).
fn die_on_signal() -> &'static Arc<AtomicBool> {
    static DIE: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    DIE.get_or_init(|| Arc::new(AtomicBool::new(true)))
}

/// Stop every robot on SIGINT, SIGTERM and SIGHUP (then die of the signal as usual, unless
/// [`keep_running_on_signals`] was called) and on any panic (then run the previous panic
/// hook). Once per process. For headless runs; the console, whose raw mode turns Ctrl-C
/// into a key, calls [`Backend::stop_all`] on quit instead.
///
/// [`Backend::stop_all`]: crate::robot::Backend::stop_all
pub fn install_signal_stop() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: emergency_stop only calls async-signal-safe functions.
            let _ = unsafe { signal_hook::low_level::register(sig, emergency_stop) };
            let _ =
                signal_hook::flag::register_conditional_default(sig, Arc::clone(die_on_signal()));
        }
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            emergency_stop();
            previous(info);
        }));
    });
}

/// The caller cancels its run on a stop signal and exits by itself: the link's handlers
/// still stop the robots, but no longer end the process.
pub fn keep_running_on_signals() {
    die_on_signal().store(false, Ordering::SeqCst);
}
