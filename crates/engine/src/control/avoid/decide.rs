//! The AMR's response to the patrols in one tick (see the parent module's docs): follow
//! when following is predicted clear; else the first clear candidate of: slowing down
//! along the route (Eq. 21's slow-down, then lower speeds to a stop), the Eq. 21 turns,
//! the escape headings; else the candidate that touches a patrol last (then: whose conflict
//! comes last).

use super::AvoidParams;
use super::cone::{Encounter, Motion};
use super::predict::{Forecast, Path, PatrolTrack, first_conflict, smallest_gap};
use crate::robot::kinematics::wrap_angle;
use nalgebra::Vector2;

/// What the AMR should do about the patrols this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Avoidance {
    /// No threat: follow the route.
    Clear,
    /// Change heading by this much (rad, positive = right), speed kept.
    Turn { d_alpha_rad: f64, obstacle: usize },
    /// Keep following the route at this speed, m/s (0 = wait).
    Slow { speed_mps: f64, obstacle: usize },
}

/// What the AMR knows in a tick.
pub struct Scene<'a> {
    /// Its position and velocity.
    pub amr: Motion,
    /// Its heading, rad.
    pub heading: f64,
    /// Its cruise speed, m/s.
    pub cruise_mps: f64,
    /// The heading the route follower wants, rad.
    pub wanted: f64,
    pub radius_m: f64,
    /// Its displacement after `d` metres along its route.
    pub shift: &'a dyn Fn(f64) -> Vector2<f64>,
    /// Whether a heading keeps clear of the static obstacles.
    pub heading_free: &'a dyn Fn(f64) -> bool,
    /// The patrols.
    pub patrols: &'a [PatrolTrack<'a>],
    /// The patrol avoided last tick and the side of its turn (0 = slowed), if any.
    pub active: Option<(usize, f64)>,
}

/// A candidate, how it moves, and when its first conflict comes (infinite = clear).
struct Judged<'a> {
    avoidance: Avoidance,
    path: Path<'a>,
    conflict_s: f64,
    turn: f64,
}

/// When following the route first comes within rho of a patrol, s (infinite = clear over
/// the horizon, or avoidance off): at cruise speed, or (`best`) at the best of the speeds
/// the avoider can slow to along it, a stop included.
pub fn route_conflict_s(p: &AvoidParams, s: &Scene<'_>, best: bool) -> f64 {
    if !p.enabled || s.patrols.is_empty() {
        return f64::INFINITY;
    }
    let forecasts = forecasts(p, s);
    let n = p.slow_steps.max(1);
    let speeds: Vec<f64> = if best {
        (0..=n + 1)
            .map(|i| s.cruise_mps * f64::from(n + 1 - i) / f64::from(n + 1))
            .collect()
    } else {
        vec![s.cruise_mps]
    };
    speeds
        .into_iter()
        .map(|speed| {
            let path = Path::Route {
                speed,
                shift: s.shift,
            };
            first_conflict(
                s.amr.p,
                path,
                &forecasts,
                p.horizon_s,
                p.predict_step_s.max(1e-3),
            )
            .map_or(f64::INFINITY, |(t, _)| t)
        })
        .fold(0.0, f64::max)
}

/// When the AMR driving straight toward `target` (m) at cruise speed, and on past it,
/// first comes within rho of a patrol, s; at `target` = its position, when waiting there
/// does (infinite = clear over the horizon, or avoidance off).
pub fn heading_conflict_s(p: &AvoidParams, s: &Scene<'_>, target: Vector2<f64>) -> f64 {
    if !p.enabled || s.patrols.is_empty() {
        return f64::INFINITY;
    }
    let forecasts = forecasts(p, s);
    let d = target - s.amr.p;
    let path = if d.norm() < 1e-9 {
        Path::Heading {
            heading: 0.0,
            speed: 0.0,
        }
    } else {
        Path::Heading {
            heading: d.y.atan2(d.x),
            speed: s.cruise_mps,
        }
    };
    first_conflict(
        s.amr.p,
        path,
        &forecasts,
        p.horizon_s,
        p.predict_step_s.max(1e-3),
    )
    .map_or(f64::INFINITY, |(t, _)| t)
}

/// The smallest gap to a patrol's disc enlarged to rho (m, negative = within rho) of the
/// AMR on the arc of a wheel command (forward speed `speed_mps`, turn rate `omega_rad_s`
/// from its heading; 0, 0 = standing) within `horizon_s` (infinite with avoidance off or
/// no patrols): how the command actually sent is judged, as the candidates above are
/// judged on straight lines.
pub fn arc_gap_m(
    p: &AvoidParams,
    s: &Scene<'_>,
    speed_mps: f64,
    omega_rad_s: f64,
    horizon_s: f64,
) -> f64 {
    if !p.enabled || s.patrols.is_empty() || horizon_s <= 0.0 {
        return f64::INFINITY;
    }
    let path = Path::Arc {
        heading: s.heading,
        speed: speed_mps,
        omega: omega_rad_s,
    };
    // Samples of at most a quarter of the horizon: a guard's horizon is short.
    let step = p.predict_step_s.max(1e-3).min(0.25 * horizon_s);
    smallest_gap(s.amr.p, path, &forecasts(p, s), horizon_s, step)
}

