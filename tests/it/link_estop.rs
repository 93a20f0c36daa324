//! Stopping paths of `MicrobitBackend`: `emergency_stop` (what a signal handler calls) and
//! `Drop`. In its own test binary because `emergency_stop` writes to every open port of
//! the process.

use crate::link_support;

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use amrlab_engine::link::{
    Emulator, EmulatorOptions, MicrobitBackend, MicrobitOptions, emergency_stop,
};
use amrlab_engine::robot::{Backend, MotorCommand};
use link_support::{CommandLog, PointWorld, link_path};

fn stopped_since(log: &CommandLog, since: Instant) -> Option<Instant> {
    log.lock()
        .unwrap()
        .iter()
        .find(|(t, c)| *t >= since && c[0].left == 0 && c[0].right == 0)
        .map(|(t, _)| *t)
}

#[test]
fn emergency_stop_and_drop_stop_the_robots_at_once() {
    let link = link_path("estop");
    let world = PointWorld::new(1);
    let log = world.log.clone();
    let emu = Emulator::start(EmulatorOptions::new(&link), Box::new(world)).unwrap();
    let stop = emu.stop_handle();
    let thread = std::thread::spawn(move || emu.run().unwrap());

    let go = MotorCommand {
        robot: 0,
        left: 150,
        right: 150,
    };
    let mut b = MicrobitBackend::open(MicrobitOptions::path(&link)).unwrap();
    b.command(&[go]).unwrap();
    let t0 = Instant::now();
    emergency_stop();
    std::thread::sleep(Duration::from_millis(100));
    let at = stopped_since(&log, t0).expect("emergency stop reached the robots");
    assert!(
        at.duration_since(t0) < Duration::from_millis(100),
        "well before the 250 ms watchdog"
    );

    b.command(&[go]).unwrap();
    let t1 = Instant::now();
    drop(b);
    std::thread::sleep(Duration::from_millis(100));
    let at = stopped_since(&log, t1).expect("drop stopped the robots");
    assert!(at.duration_since(t1) < Duration::from_millis(100));

    stop.store(true, Ordering::Relaxed);
    let r = thread.join().unwrap();
    assert!(
        r.watchdog_stops.is_empty(),
        "stopped by frames, not by the watchdog: {:?}",
        r.watchdog_stops
    );
}

#[test]
fn list_ports_does_not_panic() {
    for p in amrlab_engine::link::list_ports() {
        assert!(!p.path.is_empty());
        let row = p.to_string();
        assert!(row.contains(&p.path));
    }
}

const CHILD_ENV: &str = "AMRLAB_ESTOP_CHILD_LINK";

/// Runs only as the child of `sigint_stops_the_robots`: drive, then take a SIGINT.
#[test]
fn child_takes_sigint() {
    let Ok(link) = std::env::var(CHILD_ENV) else {
        return; // an ordinary test run: nothing to do
    };
    let mut b = MicrobitBackend::open(MicrobitOptions::path(link)).unwrap();
    b.command(&[MotorCommand {
        robot: 0,
        left: 150,
        right: 150,
    }])
    .unwrap();
    amrlab_engine::link::install_signal_stop();
    // SAFETY: raising a signal on ourselves; the handler ends the process.
    unsafe { libc::raise(libc::SIGINT) };
    unreachable!("SIGINT must end the process");
}

#[test]
fn sigint_stops_the_robots() {
    use std::os::unix::process::ExitStatusExt;
    let link = link_path("sigint");
    let world = PointWorld::new(1);
    let log = world.log.clone();
    let emu = Emulator::start(EmulatorOptions::new(&link), Box::new(world)).unwrap();
    let stop = emu.stop_handle();
    let thread = std::thread::spawn(move || emu.run().unwrap());

    let t0 = Instant::now();
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "link_estop::child_takes_sigint",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &link)
        .status()
        .unwrap();
    assert_eq!(status.signal(), Some(libc::SIGINT), "{status:?}");
    std::thread::sleep(Duration::from_millis(400)); // past the watchdog
    stop.store(true, Ordering::Relaxed);
    let r = thread.join().unwrap();

    let moved = log.lock().unwrap().iter().any(|(_, c)| c[0].left == 150);
    assert!(moved, "the child drove the robot");
    assert!(stopped_since(&log, t0).is_some());
    // No Drop ran in the killed child: only the signal handler's frame can have stopped it
    // before the watchdog would have.
    assert!(r.watchdog_stops.is_empty(), "{:?}", r.watchdog_stops);
}

const DOUBLE_ENV: &str = "AMRLAB_ESTOP_DOUBLE_LINK";

/// Runs only as the child of `two_signals_close_together_leave_the_stop_last`: drive
/// without pause while two SIGINTs arrive 1 ms apart, and survive them (as a headless
/// run does, cancelling itself).
#[test]
fn child_drives_through_two_signals() {
    let Ok(link) = std::env::var(DOUBLE_ENV) else {
        return;
    };
    let mut b = MicrobitBackend::open(MicrobitOptions::path(link)).unwrap();
    amrlab_engine::link::install_signal_stop();
    amrlab_engine::link::keep_running_on_signals();
    let pid = std::process::id() as libc::pid_t;
    let signals = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(60));
        for _ in 0..2 {
            // SAFETY: a signal to our own process; its handlers stop and keep it alive.
            unsafe { libc::kill(pid, libc::SIGINT) };
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    let go = |left| MotorCommand {
        robot: 0,
        left,
        right: 60,
    };
    let mut refused = 0;
    let t0 = Instant::now();
    for k in 0.. {
        if t0.elapsed() > Duration::from_secs(2) {
            break;
        }
        if let Err(e) = b.command(&[go(100 + (k % 50) as i16)]) {
            assert!(e.to_string().contains("stopped by a signal"), "{e}");
            refused += 1;
        }
        if refused >= 20 {
            break;
        }
    }
    signals.join().unwrap();
    assert!(amrlab_engine::link::halted());
    assert!(refused >= 20, "every command after the stop is refused");
}

#[test]
fn two_signals_close_together_leave_the_stop_last() {
    let link = link_path("double");
    let world = PointWorld::new(1);
    let log = world.log.clone();
    let emu = Emulator::start(EmulatorOptions::new(&link), Box::new(world)).unwrap();
    let stop = emu.stop_handle();
    let thread = std::thread::spawn(move || emu.run().unwrap());
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "link_estop::child_drives_through_two_signals",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(DOUBLE_ENV, &link)
        .status()
        .unwrap();
    assert!(status.success(), "{status:?}");
    stop.store(true, Ordering::Relaxed);
    thread.join().unwrap();
    let log = log.lock().unwrap();
    let moving = |c: &[MotorCommand]| c[0].left != 0 || c[0].right != 0;
    let drove = log
        .iter()
        .position(|(_, c)| moving(c))
        .expect("the child drove");
    let first_stop = drove
        + log[drove..]
            .iter()
            .position(|(_, c)| !moving(c))
            .expect("the signal stopped the robot");
    let after: Vec<_> = log[first_stop..]
        .iter()
        .filter(|(_, c)| moving(c))
        .collect();
    assert!(after.is_empty(), "driven after the stop: {after:?}");
}
