//! Where the robots will be (CHOICE, docs/algorithms.md "Execution"): the collision cone
//! of Eq. 15-16 assumes both robots keep their velocities, but a patrol follows its known
//! line and turns at its ends, and the AMR follows a bending route. So a candidate motion
//! of the AMR is judged by predicting both over a short horizon: each patrol along its
//! line (reflected at the ends) at its cruise speed, the AMR along its route or on a
//! straight heading. The first time they come within rho is the candidate's conflict.

use super::cone::Motion;
use nalgebra::Vector2;

/// A patrol as the AMR knows it: its line (cell centres, m), what was observed of it, its
/// cruise speed and its radius. Without a line it is predicted at constant velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct PatrolTrack<'a> {
    pub line: &'a [Vector2<f64>],
    pub motion: Motion,
    /// Cruise speed assumed for the prediction (at least the observed one), m/s.
    pub speed_mps: f64,
    pub radius_m: f64,
}

/// Nearest point of a polyline to `q`: (distance, arc length of that point).
pub(crate) fn polyline_nearest(line: &[Vector2<f64>], q: Vector2<f64>) -> (f64, f64) {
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

/// A patrol's predicted positions, one per direction it may be going.
#[derive(Clone)]
pub(crate) struct Forecast {
    line: Vec<Vector2<f64>>,
    start_s: f64,
    offset: Vector2<f64>,
    speed: f64,
    /// +1, -1, or both (nearly stopped: turning at an end).
    dirs: Vec<f64>,
    constant: Option<Motion>,
}

impl Forecast {
    pub fn of(t: &PatrolTrack<'_>, use_line: bool) -> Forecast {
        let observed = t.motion.v.norm();
        if !use_line || t.line.len() < 2 {
            return Forecast {
                line: Vec::new(),
                start_s: 0.0,
                offset: Vector2::zeros(),
                speed: 0.0,
                dirs: Vec::new(),
                constant: Some(t.motion),
            };
        }
        let (_, s_now) = polyline_nearest(t.line, t.motion.p);
        let here = polyline_reflected(t.line, s_now);
        let ahead = polyline_reflected(t.line, s_now + 1e-3) - here;
        let along = t.motion.v.dot(&ahead);
        let speed = t.speed_mps.max(observed);
        let dirs = if observed < 0.3 * speed {
            vec![1.0, -1.0]
        } else if along >= 0.0 {
            vec![1.0]
        } else {
            vec![-1.0]
        };
        Forecast {
            line: t.line.to_vec(),
            start_s: s_now,
            // A patrol off its line is predicted off it by as much.
            offset: t.motion.p - here,
            speed,
            dirs,
            constant: None,
        }
    }

    /// Where the patrol may be at time `t`, one point per direction.
    fn positions(&self, t: f64) -> impl Iterator<Item = Vector2<f64>> + '_ {
        let constant = self.constant.map(|m| m.p + m.v * t);
        let along = self.dirs.iter().map(move |d| {
            polyline_reflected(&self.line, self.start_s + d * self.speed * t) + self.offset
        });
        constant.into_iter().chain(along)
    }

    /// The smallest distance from `q` to where the patrol may be at time `t`.
    #[cfg(test)]
    fn distance_at(&self, q: Vector2<f64>, t: f64) -> f64 {
        self.positions(t)
            .map(|p| (p - q).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// The closest the AMR moving from `q0` to `q1` comes to the patrol between times `t0`
    /// and `t1`, both moving straight between their positions at those times: sampling
    /// alone misses a pass between two samples.
    fn closest_between(&self, q0: Vector2<f64>, q1: Vector2<f64>, t0: f64, t1: f64) -> f64 {
        self.positions(t0)
            .zip(self.positions(t1))
            .map(|(o0, o1)| {
                let r0 = q0 - o0;
                let dr = (q1 - o1) - r0;
                let u = if dr.norm_squared() > 1e-18 {
                    (-r0.dot(&dr) / dr.norm_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (r0 + dr * u).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// How the AMR would move under a candidate.
#[derive(Clone, Copy)]
pub(crate) enum Path<'a> {
    /// Along its route at this speed; `shift(d)` is its displacement `d` m along it.
    Route {
        speed: f64,
        shift: &'a dyn Fn(f64) -> Vector2<f64>,
    },
    /// Straight on a heading at a speed.
    Heading { heading: f64, speed: f64 },
    /// On the arc of a wheel command: forward speed, turn rate (positive = right), from
    /// this heading.
    Arc {
        heading: f64,
        speed: f64,
        omega: f64,
    },
}

impl Path<'_> {
    fn at(&self, p0: Vector2<f64>, t: f64) -> Vector2<f64> {
        match *self {
            Path::Route { speed, shift } => p0 + shift(speed * t),
            Path::Heading { heading, speed } => {
                p0 + Vector2::new(heading.cos(), heading.sin()) * (speed * t)
            }
            Path::Arc {
                heading,
                speed,
                omega,
            } => {
                let start = crate::robot::Pose {
                    x_m: p0.x,
                    y_m: p0.y,
                    heading_rad: heading,
                };
                let q = crate::robot::kinematics::integrate(start, speed, omega, t);
                Vector2::new(q.x_m, q.y_m)
            }
        }
    }
}

/// The predicted gaps of the AMR at `p0` moving on `path` to the patrols' enlarged discs
/// (forecasts with their radii rho): for every interval of `step` s within `horizon` and
/// every patrol, the interval's start, the patrol, and its closest distance - rho (m,
/// negative = within rho), in time order.
fn gaps<'p>(
    p0: Vector2<f64>,
    path: Path<'p>,
    patrols: &'p [(Forecast, f64)],
    horizon: f64,
    step: f64,
) -> impl Iterator<Item = (f64, usize, f64)> + 'p {
    let n = (horizon / step).ceil().max(1.0) as u32;
    // Each sample's position once: the route's shift is not free.
    (1..=n)
        .scan(path.at(p0, 0.0), move |q, k| {
            let (t0, t1) = (f64::from(k - 1) * step, f64::from(k) * step);
            let q1 = path.at(p0, t1);
            Some((t0, t1, std::mem::replace(q, q1), q1))
        })
        .flat_map(move |(t0, t1, q0, q1)| {
            patrols
                .iter()
                .enumerate()
                .map(move |(i, (f, rho))| (t0, i, f.closest_between(q0, q1, t0, t1) - rho))
        })
}

/// The first predicted conflict of the AMR at `p0` moving on `path` with the patrols
/// (forecasts with their enlarged radii rho): its time and the patrol, within `horizon`
/// sampled every `step` s. `None` = clear.
pub(crate) fn first_conflict(
    p0: Vector2<f64>,
    path: Path<'_>,
    patrols: &[(Forecast, f64)],
    horizon: f64,
    step: f64,
) -> Option<(f64, usize)> {
    gaps(p0, path, patrols, horizon, step)
        .find(|&(_, _, gap)| gap < 0.0)
        .map(|(t0, i, _)| (t0, i))
}

/// The smallest predicted gap of the AMR at `p0` moving on `path` to the patrols' enlarged
/// discs (distance - rho, m; negative = within rho) within `horizon`, sampled every `step`
/// s; infinite with no patrols.
pub(crate) fn smallest_gap(
    p0: Vector2<f64>,
    path: Path<'_>,
    patrols: &[(Forecast, f64)],
    horizon: f64,
    step: f64,
) -> f64 {
    gaps(p0, path, patrols, horizon, step).fold(f64::INFINITY, |m, (_, _, gap)| m.min(gap))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(line: &[Vector2<f64>], p: (f64, f64), v: (f64, f64)) -> PatrolTrack<'_> {
        PatrolTrack {
            line,
            motion: Motion {
                p: Vector2::new(p.0, p.1),
                v: Vector2::new(v.0, v.1),
            },
            speed_mps: 0.3,
            radius_m: 0.05,
        }
    }

    #[test]
    fn a_patrol_is_predicted_along_its_line_and_back() {
        let line = [Vector2::new(0.0, 0.0), Vector2::new(1.0, 0.0)];
        let f = Forecast::of(&track(&line, (0.8, 0.0), (0.3, 0.0)), true);
        // After 1 s at 0.3 m/s it has turned at x = 1 and is back at 0.9.
        assert!(f.distance_at(Vector2::new(0.9, 0.0), 1.0) < 1e-9);
        // At constant velocity it would be at 1.1, off the line's end.
        let c = Forecast::of(&track(&line, (0.8, 0.0), (0.3, 0.0)), false);
        assert!(c.distance_at(Vector2::new(1.1, 0.0), 1.0) < 1e-9);
        // Nearly stopped (turning): either way.
        let s = Forecast::of(&track(&line, (0.5, 0.0), (0.01, 0.0)), true);
        assert!(s.distance_at(Vector2::new(0.2, 0.0), 1.0) < 1e-9);
        assert!(s.distance_at(Vector2::new(0.8, 0.0), 1.0) < 1e-9);
    }

    #[test]
    fn waiting_outside_a_crossing_is_clear_and_crossing_is_not() {
        // A patrol coming down x = 0 toward the AMR's straight route along y = 0.
        let line = [Vector2::new(0.0, -1.0), Vector2::new(0.0, 1.0)];
        let f = [(
            Forecast::of(&track(&line, (0.0, -0.5), (0.0, 0.3)), true),
            0.13,
        )];
        let east = |d: f64| Vector2::new(d, 0.0);
        let go = Path::Route {
            speed: 0.4,
            shift: &east,
        };
        let wait = Path::Route {
            speed: 0.0,
            shift: &east,
        };
        let p0 = Vector2::new(-0.5, 0.0);
        let (t, k) = first_conflict(p0, go, &f, 2.0, 0.05).expect("crossing in front of it");
        assert!(k == 0 && t > 1.0 && t < 2.0, "{t}");
        assert_eq!(first_conflict(p0, wait, &f, 2.0, 0.05), None);
    }
}
