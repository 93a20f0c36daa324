//! Dynamic-obstacle avoidance by the collision cone (seed sec. 4.5, Eq. 15-21, after the
//! seed's ref. [55]).
//!
//! R is the AMR, O an obstacle. The obstacle's radius is enlarged by the AMR's
//! (rho = r_O + r_R, plus `safety_margin_m`, CHOICE). theta is the direction of the line of
//! sight R->O, d its length; mu = asin(rho / d) (CHOICE: the half-angle of the cone of
//! tangents; pi/2 once d <= rho). The relative velocity is dv = v_R - v_O (Eq. 15 gives
//! its components along and across the line of sight) and gamma = |angle(dv) - theta|
//! (Eq. 16). A collision is ahead when gamma < mu while closing (dv . RO > 0); the AMR is
//! safe while gamma > mu.
//!
//! Eq. 21: a change of speed dv_a and heading d_alpha changes the relative-velocity angle
//! by `d_gamma = (-dv_a sin phi - v_a d_alpha cos phi) / |dv|`, phi as in Eq. 20
//! (`v_b sin(alpha - beta) = |dv| sin phi`, `v_a - v_b cos(alpha - beta) = -|dv| cos phi`).
//!
//! CHOICE, response (ALGORITHMS.md): for the most urgent threat (least time to reach rho),
//! the heading change that Eq. 21 needs (speed kept, dv_a = 0) to bring gamma to
//! `mu + gamma_margin_rad` on the nearer side; if that turn exceeds `max_turn_rad` (or
//! Eq. 21 is singular), the speed change that Eq. 21 needs at constant heading, when it is
//! a slow-down (down to a stop); otherwise the turn, clamped to the limit. A turn whose
//! heading runs into a static obstacle (the caller's `heading_free`) is never taken: then
//! the slow-down, or a stop. Threats farther than `horizon_s` from contact are ignored.
//!
//! Angles follow the world frame (from +x toward +y, clockwise on the screen): the
//! equations hold in any consistently oriented frame, so a positive heading change is a
//! right turn here.

use crate::robot::kinematics::wrap_angle;
use nalgebra::Vector2;
use std::f64::consts::FRAC_PI_2;

/// Avoidance parameters (defaults are our CHOICE).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AvoidParams {
    /// Use the collision cone at all (default true).
    pub enabled: bool,
    /// Added to rho = r_O + r_R, m (default 0.03).
    pub safety_margin_m: f64,
    /// Aim for gamma = mu + this, rad (default 0.1).
    pub gamma_margin_rad: f64,
    /// Largest heading change answered by a turn; beyond it the AMR slows, rad
    /// (default 0.785, 45 degrees).
    pub max_turn_rad: f64,
    /// Ignore threats that need longer than this to reach rho, s (default 2).
    pub horizon_s: f64,
    /// Floor of the AMR speed used in Eq. 21 (a stopped robot still turns), m/s
    /// (default 0.1).
    pub min_speed_mps: f64,
    /// A turn is refused when the straight run of this length along the new heading
    /// leaves the free cells, m (default 0.1).
    pub turn_check_m: f64,
}

impl Default for AvoidParams {
    fn default() -> Self {
        AvoidParams {
            enabled: true,
            safety_margin_m: 0.03,
            gamma_margin_rad: 0.1,
            max_turn_rad: std::f64::consts::FRAC_PI_4,
            horizon_s: 2.0,
            min_speed_mps: 0.1,
            turn_check_m: 0.1,
        }
    }
}

/// The collision-cone quantities of one obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    /// Distance R-O, m.
    pub d_m: f64,
    /// Enlarged radius, m.
    pub rho_m: f64,
    /// Half-angle of the cone, rad.
    pub mu_rad: f64,
    /// Signed angle(dv) - theta, wrapped, rad; gamma = |delta|.
    pub delta_rad: f64,
    pub gamma_rad: f64,
    /// Relative speed |dv|, m/s.
    pub dv_mps: f64,
    /// Closing speed along the line of sight, m/s (> 0 closing).
    pub closing_mps: f64,
    /// Time to reach d = rho at the closing speed, s (infinite when not closing).
    pub time_to_rho_s: f64,
}

