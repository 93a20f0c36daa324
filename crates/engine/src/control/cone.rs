//! The `cone` controller: seed sec. 4.4-4.5 as written. The AMR follows its route line
//! with the 24-sensor ring and the PID of Eq. 8-12 (Table 3). Every tick, each predicted
//! obstacle within `range_m` is judged by its collision cone (Eq. 15-16) against the
//! AMR's motion now: a threat when gamma < mu while closing, within the prediction's
//! horizon. For the most imminent threat, Eq. 21 gives the change of speed and heading
//! that brings gamma to mu + `gamma_margin_rad`, on either side of the cone:
//!
//! - CHOICE, the split: Eq. 21 is one equation in two changes (dv_a, d_alpha); we take the
//!   change of least cost `(dv_a / (speed_weight v_cruise))^2 + (d_alpha / max_turn)^2`
//!   (a weighted least-norm solution), clamped to 0..=cruise speed and +-`max_turn_rad`, and
//!   applied again at the changed motion twice (Eq. 21 is a linearisation). The heading
//!   change alone and the speed change alone were tried as further answers and changed
//!   nothing on the generalisation set.
//! - CHOICE, the answer: the cheapest that keeps every obstacle in range out of its cone
//!   and whose heading keeps the AMR on free cells for `turn_check_m`; the side taken last
//!   tick for the same obstacle wins a tie (no chattering between sides). Standing is the
//!   slow-down taken all the way: the answer when no other is safe and standing is.
//! - With neither side safe, the AMR stops, reporting the obstacle: recovery decides
//!   (wait, go around, back off). A stop is all the cone itself can add.
//!
//! The new heading is steered by the same PID, as an error in sensor steps (Eq. 12), at
//! the base command of the new speed; the route line takes over again once no obstacle is
//! a threat.

use super::collision_cone::{Cone, eq20_phi};
use super::follow::Follower;
use super::sensors::RING_STEP_RAD;
use super::{
    ControlInput, ControlMode, ControlOutput, ControllerSetup, LocalController, heading_free,
};
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::kinematics::wrap_angle;
use nalgebra::Vector2;

/// `[execution.controller] kind = "cone"`.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConeParams {
    /// Obstacles farther than this are not judged, m; 0 = no avoidance at all (CHOICE 1:
    /// the AMR and a patrol at their cruise speeds, 0.44 and 0.28 m/s, close 1 m head-on in
    /// 1.4 s, inside the prediction's 2 s horizon).
    pub range_m: f64,
    /// Eq. 21 aims for gamma = mu + this, rad (CHOICE 0.1).
    pub gamma_margin_rad: f64,
    /// The largest heading change, rad (CHOICE 0.785, 45 degrees).
    pub max_turn_rad: f64,
    /// How much of Eq. 21's change the speed carries against the heading: the weight of
    /// a speed change in the least-norm split, 1 = a change of the whole cruise speed
    /// costs as much as the largest turn (CHOICE 1).
    pub speed_weight: f64,
    /// Eq. 21's AMR speed is at least this, m/s: a standing robot still has a heading to
    /// change (CHOICE 0.1).
    pub min_speed_mps: f64,
    /// A heading whose straight run of this length leaves the free cells is refused, m
    /// (CHOICE 0.1, two cells).
    pub turn_check_m: f64,
}

impl Default for ConeParams {
    fn default() -> Self {
        ConeParams {
            range_m: 1.0,
            gamma_margin_rad: 0.1,
            max_turn_rad: std::f64::consts::FRAC_PI_4,
            speed_weight: 1.0,
            min_speed_mps: 0.1,
            turn_check_m: 0.1,
        }
    }
}

impl super::ControllerParams for ConeParams {
    fn build(&self, setup: &ControllerSetup) -> Box<dyn LocalController> {
        Box::new(ConeController::new(self.clone(), setup.clone()))
    }
    fn ranges() -> &'static RangeTable {
        const RANGES: RangeTable = RangeTable {
            keys: &[
                KeyRange::real("range_m", 0.0, 100.0, "m; 0 = no avoidance"),
                KeyRange::real("gamma_margin_rad", 0.0, 1.5, "rad"),
                KeyRange::real("max_turn_rad", 0.0, std::f64::consts::PI, "rad"),
                KeyRange::above("speed_weight", 0.0, 1000.0, ""),
                KeyRange::real("min_speed_mps", 0.0, 100.0, "m/s"),
                KeyRange::real("turn_check_m", 0.0, 10.0, "m"),
            ],
            tables: &[],
        };
        &RANGES
    }
}

