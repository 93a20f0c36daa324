//! `amrlab rig identify`: each car's dead band, gain, top speed and wheel base, from what
//! the camera sees it do.
//!
//! Straight drives: at each motor level the car drives forward for a time `D` (chosen so
//! that it covers about `travel_m`), stops, and drives back as long. Its speed is the
//! displacement between the rests before and after, along its heading, over `D`: for a
//! motor that follows its command with a lag (a first-order response), the area under the
//! speed of a pulse is exactly speed x `D`, so the start and the coasting cancel, and
//! the rest poses (averaged over a few frames, [`IdentifyOptions::settle_s`] after the
//! stop plus the camera's latency) are all the camera must give. The speeds at all levels
//! are fitted to the drive model ([`super::fit::dead_band`]).
//!
//! Spins: with that model, the car spins on the spot (`c`, `-c`) at levels chosen for a
//! few turn rates, each long enough for about a quarter turn, and back; the heading
//! change between rests over `D` against the fitted wheel speed gives the wheel base
//! ([`super::fit::wheel_base`]).

use super::fit::{self, DeadBandFit, SpeedSample, TurnSample};
use super::{Rig, RigError};
use crate::robot::Pose;
use crate::robot::kinematics::{DriveParams, FULL_COMMAND, wrap_angle};

/// What to drive.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    /// Motor levels of the straight drives (default 25, 35, 50, 70, 100, 150, 200, 255).
    pub levels: Vec<i16>,
    /// Turn rates of the spins, rad/s (default 2 and 4).
    pub turn_rates: Vec<f64>,
    /// Each straight drive aims at about this distance, m (default 0.15).
    pub travel_m: f64,
    /// After a stop, wait the camera's latency and this long before the rest pose, s
    /// (default 0.3: the car has stopped coasting).
    pub settle_s: f64,
    /// The camera's delay, s (the calibration's `latency_ms`).
    pub latency_s: f64,
    /// Frames averaged for a rest pose (default 3).
    pub rest_frames: usize,
    /// Lockstep: world time per step, s (default 0.05; at most 0.1, under the cars'
    /// watchdog of 0.25 s).
    pub step_s: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            levels: vec![25, 35, 50, 70, 100, 150, 200, 255],
            turn_rates: vec![2.0, 4.0],
            travel_m: 0.15,
            settle_s: 0.3,
            latency_s: 0.0,
            rest_frames: 3,
            step_s: 0.05,
        }
    }
}

/// Shortest and longest drive, s.
const DRIVE_S: (f64, f64) = (0.25, 1.5);
/// A displacement below this is no motion, m (the tracker's noise is about a mm).
const STILL_M: f64 = 0.003;

/// One drive between two rests.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Drive {
    pub left: i16,
    pub right: i16,
    pub duration_s: f64,
    pub from: Pose,
    pub to: Pose,
    /// Along the heading at `from` over the duration, m/s (spins: 0).
    pub speed_mps: f64,
    /// Heading change over the duration, rad/s.
    pub turn_rad_s: f64,
}

/// One car's measurement and fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CarFit {
    pub car: usize,
    pub straight: Vec<Drive>,
    pub spins: Vec<Drive>,
    pub fit: DeadBandFit,
    /// From the spins; `None` without one.
    pub wheel_base_m: Option<f64>,
}

impl CarFit {
    /// The fit as the car's drive train (`[[robot.car_drive]]`): the dead band rounded
    /// to the whole motor units the model takes.
    pub fn drive(&self, base: &DriveParams) -> DriveParams {
        DriveParams {
            max_speed_mps: self.fit.top_speed_mps,
            wheel_base_m: self.wheel_base_m.unwrap_or(base.wheel_base_m),
            dead_band: self.fit.dead_band.round().clamp(0.0, 254.0) as i16,
        }
    }
}

