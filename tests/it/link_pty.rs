//! The micro:bit path end to end over real pseudo-terminals: `MicrobitBackend` on one side,
//! the emulator (in a thread) serving a point-robot world on the other.

use crate::link_support;

use std::time::{Duration, Instant};

use amrlab_engine::link::{Faults, MicrobitBackend};
use amrlab_engine::robot::{Backend, BackendError, MotorCommand};
use link_support::{PointWorld, drive, emulate, host};

const GOAL: (f64, f64) = (1.0, 0.6);
const DT_S: f64 = 0.05;

#[test]
fn lockstep_run_matches_the_world_driven_directly() {
    // Reference: the same controller on the world itself (what the sim backend does).
    let mut direct = PointWorld::new(3);
    let want = drive(&mut direct, GOAL, DT_S, 400).unwrap();
    assert!(want.reached, "{want:?}");

    let emu = emulate("lockstep", 3, true, Faults::default());
    let mut b = MicrobitBackend::open(host(&emu.link, true)).unwrap();
    let t0 = Instant::now();
    let got = drive(&mut b, GOAL, DT_S, 400).unwrap();
    let wall = t0.elapsed();
    b.set_led(0, 255, 0, 0).unwrap();
    let stats = b.stats().clone();
    let status = b.status();
    drop(b);
    let report = emu.finish();

    // Same steps, same time; poses equal up to the wire's micrometre quantisation, which
    // the controller sees each step: 1e-4 m bounds its compounding over ~100 steps.
    assert!(got.reached, "{got:?}");
    assert_eq!(got.steps, want.steps);
    assert!(
        (got.time_s - want.time_s).abs() < 1e-9,
        "{} vs {}",
        got.time_s,
        want.time_s
    );
    assert!((got.distance_m - want.distance_m).abs() < 1e-4);
    assert!((got.last.x_m - want.last.x_m).abs() < 1e-4);
    assert!((got.last.y_m - want.last.y_m).abs() < 1e-4);

    assert_eq!(
        report.ticks as usize,
        got.steps + 1,
        "one T per advance plus the first observe"
    );
    assert_eq!(
        report.markers[0],
        [amrlab_engine::link::Rgb::new(255, 0, 0); 2]
    );
    assert_eq!(report.frames_bad, 0);
    assert!(status.connected);
    let rtt = status.round_trip_ms.unwrap();
    assert!(rtt > 0.0 && rtt < 50.0, "{rtt} ms");
    let fps = stats.frames_sent as f64 / wall.as_secs_f64();
    eprintln!(
        "lockstep: {} steps, {} frames in {:.0} ms ({fps:.0} frames/s), rtt smoothed {rtt:.3} ms, max {:.3} ms",
        got.steps,
        stats.frames_sent,
        wall.as_secs_f64() * 1e3,
        stats.rtt_max_ms
    );
}

#[test]
fn lockstep_run_survives_corruption_and_drops() {
    let clean = {
        let emu = emulate("clean", 2, true, Faults::default());
        let mut b = MicrobitBackend::open(host(&emu.link, true)).unwrap();
        let d = drive(&mut b, GOAL, DT_S, 400).unwrap();
        drop(b);
        emu.finish();
        d
    };
    let faults = Faults {
        drop_prob: 0.05,
        corrupt_prob: 0.10,
        seed: 7,
        ..Faults::default()
    };
    let emu = emulate("faulty", 2, true, faults);
    let mut o = host(&emu.link, true);
    o.reply_timeout = Duration::from_millis(25); // drops cost one timeout each
    let mut b = MicrobitBackend::open(o).unwrap();
    let t0 = Instant::now();
    let got = drive(&mut b, GOAL, DT_S, 400).unwrap();
    let wall = t0.elapsed();
    let stats = b.stats().clone();
    let status = b.status();
    drop(b);
    let r = emu.finish();

    // Retransmission with idempotent repeats makes the faulty run the same run.
    assert_eq!(got, clean);
    assert!(
        r.dropped_in + r.dropped_out > 10 && r.corrupted_in + r.corrupted_out > 20,
        "{r:?}"
    );
    assert!(stats.retransmits > 10 && stats.bad_rx > 5, "{stats:?}");
    assert_eq!(status.frames_dropped, stats.retransmits + stats.bad_rx);
    eprintln!(
        "faults: {} steps in {:.0} ms; emulator dropped {}+{} corrupted {}+{} (in+out); host retransmits {}, timeouts {}, bad rx {}, naks {}, reconnects {}",
        got.steps,
        wall.as_secs_f64() * 1e3,
        r.dropped_in,
        r.dropped_out,
        r.corrupted_in,
        r.corrupted_out,
        stats.retransmits,
        stats.timeouts,
        stats.bad_rx,
        stats.naks,
        stats.reconnects
    );
}

