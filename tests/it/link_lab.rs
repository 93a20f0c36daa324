//! The link for a lab, over real pseudo-terminals against the emulator: the cars'
//! heartbeats, marker colours, the radio band, lockstep time in the emulator's watchdog,
//! and telemetry checks.

use crate::link_support;

use std::time::Duration;

use amrlab_engine::link::{Faults, MicrobitBackend, Rgb, TelemetryFault};
use amrlab_engine::robot::{Backend, BackendError, LinkStatus, MotorCommand, Observation, Pose};
use link_support::{PointWorld, drive, emulate, emulate_world, host};

fn go(robot: u8, left: i16, right: i16) -> MotorCommand {
    MotorCommand { robot, left, right }
}

#[test]
fn heartbeats_reach_the_host() {
    let emu = emulate("beats", 2, false, Faults::default());
    let mut b = MicrobitBackend::open(host(&emu.link, false)).unwrap();
    b.command(&[go(1, 100, 100)]).unwrap();
    for _ in 0..6 {
        b.advance(0.1).unwrap();
    }
    let cars = b.cars();
    let stats = b.stats().clone();
    // The status bar shows every car's heartbeat.
    let shown = b.status().cars;
    drop(b);
    assert_eq!(shown.len(), 2);
    assert!(shown.iter().all(|c| c.heard_s_ago.is_some_and(|s| s < 0.5)));
    let r = emu.finish();

    assert_eq!(cars.iter().map(|c| c.robot).collect::<Vec<_>>(), vec![0, 1]);
    for c in &cars {
        assert!(c.heartbeats >= 2, "{c:?}");
        assert!(c.age.unwrap() < Duration::from_millis(500), "{c:?}");
        assert_eq!(
            c.battery_mv, None,
            "the emulated cars, like the Tiny:bit, cannot measure it"
        );
    }
    assert_eq!(cars[0].commanded_seq, None);
    assert_eq!(cars[0].applied_seq, Some(0), "car 0 carried out nothing");
    let (applied, commanded) = (cars[1].applied_seq.unwrap(), cars[1].commanded_seq.unwrap());
    assert!(
        applied > 0 && applied <= commanded && commanded - applied < 20,
        "{:?}",
        cars[1]
    );
    assert_eq!(
        stats.heartbeats,
        cars.iter().map(|c| c.heartbeats).sum::<u64>()
    );
    assert!(r.heartbeats >= stats.heartbeats);
}

#[test]
fn lockstep_heartbeats_come_at_the_same_world_times_every_run() {
    let count = || {
        let emu = emulate("beats-lock", 3, true, Faults::default());
        let mut b = MicrobitBackend::open(host(&emu.link, true)).unwrap();
        let d = drive(&mut b, (1.0, 0.6), 0.05, 400).unwrap();
        let beats = b.stats().heartbeats;
        drop(b);
        emu.finish();
        (d, beats)
    };
    let (d1, n1) = count();
    let (d2, n2) = count();
    assert_eq!(d1, d2);
    assert_eq!(n1, n2);
    // One per car at world time 0, 0.2, 0.4, ... up to the end of the drive, and one
    // per car answering the ping of `open` (the world stands still then).
    let periods = (d1.time_s / 0.2 + 1e-9).floor() as u64 + 1;
    assert_eq!(n1, 3 * periods + 3, "{} s of world time", d1.time_s);
}

#[test]
fn marker_colours_and_the_radio_band_reach_the_relay() {
    let emu = emulate("markers", 2, true, Faults::default());
    let mut o = host(&emu.link, true);
    o.radio_band = 25;
    let mut b = MicrobitBackend::open(o).unwrap();
    assert_eq!(b.stats().relay_radio_band, Some(25), "open moved the relay");
    let (red, blue) = (Rgb::new(255, 0, 0), Rgb::new(0, 0, 255));
    b.set_markers(1, red, blue).unwrap();
    b.set_led(0, 0, 255, 0).unwrap();
    let err = b.set_radio_band(84).unwrap_err();
    assert!(err.to_string().contains("bands 0..=83"), "{err}");
    b.ping().unwrap();
    assert_eq!(
        b.stats().relay_radio_band,
        Some(25),
        "the pong reports the band"
    );
    drop(b);
    let r = emu.finish();
    assert_eq!(r.radio_band, 25);
    assert_eq!(r.markers[1], [red, blue], "front and rear apart");
    assert_eq!(r.markers[0], [Rgb::new(0, 255, 0); 2]);
}

