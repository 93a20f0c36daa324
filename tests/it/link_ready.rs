//! The ready check and the watch on the cars (`MicrobitBackend::ready`) against the
//! emulator: it passes with every car heard and its markers confirmed, re-sends a marker
//! frame the radio lost until the car's heartbeat echoes it, refuses a duplicated id and
//! a wrong firmware version naming the car, and a car that dies during a run stops
//! every car within the silence limit (0.5 s) plus one heartbeat period.

use crate::link_support;

use std::time::{Duration, Instant};

use amrlab_engine::link::protocol::Rgb;
use amrlab_engine::link::{EmulatedCars, MicrobitBackend, ReadyCheck};
use amrlab_engine::robot::{Backend, MotorCommand};
use link_support::{PointWorld, emulate_cars, host};

const RED: Rgb = Rgb::new(255, 20, 20);
const GREEN: Rgb = Rgb::new(20, 255, 40);
const BLUE: Rgb = Rgb::new(20, 40, 255);
const YELLOW: Rgb = Rgb::new(255, 220, 0);

fn check(robots: usize) -> ReadyCheck {
    let mut c = ReadyCheck::new(
        robots,
        amrlab_engine::link::emulator::ROBOT_FIRMWARE_VERSION,
    );
    c.markers = vec![(RED, GREEN), (BLUE, YELLOW)][..robots].to_vec();
    c
}

fn start(tag: &str, cars: EmulatedCars) -> (link_support::Running, MicrobitBackend) {
    let world = PointWorld::new(2);
    let log = world.log.clone();
    let emu = emulate_cars(tag, Box::new(world), log, false, Default::default(), cars);
    let b = MicrobitBackend::open(host(&emu.link, false)).unwrap();
    (emu, b)
}

#[test]
fn ready_when_every_car_is_heard_and_a_lost_marker_frame_is_sent_again() {
    let (emu, mut b) = start("ready-ok", EmulatedCars::default());
    b.ready(&check(2)).expect("ready");
    drop(b);
    let r = emu.finish();
    assert_eq!(r.markers[0], [RED, GREEN]);
    assert_eq!(r.markers[1], [BLUE, YELLOW]);

    // The radio loses car 1's first two marker frames: sent again until confirmed.
    let cars = EmulatedCars {
        lost_marker_frames: Some((1, 2)),
        ..EmulatedCars::default()
    };
    let (emu, mut b) = start("ready-lost", cars);
    let t0 = Instant::now();
    b.ready(&check(2)).expect("ready once re-sent");
    let took = t0.elapsed();
    drop(b);
    let r = emu.finish();
    assert_eq!(r.markers[1], [BLUE, YELLOW], "shown at last");
    eprintln!(
        "ready with two marker frames lost: {:.0} ms",
        took.as_secs_f64() * 1e3
    );
}

#[test]
fn a_duplicated_id_a_wrong_firmware_or_serial_and_a_dark_car_are_refused_by_name() {
    let dup = EmulatedCars {
        duplicate_id: Some((1, 0)),
        ..EmulatedCars::default()
    };
    let (emu, mut b) = start("ready-dup", dup);
    let e = b.ready(&check(2)).unwrap_err().to_string();
    drop(b);
    emu.finish();
    assert!(e.contains("id 0 is claimed by two cars, serials"), "{e}");

    let old = EmulatedCars {
        firmware_version: 1,
        ..EmulatedCars::default()
    };
    let (emu, mut b) = start("ready-old", old);
    let e = b.ready(&check(2)).unwrap_err().to_string();
    drop(b);
    emu.finish();
    assert!(
        e.contains("robot 0 (serial 9E370000) runs firmware version 1, this amrlab needs 2"),
        "{e}"
    );

    let (emu, mut b) = start("ready-serial", EmulatedCars::default());
    let mut c = check(2);
    c.serials = vec![0x9E37_0000, 0x1234_5678];
    let e = b.ready(&c).unwrap_err().to_string();
    drop(b);
    emu.finish();
    assert!(
        e.contains("robot 1 is the car of serial 9E371111, but [robot] cars says 12345678"),
        "{e}"
    );

    // A car whose marker frames are all lost never confirms: refused at the timeout.
    let dark = EmulatedCars {
        lost_marker_frames: Some((0, u32::MAX)),
        ..EmulatedCars::default()
    };
    let (emu, mut b) = start("ready-dark", dark);
    let mut c = check(2);
    c.timeout = Duration::from_millis(800);
    let e = b.ready(&c).unwrap_err().to_string();
    drop(b);
    emu.finish();
    assert!(
        e.contains("robot 0 (serial 9E370000) does not confirm its marker colours"),
        "{e}"
    );
}

#[test]
fn a_car_that_dies_during_a_run_stops_every_car_at_once() {
    let cars = EmulatedCars {
        dies_after: Some((1, Duration::from_millis(1500))),
        ..EmulatedCars::default()
    };
    let world = PointWorld::new(2);
    let log = world.log.clone();
    let emu = emulate_cars(
        "ready-dies",
        Box::new(world),
        log.clone(),
        false,
        Default::default(),
        cars,
    );
    let mut b = MicrobitBackend::open(host(&emu.link, false)).unwrap();
    let started = Instant::now(); // the emulator started just before
    b.ready(&check(2)).expect("ready");
    let go = [0u8, 1].map(|robot| MotorCommand {
        robot,
        left: 80,
        right: 80,
    });
    let err = loop {
        match b.command(&go).and_then(|()| b.advance(0.05)) {
            Ok(()) => {}
            Err(e) => break e,
        }
        assert!(started.elapsed() < Duration::from_secs(5), "never noticed");
    };
    let noticed = started.elapsed();
    drop(b);
    emu.finish();
    let msg = err.to_string();
    assert!(
        msg.contains("robot 1 (serial 9E371111) silent for"),
        "{msg}"
    );
    assert!(msg.contains("every car was stopped"), "{msg}");
    // Its last heartbeat came at most one period (0.2 s) before it died.
    let after_death = noticed.saturating_sub(Duration::from_millis(1500));
    eprintln!(
        "a dead car noticed {:.0} ms after it died",
        after_death.as_secs_f64() * 1e3
    );
    assert!(after_death <= Duration::from_millis(600), "{after_death:?}");
    let log = log.lock().unwrap();
    let (_, last) = log.last().unwrap();
    assert!(
        last.iter().all(|c| c.left == 0 && c.right == 0),
        "every car stopped: {last:?}"
    );
}
