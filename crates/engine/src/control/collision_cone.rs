//! The collision cone of seed sec. 4.5 (Eq. 15-21, after the seed's ref. [55]): the
//! geometry of one obstacle against the AMR.
//!
//! R is the AMR, O an obstacle. The obstacle's radius is enlarged by the AMR's (rho =
//! r_O + r_R, plus a safety margin, CHOICE). theta is the direction of the line of sight
//! R->O, d its length; mu = asin(rho / d) (CHOICE: the half-angle of the cone of tangents;
//! pi/2 once d <= rho). The relative velocity is dv = v_R - v_O (Eq. 15 gives its
//! components along and across the line of sight) and gamma = |angle(dv) - theta| (Eq.
//! 16). A collision is ahead when gamma < mu while closing; the AMR is safe while
//! gamma > mu. Eq. 21: a change of speed dv_a and heading d_alpha changes the
//! relative-velocity angle by `(-dv_a sin phi - v_a d_alpha cos phi) / |dv|`, phi as in
//! Eq. 20. Angles follow the world frame (from +x toward +y, clockwise on the screen): the
//! equations hold in any consistently oriented frame, so a positive heading change is a
//! right turn here.

use crate::robot::kinematics::wrap_angle;
use nalgebra::Vector2;
use std::f64::consts::FRAC_PI_2;

/// A robot's position and velocity in the world frame (m, m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub p: Vector2<f64>,
    pub v: Vector2<f64>,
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
