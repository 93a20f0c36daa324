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
//! CHOICE, response (ALGORITHMS.md: "when gamma < mu the AMR turns by the heading change
//! that Eq. 21 needs for gamma = mu + margin (speed kept), or slows down when that turn
//! exceeds its limit"), made robust against re-entering the cone:
//! - The test is made on the velocity the path follower *wants* (its heading toward the
//!   line, at the nominal speed), not on the current one: the AMR goes back to following
//!   only when following would keep every obstacle outside its cone (gamma >= mu, and for
//!   the obstacle avoided last tick gamma >= mu + `resume_margin_rad`), or beyond
//!   `horizon_s` from contact. So it keeps avoiding until the obstacle is clear or behind,
//!   instead of steering straight back into it.
//! - Turn: for the most urgent threat (least time to reach rho), the heading change that
//!   Eq. 21 needs (speed kept, dv_a = 0) to bring gamma to `mu + gamma_margin_rad`, on
//!   either side, refined by `newton_steps` more applications of Eq. 21 at the new
//!   heading (Eq. 21 is a linearisation). Each side's heading is then checked exactly
//!   (Eq. 15-16 for every obstacle at the new velocity) and against the static obstacles
//!   (the caller's `heading_free`). Side (CHOICE): the side kept from the previous tick
//!   for the same obstacle; else, when the obstacle moves across the AMR's heading (its
//!   lateral speed at least `crossing_ratio` of its speed), the side that passes *behind*
//!   it (turning toward where it comes from), since passing in front means racing it
//!   along its motion (unless the AMR is already in the band the obstacle sweeps ahead of
//!   it, within rho of its line of motion); else the smaller turn. A turn larger than
//!   `max_turn_rad` is not taken.
//! - Slow: else the speed change Eq. 21 needs at constant heading (d_alpha = 0), when it
//!   is a slow-down, and then `slow_steps` evenly spaced lower speeds down to a stop, the
//!   fastest that is exactly safe (a speed below `min_speed_mps` counts as a stop: the
//!   motors' dead band). Slowing or stopping is only taken when it is safe: stopping in
//!   the swept band of a patrol is a collision waiting to happen.
//! - Escape: else (no safe turn within the limit and no safe speed) the heading among
//!   `escape_headings` evenly spaced around the robot, at the nominal speed, or a stop,
//!   that keeps the longest time before any obstacle reaches rho (safe = infinite), ties
//!   broken by the smaller turn from the wanted heading; headings into static obstacles
//!   are never taken. With all else failing, the AMR stops.
//!
//! - Path look-ahead (CHOICE, "stop and wait when a patrol is about to cross ahead"):
//!   the cone looks at straight-line motion only, but the path bends. When the cone is
//!   clear, [`path_speed`] predicts the AMR along the planned path (kept at its present
//!   offset from it) and each obstacle at its present velocity over `path_horizon_s`; if
//!   they would come within rho, the AMR slows down to the fastest lower speed that keeps
//!   them apart, which may be a stop: a slow-down, as the seed's answer when turning is
//!   not the way.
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
    /// ... or passes closer than this to a blocked cell or the map edge, m (default 0.02:
    /// the robot arcs while it turns, off the straight run).
    pub turn_clearance_m: f64,
    /// Following resumes only when the wanted velocity keeps the obstacle avoided last
    /// tick at gamma >= mu + this, rad (default 0.05; hysteresis against chattering on the
    /// cone's edge).
    pub resume_margin_rad: f64,
    /// Extra Eq. 21 refinements of the turn at the new heading (default 2).
    pub newton_steps: u32,
    /// An obstacle whose speed across the AMR's heading is at least this fraction of its
    /// speed is "crossing": the AMR passes behind it (default 0.5, i.e. 30 degrees or more
    /// off the AMR's line).
    pub crossing_ratio: f64,
    /// Lower speeds tried after Eq. 21's slow-down, evenly spaced down to 0 (default 4).
    pub slow_steps: u32,
    /// Headings tried by the escape, evenly spaced around the robot (default 24, the
    /// ring's 15 degrees).
    pub escape_headings: u32,
    /// Path look-ahead: when the cone is clear, the AMR's motion along the planned path
    /// and the obstacles' at their current velocities are predicted this far, s; if they
    /// would come within rho, the AMR slows to the fastest of `slow_steps` lower speeds
    /// (down to a stop) that keeps them apart (default 1.5; 0 = off).
    pub path_horizon_s: f64,
    /// Time step of that prediction, s (default 0.1).
    pub path_step_s: f64,
    /// Corridor yield (our CHOICE; the patrols' lines are known, as in the seed's camera
    /// setup): the AMR never enters a patrol's swept corridor (points within rho of Eq. 15
    /// plus this, of the patrol line) unless its whole crossing is predicted clear; it
    /// waits outside instead, m (default 0.01; negative = off).
    pub yield_margin_m: f64,
    /// The AMR waits once the planned path enters a conflicting corridor within this
    /// distance ahead, m (default 0.03: three ticks at the nominal speed).
    pub yield_stop_m: f64,
    /// How far along the path the corridor's exit is sought, m (default 0.6).
    pub yield_lookahead_m: f64,
    /// Added to the AMR's crossing time (entry to exit at the nominal speed) for the
    /// crossing check, s (default 0.5: the restart from a wait and the follower's lag).
    pub yield_time_margin_s: f64,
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
            turn_clearance_m: 0.02,
            resume_margin_rad: 0.05,
            newton_steps: 2,
            crossing_ratio: 0.5,
            slow_steps: 4,
            escape_headings: 24,
            path_horizon_s: 1.5,
            path_step_s: 0.1,
            yield_margin_m: 0.01,
            yield_stop_m: 0.03,
            yield_lookahead_m: 0.6,
            yield_time_margin_s: 0.5,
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

