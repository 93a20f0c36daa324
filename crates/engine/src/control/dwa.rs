//! The `dwa` controller: a dynamic window (Fox, Burgard & Thrun, "The dynamic window
//! approach to collision avoidance", 1997; Nav2's DWB, whose critics are small scored terms
//! with one weight each). Every tick:
//!
//! 1. Samples: `speed_samples` forward speeds from 0 to the cruise speed times
//!    `turn_samples` turn rates within +-`max_turn_rate_rad_s`, narrowed to what the
//!    accelerations reach in one control period (the window), plus the cone controller's
//!    Eq. 21 answers to the most imminent threat (seed sec. 4.5) converted to a speed and
//!    turn rate.
//! 2. Each sample is rolled out with the differential drive's kinematics (the arc of a
//!    constant speed and turn rate) over `rollout_s`, at the prediction's step. A sample
//!    whose arc comes within `static_clearance_m` of a blocked cell or the map's edge, or
//!    within reach of a predicted obstacle, is rejected.
//! 3. The rest are scored: `progress` (route length gained by the arc's end), `path` (the
//!    arc end's distance from the route, in cells, up to 2), `heading`
//!    (the end heading against the route's direction a look-ahead on), `clearance` (the
//!    smallest predicted gap to an obstacle, capped at `clearance_cap_m`), `speed`, and
//!    `smoothness` (the change of turn rate from the last command), each normalised to
//!    about 0..1 and weighted. The best is commanded; with none safe the AMR stops and
//!    reports the obstacle that blocked most samples.
//!
//! Its mode is `avoid` when the best safe sample differs from the best one with the
//! obstacles left out (they changed the choice), else `follow`.

use super::cone::{ConeController, ConeParams, Motion2};
use super::route::point_clear;
use super::{
    ControlInput, ControlMode, ControlOutput, ControllerSetup, LocalController, wheel_commands,
};
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::Pose;
use crate::robot::kinematics::{integrate, wrap_angle};
use nalgebra::Vector2;

/// `[execution.controller] kind = "dwa"`.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DwaParams {
    /// Forward speeds sampled, from 0 to the cruise speed (CHOICE 6).
    pub speed_samples: u32,
    /// Turn rates sampled, evenly within +-`max_turn_rate_rad_s` (CHOICE 13, odd so that
    /// straight ahead is one).
    pub turn_samples: u32,
    /// The fastest turn sampled, rad/s (CHOICE 4; the Tiny:bit turns 11 rad/s at most at
    /// cruise).
    pub max_turn_rate_rad_s: f64,
    /// The window: speed change in one period at most this times the period, m/s^2
    /// (CHOICE 4: the cruise speed in about 0.1 s).
    pub max_accel_mps2: f64,
    /// ... and turn-rate change, rad/s^2 (CHOICE 40).
    pub max_turn_accel_rad_s2: f64,
    /// How far ahead each arc is rolled out, s (CHOICE 1).
    pub rollout_s: f64,
    /// Arcs must keep this far from blocked cells and the map's edge, m (CHOICE 0.01: the
    /// command is rounded to whole motor units, so the robot drives a little off its arc).
    pub static_clearance_m: f64,
    /// Weight of the route length gained (CHOICE 1).
    pub progress: f64,
    /// Weight against the arc end's distance from the route (CHOICE 1).
    pub path: f64,
    /// Weight of the end heading toward the route ahead (CHOICE 0.5).
    pub heading: f64,
    /// Weight of the smallest predicted gap to an obstacle (CHOICE 0.5).
    pub clearance: f64,
    /// The gap beyond which clearance scores no more, m (CHOICE 0.2).
    pub clearance_cap_m: f64,
    /// Weight of the forward speed (CHOICE 0.2).
    pub speed: f64,
    /// Weight against changing the turn rate (CHOICE 0.1).
    pub smoothness: f64,
    /// The route point the heading term aims at, this far along from the nearest, m
    /// (CHOICE 0.15).
    pub lookahead_m: f64,
}

impl Default for DwaParams {
    fn default() -> Self {
        DwaParams {
            speed_samples: 6,
            turn_samples: 13,
            max_turn_rate_rad_s: 4.0,
            max_accel_mps2: 4.0,
            max_turn_accel_rad_s2: 40.0,
            rollout_s: 1.0,
            static_clearance_m: 0.01,
            progress: 1.0,
            path: 1.0,
            heading: 0.5,
            clearance: 0.5,
            clearance_cap_m: 0.2,
            speed: 0.2,
            smoothness: 0.1,
            lookahead_m: 0.15,
        }
    }
}

