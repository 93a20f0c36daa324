//! The collision cone of seed sec. 4.5 (Eq. 15-21): the geometry of one obstacle against
//! the AMR, and the heading and speed changes Eq. 21 gives for getting out of its cone.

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

/// The AMR at `p` heading `alpha` at `v_a`, one obstacle `o` with enlarged radius `rho`.
#[derive(Debug, Clone, Copy)]
pub struct Encounter {
    pub p: Vector2<f64>,
    pub alpha: f64,
    pub v_a: f64,
    pub o: Motion,
    pub rho: f64,
}

impl Encounter {
    fn velocity(h: f64, v: f64) -> Vector2<f64> {
        Vector2::new(v * h.cos(), v * h.sin())
    }

    fn cone_at(&self, h: f64, v: f64) -> Cone {
        Cone::new(self.p, Self::velocity(h, v), self.o.p, self.o.v, self.rho)
    }

    /// Eq. 20-21 at heading h: the heading change that moves the signed angle of dv by
    /// `need` (None when Eq. 21 is singular).
    fn eq21_turn(&self, h: f64, need: f64) -> Option<f64> {
        let (v_b, beta) = (self.o.v.norm(), self.o.v.y.atan2(self.o.v.x));
        let phi = eq20_phi(self.v_a, h, v_b, beta);
        let dv = (Self::velocity(h, self.v_a) - self.o.v).norm();
        (phi.cos().abs() > 1e-6 && dv > 1e-9).then(|| -need * dv / (self.v_a * phi.cos()))
    }

    /// The heading changes (speed kept, dv_a = 0) that Eq. 21 needs to bring gamma to
    /// `mu + margin` on either side of the cone, each refined by `newton_steps` more
    /// applications of Eq. 21 at the new heading (Eq. 21 is a linearisation).
    pub fn turns(&self, margin: f64, newton_steps: u32) -> Vec<f64> {
        let now = self.cone_at(self.alpha, self.v_a);
        let mut out = Vec::with_capacity(2);
        for side in [1.0, -1.0] {
            let target = |c: &Cone| side * (c.mu_rad + margin);
            let Some(mut t) = self.eq21_turn(self.alpha, target(&now) - now.delta_rad) else {
                continue;
            };
            for _ in 0..newton_steps {
                let c = self.cone_at(self.alpha + t, self.v_a);
                match self.eq21_turn(self.alpha + t, wrap_angle(target(&c) - c.delta_rad)) {
                    Some(dt) if dt.is_finite() => t += dt,
                    _ => break,
                }
            }
            let t = wrap_angle(t);
            if t.is_finite() {
                out.push(t);
            }
        }
        out
    }

    /// The speed (heading kept, d_alpha = 0) at which Eq. 21 brings gamma to `mu +
    /// margin`, when that is a slow-down (None otherwise, or when Eq. 21 is singular).
    pub fn slow_down(&self, margin: f64) -> Option<f64> {
        let (v_b, beta) = (self.o.v.norm(), self.o.v.y.atan2(self.o.v.x));
        let phi = eq20_phi(self.v_a, self.alpha, v_b, beta);
        let dv = (Self::velocity(self.alpha, self.v_a) - self.o.v).norm();
        if phi.sin().abs() <= 1e-6 {
            return None;
        }
        let c = self.cone_at(self.alpha, self.v_a);
        [1.0, -1.0]
            .iter()
            .map(|side| -(side * (c.mu_rad + margin) - c.delta_rad) * dv / phi.sin())
            .filter(|dva| *dva < 0.0 && dva.is_finite())
            .map(|dva| (self.v_a + dva).max(0.0))
            .max_by(f64::total_cmp)
    }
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

    #[test]
    fn eq21_turns_leave_the_cone_on_either_side() {
        // Head-on, the obstacle slightly to the right (+y).
        let e = Encounter {
            p: Vector2::zeros(),
            alpha: 0.0,
            v_a: 0.4,
            o: Motion {
                p: Vector2::new(1.0, 0.02),
                v: Vector2::new(-0.3, 0.0),
            },
            rho: 0.13,
        };
        let turns = e.turns(0.1, 2);
        assert_eq!(turns.len(), 2);
        assert!(turns.iter().any(|t| *t < 0.0) && turns.iter().any(|t| *t > 0.0));
        for t in turns {
            let after = e.cone_at(t, 0.4);
            assert!(after.gamma_rad > after.mu_rad, "{t}: {after:?}");
        }
        // A crossing obstacle ahead: Eq. 21's slow-down lets it pass in front.
        let crossing = Encounter {
            o: Motion {
                p: Vector2::new(0.5, -0.4),
                v: Vector2::new(0.0, 0.3),
            },
            ..e
        };
        let v = crossing.slow_down(0.1).expect("a slow-down");
        assert!(v < 0.4);
        let after = crossing.cone_at(0.0, v);
        assert!(
            !after.threat() || after.gamma_rad >= after.mu_rad - 1e-6,
            "{after:?}"
        );
    }
}