impl Cone {
    /// Eq. 15-16 geometry for AMR at `p_r` with velocity `v_r` and obstacle at `p_o`
    /// with `v_o`, enlarged radius `rho_m`.
    pub fn new(
        p_r: Vector2<f64>,
        v_r: Vector2<f64>,
        p_o: Vector2<f64>,
        v_o: Vector2<f64>,
        rho_m: f64,
    ) -> Cone {
        let los = p_o - p_r;
        let d = los.norm();
        let dv = v_r - v_o;
        let dv_n = dv.norm();
        let mu = if d <= rho_m {
            FRAC_PI_2
        } else {
            (rho_m / d).asin()
        };
        let theta = los.y.atan2(los.x);
        let (delta, closing) = if dv_n > 1e-12 && d > 1e-12 {
            (wrap_angle(dv.y.atan2(dv.x) - theta), dv.dot(&los) / d)
        } else {
            (std::f64::consts::PI, 0.0)
        };
        let time_to_rho_s = if closing > 0.0 {
            ((d - rho_m).max(0.0)) / closing
        } else {
            f64::INFINITY
        };
        Cone {
            d_m: d,
            rho_m,
            mu_rad: mu,
            delta_rad: delta,
            gamma_rad: delta.abs(),
            dv_mps: dv_n,
            closing_mps: closing,
            time_to_rho_s,
        }
    }

    /// On a collision course: gamma < mu and closing.
    pub fn threat(&self) -> bool {
        self.closing_mps > 0.0 && self.gamma_rad < self.mu_rad
    }
}

/// Eq. 20: phi from the AMR's speed and heading (v_a, alpha) and the obstacle's (v_b, beta).
pub fn eq20_phi(v_a: f64, alpha: f64, v_b: f64, beta: f64) -> f64 {
    let s = v_b * (alpha - beta).sin();
    let c = -(v_a - v_b * (alpha - beta).cos());
    s.atan2(c)
}

/// Eq. 21: the change of gamma for a change of speed `dv_a` and heading `d_alpha`.
pub fn eq21_delta_gamma(dv_mps: f64, v_a: f64, phi: f64, dv_a: f64, d_alpha: f64) -> f64 {
    (-dv_a * phi.sin() - v_a * d_alpha * phi.cos()) / dv_mps
}

/// What the AMR should do about the obstacles this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Avoidance {
    /// No threat: follow the path.
    Clear,
    /// Change heading by this much (rad, positive = right), speed kept.
    Turn { d_alpha_rad: f64, obstacle: usize },
    /// Hold the heading (keep following) at this speed, m/s.
    Slow { speed_mps: f64, obstacle: usize },
}

/// A robot's position and velocity in the world frame (m, m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub p: Vector2<f64>,
    pub v: Vector2<f64>,
}

