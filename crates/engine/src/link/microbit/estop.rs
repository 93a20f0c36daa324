//! Stopping every robot from a signal handler: the stop frame, the open ports' fds, and
//! the latch that keeps a stop signal's stop the last frame sent.

use std::os::fd::{BorrowedFd, FromRawFd, IntoRawFd, OwnedFd};
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicUsize, Ordering};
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

/// Duplicates of the open ports' fds, owned by this registry (-1: a free slot). Each is
/// closed only by [`StopSlot`]'s drop, after no [`emergency_stop`] can still be using it,
/// so a stop frame never reaches a file that took over a closed port's fd number.
static OPEN_PORTS: [AtomicI32; 8] = [const { AtomicI32::new(-1) }; 8];
/// Calls of [`emergency_stop`] under way (on any thread, signal handlers included).
static STOPPING: AtomicUsize = AtomicUsize::new(0);
/// Set by a stop signal: from then on only stop frames go out ([`guarded_write`]).
static HALTED: AtomicBool = AtomicBool::new(false);
/// Held while a frame is written: a signal handler's stop waits for it, so no frame
/// can follow the stop on the wire.
static WIRE: AtomicBool = AtomicBool::new(false);

/// A port's place in the registry; dropping it takes the port out (see `OPEN_PORTS`).
#[derive(Debug)]
pub(super) struct StopSlot(usize);

/// Enter the port behind `fd` into the registry (a duplicate of its fd, so closing the
/// port leaves the registry's copy open); `None` when all slots are taken or the fd
/// cannot be duplicated (the robots' watchdogs still stop them).
pub(super) fn register_port(fd: BorrowedFd<'_>) -> Option<StopSlot> {
    let raw = fd.try_clone_to_owned().ok()?.into_raw_fd();
    let slot = OPEN_PORTS.iter().position(|s| {
        s.compare_exchange(-1, raw, Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
    });
    if slot.is_none() {
        // SAFETY: `raw` came from into_raw_fd above and was stored nowhere.
        drop(unsafe { OwnedFd::from_raw_fd(raw) });
    }
    slot.map(StopSlot)
}

impl Drop for StopSlot {
    fn drop(&mut self) {
        let raw = OPEN_PORTS[self.0].swap(-1, Ordering::SeqCst);
        // A stop that loaded `raw` before the swap may still write to it: wait until
        // none is under way. One that starts now finds the slot empty. (A handler on this
        // very thread runs to its end before this loop resumes, so it cannot deadlock.)
        while STOPPING.load(Ordering::SeqCst) > 0 {
            std::thread::yield_now();
        }
        if raw >= 0 {
            // SAFETY: the slot owned `raw` (register_port) and nobody else can read it now.
            drop(unsafe { OwnedFd::from_raw_fd(raw) });
        }
    }
}

/// Write a stop-all frame to every open micro:bit port. Async-signal-safe (atomics and
/// `write(2)` only), so a signal handler may call it; also fine from ordinary code.
pub fn emergency_stop() {
    STOPPING.fetch_add(1, Ordering::SeqCst);
    for slot in &OPEN_PORTS {
        let fd = slot.load(Ordering::SeqCst);
        if fd >= 0 {
            // SAFETY: STOP_FRAME is a static buffer, and `fd` stays open while STOPPING
            // counts this call (StopSlot's drop waits for it), so it is the port's.
            unsafe { libc::write(fd, STOP_FRAME.as_ptr().cast(), STOP_FRAME.len()) };
        }
    }
    STOPPING.fetch_sub(1, Ordering::SeqCst);
}

/// What a stop signal runs: from now on nothing but stop frames is sent, then every
/// robot is stopped. Waits for a frame being written on another thread to end, so the
/// stop is the last frame on the wire. Async-signal-safe; every signal path of the
/// command line (the first signal's cancel, the second's exit) calls it.
pub fn halt() {
    HALTED.store(true, Ordering::SeqCst);
    while WIRE
        .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        std::hint::spin_loop();
    }
    emergency_stop();
    WIRE.store(false, Ordering::SeqCst);
}

/// Whether a stop signal came: the link then sends nothing but stops.
pub fn halted() -> bool {
    HALTED.load(Ordering::SeqCst)
}