fn forecasts(p: &AvoidParams, s: &Scene<'_>) -> Vec<(Forecast, f64)> {
    s.patrols
        .iter()
        .map(|t| {
            (
                Forecast::of(t, p.predict_along_lines),
                t.radius_m + s.radius_m + p.safety_margin_m,
            )
        })
        .collect()
}

/// Decide the response (see the module docs).
pub fn decide(p: &AvoidParams, s: &Scene<'_>) -> Avoidance {
    if !p.enabled || s.patrols.is_empty() {
        return Avoidance::Clear;
    }
    let forecasts = forecasts(p, s);
    let step = p.predict_step_s.max(1e-3);
    let conflict = |path: Path<'_>| first_conflict(s.amr.p, path, &forecasts, p.horizon_s, step);
    let route = |speed: f64| Path::Route {
        speed,
        shift: s.shift,
    };
    let Some((_, k)) = conflict(route(s.cruise_mps)) else {
        return Avoidance::Clear;
    };
    let mut judged: Vec<Judged> = Vec::new();
    let mut judge = |avoidance: Avoidance, path, turn: f64| -> bool {
        let c = conflict(path);
        judged.push(Judged {
            avoidance,
            path,
            conflict_s: c.map_or(f64::INFINITY, |(t, _)| t),
            turn,
        });
        c.is_none()
    };
    let o = s.patrols[k].motion;
    let rho = forecasts[k].1;
    let v_a = s.cruise_mps.max(p.min_speed_mps);
    let meet = Encounter {
        p: s.amr.p,
        alpha: s.wanted,
        v_a,
        o,
        rho,
    };
    // Slow down along the route: Eq. 21's speed, then evenly lower ones to a stop (a
    // speed below the dead band's is a stop).
    let n = p.slow_steps.max(1);
    let mut speeds: Vec<f64> = meet.slow_down(p.gamma_margin_rad).into_iter().collect();
    speeds.extend((1..=n + 1).map(|i| s.cruise_mps * f64::from(n + 1 - i) / f64::from(n + 1)));
    speeds.retain(|v| v.is_finite() && *v < s.cruise_mps);
    speeds.sort_by(|a, b| b.total_cmp(a));
    speeds.dedup();
    for v in speeds {
        let v = if v < p.min_speed_mps { 0.0 } else { v };
        let slow = Avoidance::Slow {
            speed_mps: v,
            obstacle: k,
        };
        if judge(slow, route(v), 0.0) {
            return slow;
        }
    }
    // Turn: the Eq. 21 headings, the side kept for this patrol first, then the smaller.
    let at_heading = Encounter {
        alpha: s.heading,
        ..meet
    };
    let mut turns = at_heading.turns(p.gamma_margin_rad, p.newton_steps);
    turns.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    if let Some(side) = s
        .active
        .and_then(|(a, side)| (a == k && side != 0.0).then_some(side))
    {
        turns.sort_by_key(|t| t * side < 0.0);
    }
    let heading = |h: f64| Path::Heading {
        heading: h,
        speed: s.cruise_mps,
    };
    for t in turns {
        if t.abs() > p.max_turn_rad || !(s.heading_free)(s.heading + t) {
            continue;
        }
        let turn = Avoidance::Turn {
            d_alpha_rad: t,
            obstacle: k,
        };
        if judge(turn, heading(s.heading + t), t.abs()) {
            return turn;
        }
    }
    // Escape: evenly spaced headings, the smallest turn from the wanted heading first.
    let m = p.escape_headings.max(1);
    let mut escapes: Vec<f64> = (0..m)
        .map(|i| wrap_angle(std::f64::consts::TAU * f64::from(i) / f64::from(m)))
        .collect();
    escapes.sort_by(|a, b| {
        let off = |t: f64| wrap_angle(s.heading + t - s.wanted).abs();
        off(*a).total_cmp(&off(*b))
    });
    for t in escapes {
        if !(s.heading_free)(s.heading + t) {
            continue;
        }
        let turn = Avoidance::Turn {
            d_alpha_rad: t,
            obstacle: k,
        };
        if judge(turn, heading(s.heading + t), t.abs()) {
            return turn;
        }
    }
    // Nothing is clear. Rho's margin cannot be kept, so the discs themselves decide: the
    // candidate that touches a patrol last (a robot already within rho of a passing patrol
    // that would only graze the margin standing still must not drive into it), then the one
    // whose conflict comes last, then the smaller turn.
    let touching: Vec<(Forecast, f64)> = forecasts
        .iter()
        .map(|(f, rho)| (f.clone(), rho - p.safety_margin_m))
        .collect();
    let touch_s = |path: Path<'_>| {
        if !p.touch_fallback {
            return 0.0;
        }
        first_conflict(s.amr.p, path, &touching, p.horizon_s, step)
            .map_or(f64::INFINITY, |(t, _)| t)
    };
    let ranked: Vec<(f64, &Judged<'_>)> = judged.iter().map(|j| (touch_s(j.path), j)).collect();
    ranked
        .iter()
        .max_by(|(ta, a), (tb, b)| {
            ta.total_cmp(tb)
                .then(a.conflict_s.total_cmp(&b.conflict_s))
                .then(b.turn.total_cmp(&a.turn))
        })
        .map_or(
            Avoidance::Slow {
                speed_mps: 0.0,
                obstacle: k,
            },
            |(_, j)| j.avoidance,
        )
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

    fn scene<'a>(
        patrols: &'a [PatrolTrack<'a>],
        shift: &'a dyn Fn(f64) -> Vector2<f64>,
        free: &'a dyn Fn(f64) -> bool,
    ) -> Scene<'a> {
        Scene {
            amr: m(0.0, 0.0, 0.4, 0.0),
            heading: 0.0,
            cruise_mps: 0.4,
            wanted: 0.0,
            radius_m: 0.05,
            shift,
            heading_free: free,
            patrols,
            active: None,
        }
    }

    fn track(line: &[Vector2<f64>], motion: Motion) -> PatrolTrack<'_> {
        PatrolTrack {
            line,
            motion,
            speed_mps: 0.3,
            radius_m: 0.05,
        }
    }

    #[test]
    fn a_patrol_crossing_ahead_is_waited_for_outside_its_band() {
        let p = AvoidParams::default();
        let line = [Vector2::new(0.5, -1.0), Vector2::new(0.5, 1.0)];
        let east = |d: f64| Vector2::new(d, 0.0);
        let free = |_: f64| true;
        let pt = [track(&line, m(0.5, -0.4, 0.0, 0.3))];
        match decide(&p, &scene(&pt, &east, &free)) {
            Avoidance::Slow {
                speed_mps,
                obstacle,
            } => {
                assert_eq!(obstacle, 0);
                assert!(speed_mps < 0.4, "{speed_mps}");
            }
            other => panic!("expected a slow-down, got {other:?}"),
        }
        // Moving away from the route: clear.
        let away = [track(&line, m(0.5, -0.4, 0.0, -0.3))];
        assert_eq!(decide(&p, &scene(&away, &east, &free)), Avoidance::Clear);
    }

    #[test]
    fn a_head_on_patrol_on_the_route_is_turned_away_from() {
        let p = AvoidParams::default();
        // The patrol runs along the AMR's route toward it: waiting is no escape.
        let line = [Vector2::new(-1.0, 0.0), Vector2::new(2.0, 0.0)];
        let east = |d: f64| Vector2::new(d, 0.0);
        let free = |_: f64| true;
        let pt = [track(&line, m(0.7, 0.0, -0.3, 0.0))];
        let a = decide(&p, &scene(&pt, &east, &free));
        assert!(matches!(a, Avoidance::Turn { .. }), "{a:?}");
        // With every heading blocked by walls, the AMR still answers.
        let walls = |_: f64| false;
        assert!(matches!(
            decide(&p, &scene(&pt, &east, &walls)),
            Avoidance::Slow { .. }
        ));
        // Off: always clear.
        let off = AvoidParams {
            enabled: false,
            ..AvoidParams::default()
        };
        assert_eq!(decide(&off, &scene(&pt, &east, &free)), Avoidance::Clear);
    }

    #[test]
    fn inside_rho_with_nothing_clear_the_amr_does_not_drive_into_a_passing_patrol() {
        // 0.115 m above a patrol's line, within rho (0.13 m) of the patrol passing below,
        // facing the line, walls on either side of that heading: every candidate conflicts
        // at once. Standing, the discs never touch (0.115 > 0.1); straight on, they do.
        let line = [Vector2::new(-1.0, 0.0), Vector2::new(2.0, 0.0)];
        let down = |d: f64| Vector2::new(0.0, -d);
        let narrow = |h: f64| wrap_angle(h + std::f64::consts::FRAC_PI_2).abs() < 0.3;
        let pt = [track(&line, m(0.03, 0.0, -0.3, 0.0))];
        let s = Scene {
            amr: m(0.0, 0.115, 0.0, -0.4),
            heading: -std::f64::consts::FRAC_PI_2,
            wanted: -std::f64::consts::FRAC_PI_2,
            ..scene(&pt, &down, &narrow)
        };
        let p = AvoidParams::default();
        assert_eq!(
            decide(&p, &s),
            Avoidance::Slow {
                speed_mps: 0.0,
                obstacle: 0
            }
        );
        // Ranked by rho's conflict alone, every candidate ties at 0 and straight on wins.
        let rho_only = AvoidParams {
            touch_fallback: false,
            ..p
        };
        assert_eq!(
            decide(&rho_only, &s),
            Avoidance::Turn {
                d_alpha_rad: 0.0,
                obstacle: 0
            }
        );
    }
}