/// Decide the response to `obstacles` (with their radii) for the AMR `amr` of radius
/// `amr_radius_m`, heading `alpha` and commanded speed `v_a` (m/s). `heading_free(h)`
/// says whether heading `h` (rad) keeps clear of the static obstacles (CHOICE: a turn
/// toward a wall is not taken; the AMR slows instead, or stops). `active` is the obstacle
/// avoided in the previous tick and the sign of the turn made for it (0 for a slow-down),
/// if any: the AMR keeps turning to the same side for the same obstacle (CHOICE).
#[allow(clippy::too_many_arguments)]
pub fn decide(
    params: &AvoidParams,
    amr: Motion,
    alpha: f64,
    v_a: f64,
    amr_radius_m: f64,
    obstacles: &[(Motion, f64)],
    heading_free: &dyn Fn(f64) -> bool,
    active: Option<(usize, f64)>,
) -> Avoidance {
    if !params.enabled {
        return Avoidance::Clear;
    }
    let mut worst: Option<(usize, Cone)> = None;
    for (i, (o, r)) in obstacles.iter().enumerate() {
        let cone = Cone::new(
            amr.p,
            amr.v,
            o.p,
            o.v,
            r + amr_radius_m + params.safety_margin_m,
        );
        // Hysteresis (CHOICE): the obstacle avoided last tick stays a threat until gamma
        // passes mu + gamma_margin, so the AMR does not chatter on the cone's edge.
        let widened = active.is_some_and(|(a, _)| a == i)
            && cone.closing_mps > 0.0
            && cone.gamma_rad < cone.mu_rad + params.gamma_margin_rad;
        if (cone.threat() || widened)
            && cone.time_to_rho_s <= params.horizon_s
            && worst.is_none_or(|(_, w)| cone.time_to_rho_s < w.time_to_rho_s)
        {
            worst = Some((i, cone));
        }
    }
    let Some((i, cone)) = worst else {
        return Avoidance::Clear;
    };
    let o = obstacles[i].0;
    let v_a = v_a.max(params.min_speed_mps);
    let (v_b, beta) = (o.v.norm(), o.v.y.atan2(o.v.x));
    let phi = eq20_phi(v_a, alpha, v_b, beta);
    // |dv| for the commanded speed (Eq. 20, third line).
    let dv = (v_a * v_a + v_b * v_b - 2.0 * v_a * v_b * (alpha - beta).cos())
        .max(0.0)
        .sqrt();
    let goal = cone.mu_rad + params.gamma_margin_rad;
    // Needed change of the signed angle: to +goal or to -goal.
    let needs = [goal - cone.delta_rad, -goal - cone.delta_rad];
    // Eq. 21 at dv_a = 0: d_alpha = -d_gamma |dv| / (v_a cos phi).
    let cos_phi = phi.cos();
    let turn = needs
        .iter()
        .filter(|_| cos_phi.abs() > 1e-6)
        .map(|&g| -g * dv / (v_a * cos_phi))
        .filter(|&t| heading_free(alpha + t.clamp(-params.max_turn_rad, params.max_turn_rad)))
        .filter(|&t| match active {
            Some((a, side)) if a == i && side != 0.0 => t * side >= 0.0,
            _ => true,
        })
        .min_by(|a, b| a.abs().total_cmp(&b.abs()));
    if let Some(t) = turn
        && t.abs() <= params.max_turn_rad
    {
        return Avoidance::Turn {
            d_alpha_rad: t,
            obstacle: i,
        };
    }
    // Eq. 21 at d_alpha = 0: dv_a = -d_gamma |dv| / sin phi; only slow-downs count.
    let sin_phi = phi.sin();
    let slow = needs
        .iter()
        .filter(|_| sin_phi.abs() > 1e-6)
        .map(|&g| -g * dv / sin_phi)
        .filter(|&dva| dva < 0.0)
        .min_by(|a, b| a.abs().total_cmp(&b.abs()));
    if let Some(dva) = slow {
        return Avoidance::Slow {
            speed_mps: (v_a + dva).max(0.0),
            obstacle: i,
        };
    }
    match turn {
        Some(t) => Avoidance::Turn {
            d_alpha_rad: t.clamp(-params.max_turn_rad, params.max_turn_rad),
            obstacle: i,
        },
        None => Avoidance::Slow {
            speed_mps: 0.0,
            obstacle: i,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(px: f64, py: f64, vx: f64, vy: f64) -> Motion {
        Motion {
            p: Vector2::new(px, py),
            v: Vector2::new(vx, vy),
        }
    }

    #[test]
    fn head_on_is_a_threat() {
        // AMR at the origin east at 0.4 m/s; obstacle 1 m ahead coming west at 0.3 m/s.
        let c = Cone::new(
            Vector2::zeros(),
            Vector2::new(0.4, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(-0.3, 0.0),
            0.13,
        );
        assert!((c.mu_rad - (0.13f64).asin()).abs() < 1e-12);
        assert_eq!(c.gamma_rad, 0.0);
        assert!((c.closing_mps - 0.7).abs() < 1e-12);
        assert!((c.time_to_rho_s - 0.87 / 0.7).abs() < 1e-12);
        assert!(c.threat());
    }

    #[test]
    fn parallel_pass_is_clear() {
        // Same speeds, obstacle on a parallel lane 0.3 m to the side: gamma > mu.
        let c = Cone::new(
            Vector2::zeros(),
            Vector2::new(0.4, 0.0),
            Vector2::new(1.0, 0.3),
            Vector2::new(-0.3, 0.0),
            0.13,
        );
        let theta = 0.3f64.atan2(1.0);
        assert!((c.gamma_rad - theta).abs() < 1e-12);
        assert!((c.mu_rad - (0.13 / 1.09f64.sqrt()).asin()).abs() < 1e-12);
        assert!(c.gamma_rad > c.mu_rad && !c.threat());
        // Moving the same way at the same speed: no relative motion, no threat.
        let c = Cone::new(
            Vector2::zeros(),
            Vector2::new(0.4, 0.0),
            Vector2::new(0.5, 0.0),
            Vector2::new(0.4, 0.0),
            0.13,
        );
        assert!(!c.threat());
        // Receding head-on: not closing.
        let c = Cone::new(
            Vector2::zeros(),
            Vector2::new(-0.4, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::zeros(),
            0.13,
        );
        assert!(!c.threat());
    }

    #[test]
    fn eq_20_21_match_a_finite_difference() {
        let (v_a, alpha, v_b, beta): (f64, f64, f64, f64) = (0.4, 0.3, 0.25, 2.0);
        let angle = |va: f64, a: f64| {
            let dv = Vector2::new(
                va * a.cos() - v_b * beta.cos(),
                va * a.sin() - v_b * beta.sin(),
            );
            dv.y.atan2(dv.x)
        };
        let phi = eq20_phi(v_a, alpha, v_b, beta);
        let dv = (v_a * v_a + v_b * v_b - 2.0 * v_a * v_b * (alpha - beta).cos()).sqrt();
        let h = 1e-6;
        let num_alpha = (angle(v_a, alpha + h) - angle(v_a, alpha)) / h;
        let num_speed = (angle(v_a + h, alpha) - angle(v_a, alpha)) / h;
        assert!((eq21_delta_gamma(dv, v_a, phi, 0.0, 1.0) - num_alpha).abs() < 1e-5);
        assert!((eq21_delta_gamma(dv, v_a, phi, 1.0, 0.0) - num_speed).abs() < 1e-5);
    }

    #[test]
    fn head_on_answer_turns_enough() {
        let p = AvoidParams::default();
        let amr = m(0.0, 0.0, 0.4, 0.0);
        let obs = [(m(1.0, 0.02, -0.3, 0.0), 0.05)];
        let Avoidance::Turn { d_alpha_rad, .. } =
            decide(&p, amr, 0.0, 0.4, 0.05, &obs, &|_| true, None)
        else {
            panic!("expected a turn");
        };
        // The obstacle is slightly to the right (+y): the AMR turns left (negative).
        assert!(d_alpha_rad < 0.0 && d_alpha_rad.abs() <= p.max_turn_rad);
        // After the turn the cone is clear (Eq. 21 is a linearisation; it holds here).
        let a: f64 = d_alpha_rad;
        let after = Cone::new(
            amr.p,
            Vector2::new(0.4 * a.cos(), 0.4 * a.sin()),
            obs[0].0.p,
            obs[0].0.v,
            0.13,
        );
        assert!(after.gamma_rad > after.mu_rad, "{after:?}");
        // Far away it is ignored (beyond the horizon).
        let far = [(m(3.0, 0.0, -0.3, 0.0), 0.05)];
        assert_eq!(
            decide(&p, amr, 0.0, 0.4, 0.05, &far, &|_| true, None),
            Avoidance::Clear
        );
    }

    #[test]
    fn crossing_close_slows_down() {
        // An obstacle crossing from the right, close: the turn needed is beyond 45 degrees,
        // so the AMR slows down instead.
        let p = AvoidParams::default();
        let amr = m(0.0, 0.0, 0.4, 0.0);
        let obs = [(m(0.15, 0.15, 0.0, -0.3), 0.05)];
        match decide(&p, amr, 0.0, 0.4, 0.05, &obs, &|_| true, None) {
            Avoidance::Slow { speed_mps, .. } => assert!(speed_mps < 0.4),
            other => panic!("{other:?}"),
        }
    }
}