/// Identify car `k`, which stands with room to drive `travel_m` and more either way
/// along its heading. `progress` hears each drive as it ends.
pub fn identify(
    rig: &mut Rig,
    k: usize,
    opts: &IdentifyOptions,
    progress: &mut dyn FnMut(&Drive),
) -> Result<CarFit, RigError> {
    if k >= rig.cars() {
        return Err(RigError::Camera(format!(
            "car {k} has no markers: the rig knows cars 0..{}",
            rig.cars()
        )));
    }
    let guess = DriveParams::default();
    let mut straight = Vec::new();
    let mut at = rest(rig, k, opts)?;
    for &c in &opts.levels {
        let c = c.clamp(1, FULL_COMMAND);
        let v = guess.wheel_speed_mps(c);
        let d = if v > 0.0 { opts.travel_m / v } else { 1.0 };
        let d = d.clamp(DRIVE_S.0, DRIVE_S.1);
        for sign in [1, -1] {
            let drive = run(rig, k, (sign * c, sign * c), d, &at, opts)?;
            at = drive.to;
            progress(&drive);
            straight.push(drive);
        }
    }
    let samples: Vec<SpeedSample> = straight
        .iter()
        .map(|d| SpeedSample {
            command: f64::from(d.left.abs()),
            speed_mps: d.speed_mps.abs(),
        })
        .collect();
    let fit = fit::dead_band(&samples).ok_or_else(|| {
        RigError::Camera(format!(
            "car {k} moved at fewer than two of the levels {:?}: is it switched on, its \
             battery charged, and does it stand free?",
            opts.levels
        ))
    })?;
    let mut spins = Vec::new();
    let mut turns = Vec::new();
    for &rate in &opts.turn_rates {
        // The level whose wheel speed turns at `rate` with the usual wheel base.
        let wheel = rate.abs() * guess.wheel_base_m / 2.0;
        let c = (fit.dead_band + wheel / fit.gain.max(1e-9)).ceil();
        let c = c.clamp(1.0, f64::from(FULL_COMMAND)) as i16;
        let d = (std::f64::consts::FRAC_PI_2 / rate.abs()).clamp(0.2, DRIVE_S.1);
        for sign in [1, -1] {
            let drive = run(rig, k, (sign * c, -sign * c), d, &at, opts)?;
            at = drive.to;
            progress(&drive);
            turns.push(TurnSample {
                command: f64::from(c),
                wheel_speed_mps: fit.speed_mps(f64::from(c)),
                turn_rad_s: drive.turn_rad_s,
            });
            spins.push(drive);
        }
    }
    Ok(CarFit {
        car: k,
        straight,
        spins,
        fit,
        wheel_base_m: fit::wheel_base(&turns),
    })
}

/// Drive car `k` at `(left, right)` for `d` s from its rest `from`, stop, and measure.
fn run(
    rig: &mut Rig,
    k: usize,
    (left, right): (i16, i16),
    d: f64,
    from: &Pose,
    opts: &IdentifyOptions,
) -> Result<Drive, RigError> {
    let step = opts.step_s.clamp(0.001, 0.1);
    // Lockstep: a whole number of steps, so the drive lasts what it says.
    let d = if rig.lockstep() {
        (d / step).round().max(1.0) * step
    } else {
        d
    };
    rig.drive(k, left, right)?;
    let t0 = rig.now();
    rig.wait_unseen(d, step)?;
    rig.drive(k, 0, 0)?;
    let duration_s = rig.now() - t0;
    let to = rest(rig, k, opts)?;
    let (dx, dy) = (to.x_m - from.x_m, to.y_m - from.y_m);
    let along = dx * from.heading_rad.cos() + dy * from.heading_rad.sin();
    let spin = left == -right;
    let moved = dx.hypot(dy) >= STILL_M;
    Ok(Drive {
        left,
        right,
        duration_s,
        from: *from,
        to,
        speed_mps: if spin || !moved {
            0.0
        } else {
            along / duration_s
        },
        turn_rad_s: wrap_angle(to.heading_rad - from.heading_rad) / duration_s,
    })
}

/// Car `k`'s pose at rest: after the latency and the settling time, the mean of
/// [`IdentifyOptions::rest_frames`] frames that find it.
fn rest(rig: &mut Rig, k: usize, opts: &IdentifyOptions) -> Result<Pose, RigError> {
    let step = opts.step_s.clamp(0.001, 0.1);
    rig.wait_unseen(opts.latency_s + opts.settle_s, step)?;
    // The car may be far from where the tracker last saw it: acquire it afresh.
    rig.reacquire()?;
    let start = rig.now();
    let mut seen: Vec<Pose> = Vec::new();
    while seen.len() < opts.rest_frames.max(1) {
        if rig.now() - start > super::FIRST_FRAME_S {
            let m = rig.markers()[k];
            return Err(RigError::Camera(format!(
                "car {k} ({} front, {} rear LED) found in {} of {} frames in {:.1} s: is it \
                 in view, its LEDs lit? (it may have driven out of the picture: give it \
                 more room)",
                m.front.name,
                m.rear.name,
                seen.len(),
                opts.rest_frames,
                rig.now() - start
            )));
        }
        for f in rig.wait(step, step)? {
            let cars = rig.track(&f)?;
            if let Some(m) = cars.get(k).filter(|c| !c.lost).and_then(|c| c.metres) {
                seen.push(Pose {
                    x_m: m.x_m,
                    y_m: m.y_m,
                    heading_rad: m.heading_rad,
                });
            }
        }
    }
    let n = seen.len() as f64;
    let (s, c) = seen.iter().fold((0.0, 0.0), |(s, c), p| {
        (s + p.heading_rad.sin(), c + p.heading_rad.cos())
    });
    Ok(Pose {
        x_m: seen.iter().map(|p| p.x_m).sum::<f64>() / n,
        y_m: seen.iter().map(|p| p.y_m).sum::<f64>() / n,
        heading_rad: s.atan2(c),
    })
}