/// The motion Eq. 21 changes: speed (m/s) and heading (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion2 {
    pub speed: f64,
    pub heading: f64,
}

impl Motion2 {
    fn velocity(self) -> Vector2<f64> {
        Vector2::new(self.heading.cos(), self.heading.sin()) * self.speed
    }
}

/// The AMR against one obstacle.
struct Threat {
    obstacle: usize,
    cone: Cone,
}

pub struct ConeController {
    p: ConeParams,
    setup: ControllerSetup,
    follower: Follower,
    /// The obstacle answered last tick and the side (+1 right, -1 left).
    active: Option<(usize, f64)>,
    last_mode: ControlMode,
}

impl ConeController {
    pub fn new(p: ConeParams, setup: ControllerSetup) -> Self {
        let follower = Follower::new(setup.follow.gains(), setup.follow.ring_radius_px);
        ConeController {
            p,
            setup,
            follower,
            active: None,
            last_mode: ControlMode::Follow,
        }
    }

    fn rho(&self, obstacle_radius: f64) -> f64 {
        obstacle_radius + self.setup.reach_m()
    }

    /// Every obstacle in range whose cone holds `m` (gamma < mu, closing, reached within
    /// the horizon), most imminent first.
    fn threats(&self, input: &ControlInput<'_>, m: Motion2) -> Vec<Threat> {
        let here = Vector2::new(input.pose.x_m, input.pose.y_m);
        let horizon = input.prediction.horizon_s();
        let mut out: Vec<Threat> = input
            .prediction
            .obstacles()
            .iter()
            .enumerate()
            .filter(|(_, o)| (o.p - here).norm() <= self.p.range_m)
            .filter_map(|(k, o)| {
                let cone = Cone::new(here, m.velocity(), o.p, o.v, self.rho(o.radius));
                (cone.threat() && cone.time_to_rho_s <= horizon)
                    .then_some(Threat { obstacle: k, cone })
            })
            .collect();
        out.sort_by(|a, b| a.cone.time_to_rho_s.total_cmp(&b.cone.time_to_rho_s));
        out
    }

    /// Eq. 20-21 from motion `m` against obstacle `k` for the side `side`: the change of
    /// least cost that moves gamma to mu + margin, applied three times in all.
    fn eq21(&self, input: &ControlInput<'_>, k: usize, m: Motion2, side: f64) -> Motion2 {
        let o = &input.prediction.obstacles()[k];
        let here = Vector2::new(input.pose.x_m, input.pose.y_m);
        let (v_b, beta) = (o.v.norm(), o.v.y.atan2(o.v.x));
        let sv = self.p.speed_weight * input.speed_mps.max(1e-6);
        let sa = self.p.max_turn_rad.max(1e-6);
        let mut out = m;
        for _ in 0..3 {
            let v_a = out.speed.max(self.p.min_speed_mps);
            let at = Motion2 { speed: v_a, ..out };
            let cone = Cone::new(here, at.velocity(), o.p, o.v, self.rho(o.radius));
            if cone.dv_mps <= 1e-9 {
                break;
            }
            let need = wrap_angle(side * (cone.mu_rad + self.p.gamma_margin_rad) - cone.delta_rad);
            let phi = eq20_phi(v_a, at.heading, v_b, beta);
            // Eq. 21: d(delta) = a dv_a + b d_alpha.
            let a = -phi.sin() / cone.dv_mps;
            let b = -v_a * phi.cos() / cone.dv_mps;
            let norm = a * a * sv * sv + b * b * sa * sa;
            if norm <= 1e-12 {
                break;
            }
            let lambda = need / norm;
            let speed = (out.speed + lambda * a * sv * sv).clamp(0.0, input.speed_mps);
            let turn = wrap_angle(out.heading + lambda * b * sa * sa - m.heading)
                .clamp(-self.p.max_turn_rad, self.p.max_turn_rad);
            out = Motion2 {
                speed,
                heading: wrap_angle(m.heading + turn),
            };
        }
        out
    }

    /// The cost of changing `from` into `to` (the least-norm weights).
    fn cost(&self, input: &ControlInput<'_>, from: Motion2, to: Motion2) -> f64 {
        let sv = self.p.speed_weight * input.speed_mps.max(1e-6);
        let dv = (to.speed - from.speed) / sv;
        let da = wrap_angle(to.heading - from.heading) / self.p.max_turn_rad.max(1e-6);
        dv * dv + da * da
    }