/// Decide the response to `obstacles` (with their radii) for the AMR at `amr.p` of radius
/// `amr_radius_m`, heading `alpha`, nominal speed `v_a` (m/s), whose path follower wants
/// heading `wanted` (rad). `heading_free(h)` says whether heading `h` (rad) keeps clear of
/// the static obstacles. `active` is the obstacle avoided in the previous tick and the
/// sign of the turn made for it (0 for a slow-down), if any. See the module docs.
#[allow(clippy::too_many_arguments)]
pub fn decide(
    params: &AvoidParams,
    amr: Motion,
    alpha: f64,
    v_a: f64,
    wanted: f64,
    amr_radius_m: f64,
    obstacles: &[(Motion, f64)],
    heading_free: &dyn Fn(f64) -> bool,
    active: Option<(usize, f64)>,
) -> Avoidance {
    if !params.enabled || obstacles.is_empty() {
        return Avoidance::Clear;
    }
    let v_a = v_a.max(params.min_speed_mps);
    let rho = |r: f64| r + amr_radius_m + params.safety_margin_m;
    let active_obstacle = active.map(|(a, _)| a);
    let velocity = |h: f64, v: f64| Vector2::new(v * h.cos(), v * h.sin());
    // The most urgent threat for the AMR moving at `vel` (None = safe).
    let threat_for = |vel: Vector2<f64>, widen: f64| -> Option<(usize, Cone)> {
        let mut worst: Option<(usize, Cone)> = None;
        for (i, (o, r)) in obstacles.iter().enumerate() {
            let cone = Cone::new(amr.p, vel, o.p, o.v, rho(*r));
            let extra = if active_obstacle == Some(i) {
                widen
            } else {
                0.0
            };
            let inside = cone.closing_mps > 0.0 && cone.gamma_rad < cone.mu_rad + extra;
            if inside
                && cone.time_to_rho_s <= params.horizon_s
                && worst.is_none_or(|(_, w)| cone.time_to_rho_s < w.time_to_rho_s)
            {
                worst = Some((i, cone));
            }
        }
        worst
    };
    // Following: safe when the wanted velocity is (Eq. 15-16 for every obstacle).
    let Some((i, _)) = threat_for(velocity(wanted, v_a), params.resume_margin_rad) else {
        return Avoidance::Clear;
    };
    let o = obstacles[i].0;
    let goal = |cone: &Cone| cone.mu_rad + params.gamma_margin_rad;
    // Eq. 20-21 at heading h: the heading change that moves the signed angle of dv by
    // `need` (None when Eq. 21 is singular).
    let (v_b, beta) = (o.v.norm(), o.v.y.atan2(o.v.x));
    let eq21_turn = |h: f64, need: f64| -> Option<f64> {
        let phi = eq20_phi(v_a, h, v_b, beta);
        let dv = (velocity(h, v_a) - o.v).norm();
        (phi.cos().abs() > 1e-6 && dv > 1e-9).then(|| -need * dv / (v_a * phi.cos()))
    };
    let cone_at = |h: f64, v: f64| Cone::new(amr.p, velocity(h, v), o.p, o.v, rho(obstacles[i].1));
    let now = cone_at(alpha, v_a);
    // One turn per side of the cone (+goal, -goal), refined by Newton steps of Eq. 21.
    let mut turns: Vec<f64> = Vec::with_capacity(2);
    for side in [1.0, -1.0] {
        let target = |c: &Cone| side * goal(c);
        let Some(mut t) = eq21_turn(alpha, target(&now) - now.delta_rad) else {
            continue;
        };
        for _ in 0..params.newton_steps {
            let c = cone_at(alpha + t, v_a);
            match eq21_turn(alpha + t, wrap_angle(target(&c) - c.delta_rad)) {
                Some(dt) if dt.is_finite() => t += dt,
                _ => break,
            }
        }
        let t = wrap_angle(t);
        if t.is_finite() {
            turns.push(t);
        }
    }
    let safe_turn = |t: f64| {
        t.abs() <= params.max_turn_rad
            && heading_free(alpha + t)
            && threat_for(velocity(alpha + t, v_a), 0.0).is_none()
    };
    // Side preference: the side kept for this obstacle, else behind a crossing obstacle,
    // else the smaller turn.
    let (s, c) = alpha.sin_cos();
    let lateral = c * (-o.v.y) - s * (-o.v.x); // cross(heading, -v_O): > 0 = turn right
    let kept = active.and_then(|(a, side)| (a == i && side != 0.0).then_some(side));
    // Already in the band the obstacle sweeps ahead of it: no side is "behind" (turning
    // toward where it comes from would meet it); the exact checks pick the way out.
    let rel = amr.p - o.p;
    let in_band = v_b > 1e-9 && rel.dot(&o.v) > 0.0 && {
        let u = o.v / v_b;
        (u.x * rel.y - u.y * rel.x).abs() < rho(obstacles[i].1)
    };
    let preferred = kept.or_else(|| {
        (!in_band && v_b > 1e-9 && lateral.abs() >= params.crossing_ratio * v_b)
            .then(|| lateral.signum())
    });
    let mut ordered = turns.clone();
    ordered.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    if let Some(side) = preferred {
        ordered.sort_by_key(|t| t * side < 0.0);
    }
    let mut order = ordered.iter().copied();
    if let Some(first) = order.next() {
        if safe_turn(first) {
            return Avoidance::Turn {
                d_alpha_rad: first,
                obstacle: i,
            };
        }
    }
    // Slow down (Eq. 21 at d_alpha = 0 on the wanted heading), then lower speeds to a stop.
    let phi = eq20_phi(v_a, wanted, v_b, beta);
    let dv = (velocity(wanted, v_a) - o.v).norm();
    let at_wanted = cone_at(wanted, v_a);
    let mut speeds: Vec<f64> = Vec::new();
    if phi.sin().abs() > 1e-6 {
        for side in [1.0, -1.0] {
            let dva = -(side * goal(&at_wanted) - at_wanted.delta_rad) * dv / phi.sin();
            if dva < 0.0 {
                speeds.push(v_a + dva);
            }
        }
    }
    let n = params.slow_steps.max(1);
    speeds.extend((0..=n).map(|k| v_a * f64::from(n - k) / f64::from(n + 1)));
    speeds.retain(|v| v.is_finite() && *v < v_a);
    speeds.sort_by(|a, b| b.total_cmp(a));
    for v in speeds {
        let v = if v < params.min_speed_mps { 0.0 } else { v };
        if threat_for(velocity(wanted, v), 0.0).is_none() {
            return Avoidance::Slow {
                speed_mps: v,
                obstacle: i,
            };
        }
    }
    // The other side's turn, when slowing cannot help (passing in front).
    for t in order {
        if safe_turn(t) {
            return Avoidance::Turn {
                d_alpha_rad: t,
                obstacle: i,
            };
        }
    }
    // Escape: the heading (or a stop) that keeps the longest time before contact.
    let time_left = |vel: Vector2<f64>| -> f64 {
        obstacles
            .iter()
            .map(|(ob, r)| {
                let cone = Cone::new(amr.p, vel, ob.p, ob.v, rho(*r));
                if cone.threat() {
                    cone.time_to_rho_s
                } else {
                    f64::INFINITY
                }
            })
            .fold(f64::INFINITY, f64::min)
    };
    let mut best = (time_left(Vector2::zeros()), 0.0, None::<f64>);
    let m = params.escape_headings.max(1);
    for k in 0..m {
        let t = wrap_angle(std::f64::consts::TAU * f64::from(k) / f64::from(m));
        let h = alpha + t;
        if !heading_free(h) {
            continue;
        }
        let score = time_left(velocity(h, v_a));
        let off = wrap_angle(h - wanted).abs();
        if score > best.0 || (score == best.0 && best.2.is_some_and(|_| off < best.1)) {
            best = (score, off, Some(t));
        }
    }
    match best.2 {
        Some(t) => Avoidance::Turn {
            d_alpha_rad: t,
            obstacle: i,
        },
        None => Avoidance::Slow {
            speed_mps: 0.0,
            obstacle: i,
        },
    }
}