impl super::ControllerParams for DwaParams {
    fn build(&self, setup: &ControllerSetup) -> Box<dyn LocalController> {
        Box::new(DwaController::new(self.clone(), setup.clone()))
    }
    fn ranges() -> &'static RangeTable {
        const RANGES: RangeTable = RangeTable {
            keys: &[
                KeyRange::whole("speed_samples", 2, 100, "samples"),
                KeyRange::whole("turn_samples", 1, 201, "samples"),
                KeyRange::above("max_turn_rate_rad_s", 0.0, 100.0, "rad/s"),
                KeyRange::above("max_accel_mps2", 0.0, 1000.0, "m/s^2"),
                KeyRange::above("max_turn_accel_rad_s2", 0.0, 10_000.0, "rad/s^2"),
                KeyRange::above("rollout_s", 0.0, 10.0, "s"),
                KeyRange::real("static_clearance_m", 0.0, 1.0, "m"),
                KeyRange::real("progress", 0.0, 1000.0, "weight"),
                KeyRange::real("path", 0.0, 1000.0, "weight"),
                KeyRange::real("heading", 0.0, 1000.0, "weight"),
                KeyRange::real("clearance", 0.0, 1000.0, "weight"),
                KeyRange::above("clearance_cap_m", 0.0, 10.0, "m"),
                KeyRange::real("speed", 0.0, 1000.0, "weight"),
                KeyRange::real("smoothness", 0.0, 1000.0, "weight"),
                KeyRange::real("lookahead_m", 0.0, 10.0, "m"),
            ],
            tables: &[],
        };
        &RANGES
    }
}

pub struct DwaController {
    p: DwaParams,
    setup: ControllerSetup,
    /// The cone, for its Eq. 21 samples.
    cone: ConeController,
    /// The last commanded speed and turn rate.
    last: (f64, f64),
}

/// One sample's verdict.
struct Judged {
    v: f64,
    omega: f64,
    /// `None`: rejected (with the obstacle that rejected it, if one did).
    score: Result<f64, Option<usize>>,
    /// The score without the obstacles (rejections by static cells only).
    free_score: Option<f64>,
}

impl DwaController {
    pub fn new(p: DwaParams, setup: ControllerSetup) -> Self {
        let cone = ConeController::new(ConeParams::default(), setup.clone());
        DwaController {
            p,
            setup,
            cone,
            last: (0.0, 0.0),
        }
    }

    /// The speeds and turn rates of this tick's window, and the cone's answers.
    fn samples(&self, input: &ControlInput<'_>) -> Vec<(f64, f64)> {
        let p = &self.p;
        let dt = self.setup.period_s;
        let (v0, w0) = self.last;
        let v_max = input.speed_mps;
        let (v_lo, v_hi) = (
            (v0 - p.max_accel_mps2 * dt).max(0.0),
            (v0 + p.max_accel_mps2 * dt).min(v_max),
        );
        let w_span = p.max_turn_rate_rad_s;
        let (w_lo, w_hi) = (
            (w0 - p.max_turn_accel_rad_s2 * dt).max(-w_span),
            (w0 + p.max_turn_accel_rad_s2 * dt).min(w_span),
        );
        let mut out = Vec::new();
        let (nv, nw) = (p.speed_samples.max(2), p.turn_samples.max(1));
        for i in 0..nv {
            let v = v_lo + (v_hi - v_lo).max(0.0) * f64::from(i) / f64::from(nv - 1);
            for j in 0..nw {
                let w = if nw == 1 {
                    0.5 * (w_lo + w_hi)
                } else {
                    w_lo + (w_hi - w_lo).max(0.0) * f64::from(j) / f64::from(nw - 1)
                };
                out.push((v, w));
            }
        }
        // The cone's Eq. 21 answers: reach the new heading within one rollout step.
        let now = Motion2 {
            speed: input.velocity.norm().min(v_max),
            heading: input.pose.heading_rad,
        };
        for m in self.cone.answers(input, now) {
            let turn = wrap_angle(m.heading - input.pose.heading_rad);
            let w = (turn / dt.max(1e-3)).clamp(-w_span, w_span);
            out.push((m.speed.min(v_max), w));
        }
        out
    }

