//! Plausibility of every pose: what a pose source reports is compared with what the
//! commanded wheel speeds predict, so a frozen camera, a stuck tracker or drifting
//! telemetry stops the cars instead of driving them blind.
//!
//! CHOICE (the bounds, all in metres and seconds), checked at every observation over the
//! last [`Plausibility::window_s`] (1 s) of it, once it spans `min_span_s` (0.3 s): the
//! poses of the window's start carried along the commands given since (the drive model)
//! is where the car should be now;
//! - "pose disagrees with motion": it is farther than `error_m` (0.05 m) + `error_frac`
//!   (0.35) x the predicted displacement from there (a car's motor model is off by up to
//!   a third before `amrlab rig identify`);
//! - "pose frozen": the same, and over the last `frozen_s` (0.3 s) the pose moved less
//!   than 5 mm while the commands moved it more than 3 cm; also on its own, whatever
//!   the error;
//! - "pose jumps": between two observations the pose moves more than `jump_m` (0.15 m)
//!   beyond its prediction.

use crate::robot::kinematics::{DriveParams, integrate};
use crate::robot::{BackendError, MotorCommand, Observation, Pose};

/// The bounds of the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct Plausibility {
    pub drive: DriveParams,
    /// Car k's own drive train where it differs (`[[robot.car_drive]]`); `drive` beyond.
    pub car_drives: Vec<DriveParams>,
    pub window_s: f64,
    pub min_span_s: f64,
    pub error_m: f64,
    pub error_frac: f64,
    pub frozen_s: f64,
    pub jump_m: f64,
}

impl Plausibility {
    pub fn new(drive: DriveParams) -> Plausibility {
        Plausibility {
            drive,
            car_drives: Vec::new(),
            window_s: 1.0,
            min_span_s: 0.3,
            error_m: 0.05,
            error_frac: 0.35,
            frozen_s: 0.3,
            jump_m: 0.15,
        }
    }
}

/// One observation of a car, and the body velocity commanded from it to the next.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    pose: Pose,
    motion: (f64, f64),
}

/// The running check of a link's poses.
#[derive(Debug, Clone)]
pub(super) struct PoseCheck {
    limits: Plausibility,
    cars: Vec<std::collections::VecDeque<Sample>>,
}

fn dist(a: &Pose, b: &Pose) -> f64 {
    (a.x_m - b.x_m).hypot(a.y_m - b.y_m)
}

/// `samples[from]`'s pose carried along the commands up to time `t`.
fn carried(samples: &std::collections::VecDeque<Sample>, from: usize, t: f64) -> Pose {
    let mut p = samples[from].pose;
    for i in from..samples.len() {
        let end = samples.get(i + 1).map_or(t, |n| n.t).min(t);
        let (v, w) = samples[i].motion;
        p = integrate(p, v, w, (end - samples[i].t).max(0.0));
    }
    p
}

impl PoseCheck {
    pub(super) fn new(limits: Plausibility) -> PoseCheck {
        PoseCheck {
            limits,
            cars: Vec::new(),
        }
    }

    /// Start afresh (the robots were placed).
    pub(super) fn reset(&mut self) {
        self.cars.clear();
    }

    /// Check `obs`; `held(k)` is car k's command in effect since the last observation.
    pub(super) fn observe(
        &mut self,
        obs: &Observation,
        held: &dyn Fn(usize) -> Option<MotorCommand>,
    ) -> Result<(), BackendError> {
        let l = &self.limits;
        if self.cars.len() < obs.poses.len() {
            self.cars.resize(obs.poses.len(), Default::default());
        }
        let t = obs.time_s;
        for (k, pose) in obs.poses.iter().enumerate() {
            let samples = &mut self.cars[k];
            if let Some(last) = samples.back_mut() {
                if t <= last.t {
                    continue;
                }
                last.motion = held(k).map_or((0.0, 0.0), |c| {
                    let d = l.car_drives.get(k).unwrap_or(&l.drive);
                    d.body_velocity(d.wheel_speed_mps(c.left), d.wheel_speed_mps(c.right))
                });
                let n = samples.len();
                let step = carried(samples, n - 1, t);
                let jump = dist(pose, &step);
                if jump > l.jump_m {
                    return Err(fault(format!(
                        "pose jumps: robot {k} moved {jump:.2} m beyond its commanded motion \
                         in {:.2} s (more than {:.2} m)",
                        t - samples[n - 1].t,
                        l.jump_m
                    )));
                }
            }
            samples.push_back(Sample {
                t,
                pose: *pose,
                motion: (0.0, 0.0),
            });
            while samples.len() > 2 && t - samples[1].t >= l.window_s {
                samples.pop_front();
            }
            let span = t - samples[0].t;
            if span + 1e-9 < l.min_span_s {
                continue;
            }
            let want_at = carried(samples, 0, t);
            let want = dist(&want_at, &samples[0].pose);
            let off = dist(pose, &want_at);
            // Over the last frozen_s: how far the pose and its commands went.
            let recent = samples
                .iter()
                .position(|s| t - s.t <= l.frozen_s + 1e-9)
                .unwrap_or(samples.len() - 1);
            let frozen = t - samples[recent].t + 1e-9 >= l.frozen_s
                && dist(pose, &samples[recent].pose) < 0.005
                && dist(&carried(samples, recent, t), &samples[recent].pose) > 0.03;
            if frozen {
                return Err(fault(format!(
                    "pose frozen: robot {k} was commanded {:.2} m in the last {:.2} s but its \
                     pose did not move",
                    dist(&carried(samples, recent, t), &samples[recent].pose),
                    t - samples[recent].t
                )));
            }
            if off > l.error_m + l.error_frac * want {
                return Err(fault(format!(
                    "pose disagrees with motion: robot {k} is {off:.2} m from where its \
                     commands put it over the last {span:.2} s (allowed {:.2} m + {:.2} x \
                     {want:.2} m)",
                    l.error_m, l.error_frac
                )));
            }
        }
        Ok(())
    }
}

fn fault(m: String) -> BackendError {
    BackendError::LinkLost(format!("{m}; every car was stopped"))
}