/// Path look-ahead (see the module docs): the fastest speed among `v_nom` and
/// `slow_steps` evenly spaced lower ones down to 0 at which the AMR, moving along the path
/// (`shift(d)` = its displacement after `d` metres along the path), keeps every obstacle
/// (constant velocity) at least rho away for `path_horizon_s`, with the obstacle that
/// limits the full speed; `None` when the full speed is fine, or off. A speed below
/// `min_speed_mps` counts as a stop. `Some((None, i))`: no speed keeps clear.
pub fn path_speed(
    params: &AvoidParams,
    amr_p: Vector2<f64>,
    v_nom: f64,
    amr_radius_m: f64,
    shift: &dyn Fn(f64) -> Vector2<f64>,
    obstacles: &[(Motion, f64)],
) -> Option<(Option<f64>, usize)> {
    if !params.enabled || params.path_horizon_s <= 0.0 || obstacles.is_empty() {
        return None;
    }
    let step = params.path_step_s.max(1e-3);
    let n = (params.path_horizon_s / step).ceil() as u32;
    let conflict = |v: f64| -> Option<usize> {
        for k in 1..=n {
            let t = f64::from(k) * step;
            let p = amr_p + shift(v * t);
            for (i, (o, r)) in obstacles.iter().enumerate() {
                let q = o.p + o.v * t;
                if (q - p).norm() < r + amr_radius_m + params.safety_margin_m {
                    return Some(i);
                }
            }
        }
        None
    };
    let i = conflict(v_nom)?;
    let m = params.slow_steps.max(1);
    for k in 1..=m + 1 {
        let v = v_nom * f64::from(m + 1 - k) / f64::from(m + 1);
        let v = if v < params.min_speed_mps { 0.0 } else { v };
        if conflict(v).is_none() {
            return Some((Some(v), i));
        }
    }
    Some((None, i))
}