    fn judge(&self, input: &ControlInput<'_>, v: f64, omega: f64) -> Judged {
        let pose = input.pose;
        let step = input.prediction.step_s();
        let n = (self.p.rollout_s / step).ceil().max(1.0) as u32;
        let cs = input.cell_size_m;
        let on_free =
            |q: Pose| point_clear(input.grid, (q.x_m, q.y_m), cs, self.p.static_clearance_m);
        let arc = |t: f64| integrate(pose, v, omega, t);
        // Static cells: every sample along the arc, four a cell.
        let fine = ((v * self.p.rollout_s) / (0.25 * cs)).ceil().max(1.0) as u32;
        let static_ok = (1..=fine.max(n))
            .all(|i| on_free(arc(self.p.rollout_s * f64::from(i) / f64::from(fine.max(n)))));
        if !static_ok {
            return Judged {
                v,
                omega,
                score: Err(None),
                free_score: None,
            };
        }
        let end = arc(self.p.rollout_s);
        let route = input.route;
        let s_now = route.progress();
        let (off_route, s_end) = route.nearest((end.x_m, end.y_m));
        let gain =
            ((s_end - s_now) / (input.speed_mps.max(1e-6) * self.p.rollout_s)).clamp(-1.0, 1.0);
        let aim = route.point_at(s_end + self.p.lookahead_m);
        let bearing = (aim.1 - end.y_m).atan2(aim.0 - end.x_m);
        let heading = wrap_angle(bearing - end.heading_rad).cos();
        let speed = v / input.speed_mps.max(1e-6);
        let smooth = -((omega - self.last.1).abs() / self.p.max_turn_rate_rad_s.max(1e-6)).min(1.0);
        let path_term = -(off_route / cs).min(2.0) / 2.0;
        let free_score = self.p.progress * gain
            + self.p.path * path_term
            + self.p.heading * heading
            + self.p.speed * speed
            + self.p.smoothness * smooth;
        let path = |t: f64| {
            let q = arc(t.min(self.p.rollout_s));
            Vector2::new(q.x_m, q.y_m)
        };
        let reach = self.setup.reach_m();
        if let Some(c) = input.prediction.first_conflict(&path, reach) {
            return Judged {
                v,
                omega,
                score: Err(Some(c.obstacle)),
                free_score: Some(free_score),
            };
        }
        let gap = input.prediction.smallest_gap(&path, self.p.rollout_s) - reach;
        let clearance = (gap / self.p.clearance_cap_m).clamp(0.0, 1.0);
        Judged {
            v,
            omega,
            score: Ok(free_score + self.p.clearance * clearance),
            free_score: Some(free_score + self.p.clearance),
        }
    }
}

impl LocalController for DwaController {
    fn command(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        if input.hold {
            self.last = (0.0, 0.0);
            return ControlOutput::stand(ControlMode::Hold, None, None);
        }
        let judged: Vec<Judged> = self
            .samples(input)
            .into_iter()
            .map(|(v, w)| self.judge(input, v, w))
            .collect();
        let best = judged
            .iter()
            .filter_map(|j| j.score.as_ref().ok().map(|s| (j, *s)))
            .fold(None::<(&Judged, f64)>, |b, (j, s)| match b {
                Some((_, bs)) if bs >= s => b,
                _ => Some((j, s)),
            });
        let best_free = judged
            .iter()
            .filter_map(|j| j.free_score.map(|s| (j, s)))
            .fold(None::<(&Judged, f64)>, |b, (j, s)| match b {
                Some((_, bs)) if bs >= s => b,
                _ => Some((j, s)),
            });
        let Some((j, _)) = best else {
            // Nothing safe: stop, naming the obstacle that rejected the most samples.
            let mut counts = vec![0u32; input.prediction.obstacles().len()];
            for j in &judged {
                if let Err(Some(k)) = j.score {
                    counts[k] += 1;
                }
            }
            let worst = (0..counts.len())
                .max_by_key(|&k| counts[k])
                .filter(|&k| counts[k] > 0);
            self.last = (0.0, 0.0);
            let mode = if worst.is_some() {
                ControlMode::Stop
            } else {
                ControlMode::Hold
            };
            return ControlOutput::stand(mode, None, worst);
        };
        let changed = best_free.is_some_and(|(f, _)| (f.v, f.omega) != (j.v, j.omega));
        let (mode, obstacle) = if changed && !input.prediction.is_empty() {
            let here = Vector2::new(input.pose.x_m, input.pose.y_m);
            let nearest = input
                .prediction
                .obstacles()
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1.p - here).norm().total_cmp(&(b.1.p - here).norm()))
                .map(|(k, _)| k);
            (ControlMode::Avoid, nearest)
        } else {
            (ControlMode::Follow, None)
        };
        self.last = (j.v, j.omega);
        let (left, right) = wheel_commands(&self.setup.drive, j.v, j.omega);
        ControlOutput {
            left,
            right,
            mode,
            measured: None,
            obstacle,
        }
    }
}
