//! Gap acceptance (recovery's, as a driver's at a crossing): from a place where standing
//! is safe, the AMR goes on only if it can reach, before its route meets an obstacle, a
//! point where it could stop and stand safely. Otherwise it waits where it is: an AMR
//! that stops on an obstacle's way (in a door, in a corridor) may find no way out in time,
//! one that waits before it never has to.

use crate::predict::{Conflict, Prediction};
use nalgebra::Vector2;

/// The route's first predicted contact within `within_s` when no point of the route
/// before it is safe to stop at (to stand on for twice the horizon, as a back-off's
/// refuge: a place only just out of reach now is no place to stop): the gap is refused. `None`: the route ahead is clear over `within_s`, or the AMR can go on at
/// least to a safe stop. `route(t)` is the AMR's position `t` from now, following its
/// route.
pub(crate) fn refused(
    prediction: &Prediction,
    route: &dyn Fn(f64) -> Vector2<f64>,
    reach_m: f64,
    within_s: f64,
) -> Option<Conflict> {
    let hit = prediction.first_conflict(route, reach_m)?;
    if hit.t >= within_s {
        return None;
    }
    // The samples before the contact's: driving up to each of them is clear.
    let step = prediction.step_s();
    let stand_s = 2.0 * prediction.horizon_s();
    let mut last = route(0.0);
    for k in 1.. {
        let stop = f64::from(k) * step;
        if stop >= hit.t - 1e-9 {
            break;
        }
        let q = route(stop);
        if (q - last).norm() < 1e-9 {
            // The route's end: no new place to stop at.
            break;
        }
        last = q;
        let stands_safely = prediction
            .standing_conflict_after(q, reach_m, stop, stand_s)
            .is_none();
        if stands_safely {
            return None;
        }
    }
    Some(hit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predict::PredictionParams;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    #[test]
    fn a_crossing_is_refused_unless_there_is_a_safe_stop_before_it() {
        // A patrol coming down x = 0.5 across the AMR's way along y = 0, there in 0.5 s.
        let p = Prediction::observed(
            &PredictionParams::default(),
            [(v(0.5, -0.15), v(0.0, 0.3))],
            0.05,
        );
        let reach = 0.08;
        // From x = 0.4 at 0.4 m/s the AMR meets it at the crossing, and every stop before
        // the contact is within reach of the patrol's way: refused.
        let near = |t: f64| v(0.4 + 0.4 * t, 0.0);
        let c = refused(&p, &near, reach, 2.0).expect("refused");
        assert_eq!(c.obstacle, 0);
        // From farther back the AMR can stop short of the patrol's way first: accepted
        // (it goes on to that stop, and decides again from there).
        let far = |t: f64| v(0.1 + 0.4 * t, 0.0);
        let hit = p.first_conflict(&far, reach).expect("it meets the patrol");
        assert!(hit.t > 0.5, "{hit:?}");
        assert_eq!(refused(&p, &far, reach, 2.0), None);
        // A contact beyond the window is not judged.
        assert_eq!(refused(&p, &near, reach, 0.1), None);
    }
}