/// 10 lockstep steps: robot 1 driven once and held, robot 0 commanded each step. Returns
/// both final poses.
fn held_run(tag: &str, faults: Faults) -> (Vec<Pose>, amrlab_engine::link::EmulatorReport, u64) {
    let emu = emulate(tag, 2, true, faults);
    let mut o = host(&emu.link, true);
    o.reply_timeout = Duration::from_millis(300);
    o.reply_budget = Duration::from_secs(3);
    let mut b = MicrobitBackend::open(o).unwrap();
    b.command(&[go(1, 200, 200)]).unwrap();
    for _ in 0..10 {
        b.command(&[go(0, 150, 120)]).unwrap();
        b.advance(0.05).unwrap();
    }
    let poses = b.observe().unwrap().poses;
    let retransmits = b.stats().retransmits;
    drop(b);
    (poses, emu.finish(), retransmits)
}

#[test]
fn lockstep_slow_and_lossy_link_never_stops_the_motors_and_keeps_the_run() {
    let (clean, r0, _) = held_run("held-clean", Faults::default());
    // Every frame answered 100 ms late and 10% lost each way: more than the 250 ms
    // watchdog of wall-clock time passes between two commands for a robot.
    let faults = Faults {
        delay: Duration::from_millis(100),
        drop_prob: 0.1,
        seed: 4,
        ..Faults::default()
    };
    let (slow, r1, retransmits) = held_run("held-slow", faults);
    assert!(
        r1.dropped_in + r1.dropped_out > 0 && retransmits > 0,
        "{r1:?}"
    );
    assert!(r0.watchdog_stops.is_empty(), "{:?}", r0.watchdog_stops);
    assert!(r1.watchdog_stops.is_empty(), "{:?}", r1.watchdog_stops);
    assert_eq!(slow, clean, "the same run");
    // Robot 1 drove all 0.5 s of world time: 200/255 of 0.5 m/s from x = 0.2.
    let want = 0.2 + 200.0 / 255.0 * link_support::V_MAX * 0.5;
    assert!(
        (clean[1].x_m - want).abs() < 1e-4,
        "robot 1: {:?}",
        clean[1]
    );
}

#[test]
fn lockstep_watchdog_stops_a_car_after_250_ms_of_world_time() {
    let emu = emulate("lock-dog", 1, true, Faults::default());
    let mut o = host(&emu.link, true);
    o.refresh = Duration::from_secs(10); // the host never refreshes
    let mut b = MicrobitBackend::open(o).unwrap();
    let start = b.observe().unwrap().poses[0];
    b.command(&[go(0, 255, 255)]).unwrap();
    for _ in 0..4 {
        b.advance(0.15).unwrap();
    }
    let end = b.observe().unwrap().poses[0];
    drop(b);
    let r = emu.finish();
    // 0.5 m/s for exactly 0.25 s of world time, though the steps were 0.15 s.
    assert!(
        (end.x_m - start.x_m - 0.125).abs() < 1e-5,
        "{start:?} -> {end:?}"
    );
    assert_eq!(r.watchdog_stops.len(), 1, "{:?}", r.watchdog_stops);
    assert_eq!(r.watchdog_stops[0].after, Duration::from_millis(250));
}

/// A world whose clock reads 10^30 s once, on its `forge_at`th observation: the emulator
/// then sends telemetry with `time_us = u64::MAX`.
struct ForgedClock {
    inner: PointWorld,
    calls: u32,
    forge_at: u32,
}

impl Backend for ForgedClock {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        self.calls += 1;
        let mut o = self.inner.observe()?;
        if self.calls == self.forge_at {
            o.time_s = 1e30;
        }
        Ok(o)
    }
    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        self.inner.command(cmds)
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        self.inner.advance(dt_s)
    }
    fn stop_all(&mut self) {
        self.inner.stop_all()
    }
    fn status(&self) -> LinkStatus {
        self.inner.status()
    }
}

#[test]
fn a_forged_clock_is_a_link_fault_not_a_jump_in_time() {
    let inner = PointWorld::new(1);
    let log = inner.log.clone();
    let world = ForgedClock {
        inner,
        calls: 0,
        forge_at: 8,
    };
    let emu = emulate_world("forged", Box::new(world), log, true, Faults::default());
    let mut b = MicrobitBackend::open(host(&emu.link, true)).unwrap();
    let mut times = Vec::new();
    for _ in 0..20 {
        b.command(&[go(0, 100, 100)]).unwrap();
        b.advance(0.05).unwrap();
        times.push(b.observe().unwrap().time_s);
    }
    let stats = b.stats().clone();
    drop(b);
    emu.finish();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
    assert!(*times.last().unwrap() < 1.5, "{times:?}");
    assert_eq!(stats.telemetry_faults, 1, "{stats:?}");
    assert!(
        matches!(
            stats.last_telemetry_fault,
            Some(TelemetryFault::Implausible {
                time_us: u64::MAX,
                ..
            })
        ),
        "{stats:?}"
    );
}