#[test]
fn real_time_link_streams_telemetry_and_heartbeats() {
    let emu = emulate("realtime", 2, false, Faults::default());
    let mut b = MicrobitBackend::open(host(&emu.link, false)).unwrap();
    let start = b.observe().unwrap();
    let t_cmd = Instant::now();
    b.command(&[MotorCommand {
        robot: 1,
        left: 255,
        right: 255,
    }])
    .unwrap();
    let t0 = Instant::now();
    for _ in 0..6 {
        b.advance(0.1).unwrap();
    }
    let waited = t0.elapsed();
    let end = b.observe().unwrap();
    let t_end = Instant::now();
    let stats = b.stats().clone();
    drop(b);
    let r = emu.finish();

    assert!(
        waited >= Duration::from_millis(600),
        "advance waits real time"
    );
    let moved = end.poses[1].x_m - start.poses[1].x_m;
    // 0.5 m/s while commanded, in 10 ms world steps; a loaded machine may skip steps, never add.
    let most = 0.5 * t_end.duration_since(t_cmd).as_secs_f64() + 0.02;
    assert!(
        moved > 0.15 && moved <= most,
        "robot 1 moved {moved} m (at most {most})"
    );
    assert!(
        (end.poses[0].x_m - start.poses[0].x_m).abs() < 1e-9,
        "robot 0 held still"
    );
    assert!(end.time_s > start.time_s + 0.4);
    // Refresh every 100 ms kept the watchdog from stopping robot 1.
    assert!(
        r.watchdog_stops
            .iter()
            .all(|s| s.robot != 1 || s.at > t0 + waited),
        "{:?}",
        r.watchdog_stops
    );
    assert!(stats.telemetry > 20 && stats.rtt_samples >= 5, "{stats:?}");
    eprintln!(
        "real time: {} telemetry frames in {waited:?}, rtt smoothed {:.3} ms, max {:.3} ms over {} samples",
        stats.telemetry,
        stats.rtt_smoothed_ms.unwrap(),
        stats.rtt_max_ms,
        stats.rtt_samples
    );
}

#[test]
fn silent_disconnect_is_link_lost_and_the_robots_stop() {
    let faults = Faults {
        disconnect_after_frames: Some(30),
        ..Faults::default()
    };
    let emu = emulate("silent", 2, false, faults);
    let o = host(&emu.link, false);
    // The next request comes within one refresh; then one budget, then each reconnect.
    let bound = o.refresh
        + o.reply_budget
        + o.reconnect_attempts * (o.reconnect_wait + o.reply_budget)
        + Duration::from_millis(400); // scheduling slack on a loaded machine
    let mut b = MicrobitBackend::open(o).unwrap();
    let mut err = None;
    let mut last_ok = Instant::now();
    for _ in 0..100 {
        let r = b
            .command(&[MotorCommand {
                robot: 0,
                left: 200,
                right: 200,
            }])
            .and_then(|()| b.advance(0.05));
        match r {
            Ok(()) => last_ok = Instant::now(),
            Err(e) => {
                err = Some(e);
                break;
            }
        }
    }
    let failed_at = Instant::now();
    let status = b.status();
    drop(b);
    let log = emu.log.clone();
    let r = emu.finish();

    let err = err.expect("the link must be lost");
    assert!(matches!(err, BackendError::LinkLost(_)), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("no reply") && msg.contains("reconnect"),
        "{msg}"
    );
    assert!(!status.connected);
    let cut = r.disconnected_at.expect("disconnected");
    let detect = failed_at.duration_since(cut);
    assert!(
        detect <= bound,
        "detected after {detect:?} (bound {bound:?})"
    );
    assert!(failed_at.duration_since(last_ok) <= bound);

    // The robot stopped by itself within 300 ms of its last valid command.
    let last_valid = r.last_valid_frame_at.unwrap();
    let stop = r
        .watchdog_stops
        .iter()
        .find(|s| s.robot == 0)
        .expect("watchdog stop");
    assert!(
        stop.after <= Duration::from_millis(300),
        "stopped {:?} after its last command",
        stop.after
    );
    assert!(stop.at.duration_since(last_valid) <= Duration::from_millis(300));
    let log = log.lock().unwrap();
    let zeroed = log
        .iter()
        .find(|(t, c)| *t >= stop.at && c[0].left == 0 && c[0].right == 0);
    assert!(zeroed.is_some(), "the world saw the stop");
    eprintln!(
        "disconnect: LinkLost {detect:?} after the cut; watchdog stop {:?} after the last command: {msg}",
        stop.after
    );
}