/// A patrol on its known line, for [`corridor_yield`].
#[derive(Debug, Clone, PartialEq)]
pub struct PatrolTrack {
    /// The patrol line (cell centres), m.
    pub line: Vec<Vector2<f64>>,
    /// The patrol's observed position and velocity.
    pub motion: Motion,
    /// The patrol speed assumed for the prediction (at least the observed one), m/s.
    pub speed_mps: f64,
    /// The patrol's radius r_O, m.
    pub radius_m: f64,
}

/// Nearest point of a polyline to `q`: (distance, arc length of that point).
fn polyline_nearest(line: &[Vector2<f64>], q: Vector2<f64>) -> (f64, f64) {
    if line.len() == 1 {
        return ((q - line[0]).norm(), 0.0);
    }
    let mut best = (f64::INFINITY, 0.0);
    let mut s0 = 0.0;
    for w in line.windows(2) {
        let seg = w[1] - w[0];
        let len = seg.norm();
        let u = if len > 1e-12 {
            ((q - w[0]).dot(&seg) / (len * len)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (q - (w[0] + seg * u)).norm();
        if d < best.0 {
            best = (d, s0 + u * len);
        }
        s0 += len;
    }
    best
}

/// The point at arc length `s` of a polyline run back and forth (reflected at its ends).
fn polyline_reflected(line: &[Vector2<f64>], s: f64) -> Vector2<f64> {
    let total: f64 = line.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    if total <= 1e-12 {
        return line[0];
    }
    let m = s.rem_euclid(2.0 * total);
    let mut s = if m > total { 2.0 * total - m } else { m };
    for w in line.windows(2) {
        let len = (w[1] - w[0]).norm();
        if s <= len || len <= 1e-12 {
            return w[0] + (w[1] - w[0]) * (s / len.max(1e-12)).min(1.0);
        }
        s -= len;
    }
    line[line.len() - 1]
}

/// Corridor yield (our CHOICE, on Eq. 15's rho): the patrol the AMR must wait for outside
/// its corridor, if any. A patrol's corridor is the band of half-width
/// `rho + yield_margin_m` (rho = r_O + r_R + `safety_margin_m`) about its line. When the
/// path ahead (`shift(d)`: the path point `d` m ahead, relative to the AMR's point on it)
/// enters a corridor (or goes deeper into it) within `yield_stop_m` while the AMR is at
/// least r_O + r_R + `yield_margin_m` from the line (else it is committed), the whole
/// crossing (to the corridor's exit, at `v_nom`, plus `yield_time_margin_s`) is checked
/// against the patrol moving along its line at `speed_mps` in its present direction
/// (either direction when it is nearly stopped, i.e. turning at an end), reflected at the
/// line's ends; if they would come within rho + `yield_margin_m`, the AMR waits.
pub fn corridor_yield(
    params: &AvoidParams,
    amr_p: Vector2<f64>,
    v_nom: f64,
    amr_radius_m: f64,
    shift: &dyn Fn(f64) -> Vector2<f64>,
    patrols: &[PatrolTrack],
) -> Option<usize> {
    if !params.enabled || params.yield_margin_m < 0.0 || v_nom <= 0.0 {
        return None;
    }
    let ds = 0.005;
    for (i, pt) in patrols.iter().enumerate() {
        if pt.line.is_empty() {
            continue;
        }
        let rho = pt.radius_m + amr_radius_m + params.safety_margin_m;
        let w = rho + params.yield_margin_m;
        let d_now = polyline_nearest(&pt.line, amr_p).0;
        if d_now < pt.radius_m + amr_radius_m + params.yield_margin_m {
            continue; // too deep to wait there: committed, the cone's business
        }
        let n = (params.yield_lookahead_m / ds).ceil() as u32;
        let n_stop = ((params.yield_stop_m / ds).ceil() as u32).min(n);
        let dist = |k: u32| polyline_nearest(&pt.line, amr_p + shift(f64::from(k) * ds)).0;
        let inside = |k: u32| dist(k) < w;
        // Entering the corridor, or going deeper into its edge (a path hugging it).
        let Some(k_in) = (1..=n_stop).find(|&k| {
            let d = dist(k);
            d < w && d < d_now - 1e-3
        }) else {
            continue;
        };
        let k_out = (k_in..=n).find(|&k| !inside(k)).unwrap_or(n);
        let cross_s = f64::from(k_out) * ds / v_nom + params.yield_time_margin_s;
        let (_, s_now) = polyline_nearest(&pt.line, pt.motion.p);
        let ahead =
            polyline_reflected(&pt.line, s_now + 1e-3) - polyline_reflected(&pt.line, s_now);
        let along = pt.motion.v.dot(&ahead);
        let v = pt.speed_mps.max(pt.motion.v.norm());
        let dirs: &[f64] = if pt.motion.v.norm() < 0.3 * v {
            &[1.0, -1.0]
        } else if along >= 0.0 {
            &[1.0]
        } else {
            &[-1.0]
        };
        let step = params.path_step_s.clamp(1e-3, 0.05);
        let m = (cross_s / step).ceil() as u32;
        let conflict = (0..=m).any(|k| {
            let t = f64::from(k) * step;
            let p = amr_p + shift((v_nom * t).min(f64::from(k_out) * ds));
            dirs.iter().any(|dir| {
                let q = polyline_reflected(&pt.line, s_now + dir * v * t);
                (q - p).norm() < w
            })
        });
        if conflict {
            return Some(i);
        }
    }
    None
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
            decide(&p, amr, 0.0, 0.4, 0.0, 0.05, &obs, &|_| true, None)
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
            decide(&p, amr, 0.0, 0.4, 0.0, 0.05, &far, &|_| true, None),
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
        match decide(&p, amr, 0.0, 0.4, 0.0, 0.05, &obs, &|_| true, None) {
            Avoidance::Slow { speed_mps, .. } => assert!(speed_mps < 0.4),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn keeps_avoiding_while_the_wanted_heading_is_in_the_cone() {
        // Already turned 40 degrees left (alpha -0.7) for an obstacle coming head-on: the
        // current velocity is clear of the cone, but the path (wanted heading 0) is not,
        // so the AMR does not go back to following yet.
        let p = AvoidParams::default();
        let amr = m(0.0, 0.0, 0.4 * 0.7f64.cos(), -0.4 * 0.7f64.sin());
        let obs = [(m(0.6, 0.0, -0.3, 0.0), 0.05)];
        let now = Cone::new(amr.p, amr.v, obs[0].0.p, obs[0].0.v, 0.13);
        assert!(!now.threat(), "{now:?}");
        let d = decide(
            &p,
            amr,
            -0.7,
            0.4,
            0.0,
            0.05,
            &obs,
            &|_| true,
            Some((0, -1.0)),
        );
        assert_ne!(d, Avoidance::Clear);
        // Once the obstacle is behind, following resumes.
        let behind = [(m(-0.3, 0.0, -0.3, 0.0), 0.05)];
        assert_eq!(
            decide(
                &p,
                amr,
                -0.7,
                0.4,
                0.0,
                0.05,
                &behind,
                &|_| true,
                Some((0, -1.0))
            ),
            Avoidance::Clear
        );
    }

    #[test]
    fn crossing_obstacle_is_passed_behind_and_never_waited_for_in_its_band() {
        let p = AvoidParams::default();
        // Crossing from the north (-y) toward the south ahead: passing behind it means
        // turning left (negative), toward where it comes from.
        let amr = m(0.0, 0.0, 0.4, 0.0);
        let obs = [(m(0.4, -0.2, 0.0, 0.276), 0.05)];
        match decide(&p, amr, 0.0, 0.4, 0.0, 0.05, &obs, &|_| true, None) {
            Avoidance::Turn { d_alpha_rad, .. } => assert!(d_alpha_rad < 0.0),
            other => panic!("{other:?}"),
        }
        // Standing in its band (it comes straight at the AMR from the south): stopping
        // is not an answer.
        let obs = [(m(0.0, 0.3, 0.0, -0.276), 0.05)];
        let d = decide(&p, amr, 0.0, 0.4, 0.0, 0.05, &obs, &|_| true, None);
        assert!(
            !matches!(d, Avoidance::Slow { speed_mps, .. } if speed_mps < 0.1),
            "{d:?}"
        );
    }

    #[test]
    fn path_look_ahead_waits_for_a_crossing_patrol() {
        let p = AvoidParams::default();
        // The path runs east; a patrol 0.3 m ahead crosses it from the north, 0.25 m up.
        let shift = |d: f64| Vector2::new(d, 0.0);
        let obs = [(m(0.3, -0.25, 0.0, 0.276), 0.05)];
        let (v, i) = path_speed(&p, Vector2::zeros(), 0.44, 0.05, &shift, &obs).unwrap();
        assert_eq!(i, 0);
        assert!(v.unwrap() < 0.44, "{v:?}");
        // Far to the side of the path: full speed.
        let far = [(m(0.3, -1.5, 0.0, 0.1), 0.05)];
        assert_eq!(
            path_speed(&p, Vector2::zeros(), 0.44, 0.05, &shift, &far),
            None
        );
    }

    /// Corridor yield: an AMR 0.2 m west of a north-south patrol line, its path due east
    /// across it. It waits at the corridor's edge for a patrol coming toward the crossing,
    /// not for one moving away or far off, and never inside the corridor.
    #[test]
    fn corridor_yield_waits_outside_for_a_crossing_patrol() {
        let params = AvoidParams::default();
        let line = vec![Vector2::new(0.0, -1.0), Vector2::new(0.0, 1.0)];
        let track = |py: f64, vy: f64| PatrolTrack {
            line: line.clone(),
            motion: m(0.0, py, 0.0, vy),
            speed_mps: 0.2,
            radius_m: 0.05,
        };
        let east = |d: f64| Vector2::new(d, 0.0);
        // The corridor's half-width is 0.05 + 0.05 + 0.03 + 0.01 = 0.14 m.
        let edge = Vector2::new(-0.15, 0.0);
        let yield_to =
            |p: Vector2<f64>, t: PatrolTrack| corridor_yield(&params, p, 0.2, 0.05, &east, &[t]);
        assert_eq!(yield_to(edge, track(-0.3, 0.2)), Some(0));
        assert_eq!(yield_to(edge, track(0.3, 0.2)), None, "moving away");
        assert_eq!(yield_to(edge, track(-0.95, -0.2)), None, "far, moving away");
        // Turning at its end (nearly stopped): either way, so near the crossing it waits.
        assert_eq!(yield_to(edge, track(0.2, 0.0)), Some(0));
        // Too far from the corridor to stop yet, or already committed inside it.
        assert_eq!(yield_to(Vector2::new(-0.3, 0.0), track(-0.3, 0.2)), None);
        assert_eq!(yield_to(Vector2::new(-0.05, 0.0), track(-0.3, 0.2)), None);
        let mut off = params.clone();
        off.yield_margin_m = -1.0;
        assert_eq!(
            corridor_yield(&off, edge, 0.2, 0.05, &east, &[track(-0.3, 0.2)]),
            None
        );
    }
}