    /// Eq. 21's motions on both sides of the most imminent threat to `now`, safe or not
    /// (none without a threat): what the dynamic window adds to its samples.
    pub fn answers(&self, input: &ControlInput<'_>, now: Motion2) -> Vec<Motion2> {
        match self.threats(input, now).first() {
            Some(t) => [1.0, -1.0]
                .iter()
                .map(|&side| self.eq21(input, t.obstacle, now, side))
                .collect(),
            None => Vec::new(),
        }
    }

    fn safe(&self, input: &ControlInput<'_>, m: Motion2) -> bool {
        self.threats(input, m).is_empty()
            && (m.speed <= 0.0
                || heading_free(
                    input.grid,
                    input.cell_size_m,
                    input.pose,
                    m.heading,
                    self.p.turn_check_m,
                ))
    }
}

impl LocalController for ConeController {
    fn command(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let pose = input.pose;
        let (measured, follow_error) =
            self.follower
                .route_error(input.route, pose, self.setup.follow.rejoin_lookahead_m);
        let full = self.setup.follow.motor_initial;
        let cruise_cmd = self
            .setup
            .drive
            .command_for_speed(input.speed_mps)
            .min(full);
        // The motion the AMR wants: along its route at its cruise speed, or standing when
        // held. The cone judges it (the velocity it is about to take, not the one it had),
        // so the AMR keeps out of an obstacle's cone for as long as following would enter
        // it, instead of swinging back into it the tick after it left.
        let desired = Motion2 {
            speed: if input.hold { 0.0 } else { input.speed_mps },
            heading: if input.hold {
                pose.heading_rad
            } else {
                wrap_angle(pose.heading_rad + follow_error * RING_STEP_RAD)
            },
        };
        let threats = self.threats(input, desired);
        // Told to stand, it stands unless standing is in an obstacle's cone: the cone is the
        // safety layer under every decision (a patrol does not stop for the robot).
        if input.hold && threats.is_empty() {
            self.active = None;
            self.last_mode = ControlMode::Hold;
            return ControlOutput::stand(ControlMode::Hold, measured, None);
        }
        let (mode, error, base, obstacle) = match threats.first() {
            None => {
                self.active = None;
                (ControlMode::Follow, follow_error, cruise_cmd, None)
            }
            Some(t) => {
                let k = t.obstacle;
                let kept = match self.active {
                    Some((a, side)) if a == k => side,
                    _ => 0.0,
                };
                let mut best: Option<(f64, f64, Motion2)> = None;
                for side in [1.0, -1.0] {
                    let m = self.eq21(input, k, desired, side);
                    if !self.safe(input, m) {
                        continue;
                    }
                    let c = self.cost(input, desired, m);
                    let better = match best {
                        None => true,
                        Some((bc, bs, _)) => {
                            c < bc - 1e-12
                                || ((c - bc).abs() <= 1e-12 && side == kept && bs != kept)
                        }
                    };
                    if better {
                        best = Some((c, side, m));
                    }
                }
                // Eq. 21's slow-down taken all the way: standing, if that is out of every
                // cone (an obstacle that only crosses the route passes in front).
                let stand = Motion2 {
                    speed: 0.0,
                    heading: pose.heading_rad,
                };
                if best.is_none() && self.safe(input, stand) {
                    best = Some((f64::INFINITY, 0.0, stand));
                }
                match best {
                    Some((_, side, m)) => {
                        self.active = Some((k, side));
                        let error = (wrap_angle(m.heading - pose.heading_rad) / RING_STEP_RAD)
                            .clamp(-11.0, 12.0);
                        let cmd = self.setup.drive.command_for_speed(m.speed).min(full);
                        (ControlMode::Avoid, error, cmd, Some(k))
                    }
                    None => {
                        self.active = None;
                        self.last_mode = ControlMode::Stop;
                        return ControlOutput::stand(ControlMode::Stop, measured, Some(k));
                    }
                }
            }
        };
        if mode != self.last_mode {
            // A mode switch restarts the PID memory, so D does not kick (CHOICE).
            self.follower.reset_to(error);
            self.last_mode = mode;
        }
        let base = if base <= f64::from(self.setup.drive.dead_band) {
            0.0
        } else {
            base
        };
        // The steering scales with the base speed, so the curvature stays (CHOICE): a slow
        // robot does not spin.
        let (left, right) = self
            .follower
            .steer_scaled(error, base, base / full.max(1e-9));
        ControlOutput {
            left,
            right,
            mode,
            measured,
            obstacle,
        }
    }
}

#[cfg(test)]
mod tests;