#[test]
fn hang_up_is_link_lost_quickly() {
    let faults = Faults {
        disconnect_after_frames: Some(10),
        hang_up: true,
        ..Faults::default()
    };
    let emu = emulate("hangup", 1, true, faults);
    let mut b = MicrobitBackend::open(host(&emu.link, true)).unwrap();
    let mut err = None;
    for _ in 0..50 {
        if let Err(e) = b.advance(0.05) {
            err = Some(e);
            break;
        }
    }
    let failed_at = Instant::now();
    drop(b);
    let r = emu.finish();
    let detect = failed_at.duration_since(r.disconnected_at.expect("hung up"));
    // A hang-up is seen at once (read error); only the reconnect attempt takes time.
    assert!(detect < Duration::from_millis(500), "{detect:?}");
    let err = err.expect("link lost");
    assert!(matches!(err, BackendError::LinkLost(_)), "{err}");
    assert!(err.to_string().contains("reconnect"), "{err}");
}

#[test]
fn reconnects_when_the_relay_comes_back() {
    let a = emulate("reconnect", 1, true, Faults::default());
    let link = a.link.clone();
    let mut o = host(&link, true);
    o.reconnect_attempts = 5;
    o.reconnect_wait = Duration::from_millis(100);
    let mut b = MicrobitBackend::open(o).unwrap();
    b.advance(0.05).unwrap();
    a.finish(); // unplugged: the link disappears
    let b_thread = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(150));
        emulate("reconnect", 1, true, Faults::default())
    });
    b.advance(0.05).expect("reconnected");
    assert!(b.stats().reconnects >= 1);
    assert!(b.status().connected);
    drop(b);
    b_thread.join().unwrap().finish();
}

#[test]
fn random_bytes_on_the_wire_do_not_hurt_the_emulator() {
    use rand::{RngExt, SeedableRng};
    use std::io::Write;
    let emu = emulate("garbage", 2, true, Faults::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    {
        let mut raw = std::fs::OpenOptions::new()
            .write(true)
            .open(&emu.link)
            .unwrap();
        for _ in 0..10_000 {
            let len = rng.random_range(0..120);
            let mut frame: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            frame.push(b'\n');
            raw.write_all(&frame).unwrap();
        }
    }
    let mut b = MicrobitBackend::open(host(&emu.link, true)).unwrap();
    let obs = b.observe().unwrap();
    assert_eq!(obs.poses.len(), 2);
    drop(b);
    let r = emu.finish();
    assert!(r.frames_bad > 9_000, "{r:?}");
}

#[test]
fn real_time_link_tolerates_corruption_and_drops() {
    let faults = Faults {
        drop_prob: 0.05,
        corrupt_prob: 0.10,
        seed: 11,
        ..Faults::default()
    };
    let emu = emulate("rtfaults", 1, false, faults);
    let mut o = host(&emu.link, false);
    o.reply_timeout = Duration::from_millis(25);
    let mut b = MicrobitBackend::open(o).unwrap();
    let start = b.observe().unwrap();
    for _ in 0..10 {
        b.command(&[MotorCommand {
            robot: 0,
            left: 255,
            right: 255,
        }])
        .unwrap();
        b.advance(0.08).unwrap();
    }
    let end = b.observe().unwrap();
    let stats = b.stats().clone();
    drop(b);
    let r = emu.finish();
    assert!(end.poses[0].x_m - start.poses[0].x_m > 0.2, "{end:?}");
    assert!(
        r.corrupted_in + r.corrupted_out > 0 && stats.retransmits > 0,
        "{stats:?}"
    );
    // Refreshes kept robot 0 going: it never fell to its watchdog while driven.
    assert!(r.watchdog_stops.is_empty(), "{:?}", r.watchdog_stops);
}

#[test]
fn open_checks_the_relays_radio_group() {
    let emu = emulate("group", 1, true, Faults::default());
    let mut o = host(&emu.link, true);
    o.radio_group = Some(7);
    let err = MicrobitBackend::open(o.clone())
        .err()
        .expect("group mismatch");
    assert!(
        err.to_string()
            .contains("radio group 42 but the experiment says 7"),
        "{err}"
    );
    o.radio_group = Some(42);
    let b = MicrobitBackend::open(o).unwrap();
    assert_eq!(b.stats().relay_radio_group, Some(42));
    drop(b);
    emu.finish();
}

#[test]
fn place_is_refused_by_a_world_that_cannot_place() {
    // PointWorld keeps Backend::place's default (like real cars): the emulator answers
    // `E,5`, as a real relay does, and the host reports a refusal, not a lost link.
    let emu = emulate("noplace", 1, true, Faults::default());
    let mut b = MicrobitBackend::open(host(&emu.link, true)).unwrap();
    let err = b
        .place(&[amrlab_engine::robot::Pose {
            x_m: 0.5,
            y_m: 0.5,
            heading_rad: 0.0,
        }])
        .unwrap_err();
    assert!(matches!(err, BackendError::Other(_)), "{err}");
    assert!(
        err.to_string().contains("refused 'W'") && err.to_string().contains("unsupported"),
        "{err}"
    );
    assert!(b.status().connected, "a refusal is not a lost link");
    drop(b);
    let r = emu.finish();
    assert_eq!(r.placements, 0);
}
