//! Lying telemetry on the emulator's pseudo-terminal (the emulator's own fault: robot 0's
//! reported pose frozen, or drifting, while the real one goes on): the plausibility
//! check stops every car and fails with the reason within a second of the fault.

use crate::link_support;

use amrlab_engine::link::microbit::Plausibility;
use amrlab_engine::link::{Faults, MicrobitBackend};
use amrlab_engine::robot::kinematics::DriveParams;
use amrlab_engine::robot::{Backend, MotorCommand};
use link_support::{TRACK_M, V_MAX, emulate, host};

/// PointWorld's own drive: linear, no dead band.
fn point_drive() -> DriveParams {
    DriveParams {
        max_speed_mps: V_MAX,
        wheel_base_m: TRACK_M,
        dead_band: 0,
    }
}

/// Drive robot 0 at (left, right) in lockstep 50 ms ticks until the backend fails;
/// the world time of the failure and its message.
fn drive_until_fault(
    faults: Faults,
    left: i16,
    right: i16,
) -> (f64, String, link_support::Running) {
    let emu = emulate("faults", 1, true, faults);
    let mut o = host(&emu.link, true);
    o.plausibility = Some(Plausibility::new(point_drive()));
    let mut b = MicrobitBackend::open(o).unwrap();
    let mut t = 0.0;
    let msg = loop {
        let step = b.observe().and_then(|_| {
            b.command(&[MotorCommand {
                robot: 0,
                left,
                right,
            }])?;
            b.advance(0.05)
        });
        if let Err(e) = step {
            break e.to_string();
        }
        t += 0.05;
        assert!(t < 10.0, "never noticed");
    };
    drop(b);
    (t, msg, emu)
}

#[test]
fn frozen_or_drifting_telemetry_stops_every_car_within_a_second() {
    // Honest telemetry: 3 s of driving, no complaint.
    let emu = emulate("faults-ok", 1, true, Faults::default());
    let mut o = host(&emu.link, true);
    o.plausibility = Some(Plausibility::new(point_drive()));
    let mut b = MicrobitBackend::open(o).unwrap();
    for _ in 0..60 {
        b.observe().unwrap();
        b.command(&[MotorCommand {
            robot: 0,
            left: 120,
            right: 100,
        }])
        .unwrap();
        b.advance(0.05).unwrap();
    }
    drop(b);
    emu.finish();

    let frozen = Faults {
        freeze_pose_after_s: Some(1.0),
        ..Faults::default()
    };
    let (t, msg, emu) = drive_until_fault(frozen, 120, 120);
    let log = emu.log.clone();
    emu.finish();
    eprintln!("frozen pose: noticed at {t:.2} s (fault at 1.0 s): {msg}");
    assert!(msg.contains("pose frozen: robot 0"), "{msg}");
    assert!(msg.contains("every car was stopped"), "{msg}");
    assert!(t - 1.0 <= 1.0, "within a second: {t}");
    let last = log.lock().unwrap().last().unwrap().1.clone();
    assert!(last.iter().all(|c| c.left == 0 && c.right == 0), "{last:?}");

    // Standing still while the reported pose drifts at 0.2 m/s.
    let drift = Faults {
        drift_m_s: 0.2,
        drift_after_s: 0.5,
        ..Faults::default()
    };
    let (t, msg, emu) = drive_until_fault(drift, 0, 0);
    emu.finish();
    eprintln!("drift: noticed at {t:.2} s (fault at 0.5 s): {msg}");
    assert!(msg.contains("pose disagrees with motion: robot 0"), "{msg}");
    assert!(t - 0.5 <= 1.0, "within a second: {t}");

    // Driving while it drifts sideways to the motion... along +x at 0.2 m/s too.
    let (t, msg, emu) = drive_until_fault(
        Faults {
            drift_m_s: 0.2,
            drift_after_s: 0.5,
            ..Faults::default()
        },
        100,
        100,
    );
    emu.finish();
    eprintln!("drift while driving: noticed at {t:.2} s: {msg}");
    assert!(msg.contains("pose disagrees with motion"), "{msg}");
    assert!(t - 0.5 <= 1.0, "within a second: {t}");
}