/// Write `bytes` (one frame) unless a stop signal came and it is not a stop. The stop
/// signals are blocked on this thread meanwhile, so a handler never interrupts the
/// write it would wait for; a handler on another thread waits for it to end.
pub(super) fn guarded_write(
    w: &mut impl std::io::Write,
    bytes: &[u8],
    is_stop: bool,
) -> std::io::Result<bool> {
    let _blocked = BlockStopSignals::new();
    while WIRE
        .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        std::hint::spin_loop();
    }
    let result = if halted() && !is_stop {
        Ok(false)
    } else {
        w.write_all(bytes).map(|()| true)
    };
    WIRE.store(false, Ordering::SeqCst);
    result
}

const STOP_SIGNALS: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

/// The stop signals blocked on this thread until dropped.
struct BlockStopSignals(libc::sigset_t);

impl BlockStopSignals {
    fn new() -> BlockStopSignals {
        // SAFETY: sigset_t is plain data, initialised by sigemptyset before use; the
        // calls only read and write the two sets given.
        unsafe {
            let mut set: libc::sigset_t = std::mem::zeroed();
            let mut old: libc::sigset_t = std::mem::zeroed();
            libc::sigemptyset(&mut set);
            for s in STOP_SIGNALS {
                libc::sigaddset(&mut set, s);
            }
            libc::pthread_sigmask(libc::SIG_BLOCK, &set, &mut old);
            BlockStopSignals(old)
        }
    }
}

impl Drop for BlockStopSignals {
    fn drop(&mut self) {
        // SAFETY: restores the mask saved by new(); a pending stop signal runs now.
        unsafe { libc::pthread_sigmask(libc::SIG_SETMASK, &self.0, std::ptr::null_mut()) };
    }
}

/// Whether a stop signal still ends the process after the robots are stopped (unless a
/// caller stops gracefully itself: [`keep_running_on_signals`]).
fn die_on_signal() -> &'static Arc<AtomicBool> {
    static DIE: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    DIE.get_or_init(|| Arc::new(AtomicBool::new(true)))
}

/// Stop every robot on SIGINT, SIGTERM and SIGHUP, and send nothing but stops from then on
/// (then die of the signal as usual, unless [`keep_running_on_signals`] was called) and on any panic (then run the previous panic
/// hook). Once per process. For headless runs; the console, whose raw mode turns Ctrl-C
/// into a key, calls [`Backend::stop_all`] on quit instead.
///
/// [`Backend::stop_all`]: crate::robot::Backend::stop_all
pub fn install_signal_stop() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for sig in STOP_SIGNALS {
            // SAFETY: halt only uses atomics and emergency_stop (async-signal-safe).
            let _ = unsafe { signal_hook::low_level::register(sig, halt) };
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::fd::AsFd;
    use std::time::Duration;

    fn is_open(raw: i32) -> bool {
        // SAFETY: F_GETFD only asks about the number.
        unsafe { libc::fcntl(raw, libc::F_GETFD) >= 0 }
    }

    #[test]
    fn a_port_leaves_the_registry_only_when_no_stop_can_reach_its_fd() {
        let (_r, w) = rustix::pipe::pipe().unwrap();
        let slot = register_port(w.as_fd()).expect("a free slot");
        let raw = OPEN_PORTS[slot.0].load(Ordering::SeqCst);
        assert!(raw >= 0 && is_open(raw));
        drop(w); // the port closes; the registry's copy stays open
        assert!(is_open(raw));
        // A stop under way (as a signal handler on another thread would be).
        STOPPING.fetch_add(1, Ordering::SeqCst);
        let t = std::thread::spawn(move || drop(slot));
        std::thread::sleep(Duration::from_millis(50));
        assert!(
            !t.is_finished() && is_open(raw),
            "closed under a running stop"
        );
        STOPPING.fetch_sub(1, Ordering::SeqCst);
        t.join().unwrap();
        // Now closed; a file opened next may take the number, and no stop writes to it.
        let (r2, w2) = rustix::pipe::pipe().unwrap();
        emergency_stop();
        drop(w2);
        let mut got = Vec::new();
        std::io::Read::read_to_end(&mut std::fs::File::from(r2), &mut got).unwrap();
        assert!(got.is_empty(), "{got:?}");
    }
}
