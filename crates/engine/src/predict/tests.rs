use super::*;

fn params() -> PredictionParams {
    PredictionParams::default()
}

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

#[test]
fn observed_obstacles_keep_their_velocity() {
    let p = Prediction::observed(&params(), [(v(0.0, 0.0), v(0.3, 0.0))], 0.05);
    let at: Vec<_> = p.positions(0, 1.0).collect();
    assert_eq!(at.len(), 1);
    assert!((at[0] - v(0.3, 0.0)).norm() < 1e-12);
    assert_eq!(p.kind(), PredictionKind::Observed);
}

#[test]
fn a_line_is_driven_back_at_its_end_and_both_ways_when_stopped() {
    let line = Line::new(vec![v(0.0, 0.0), v(1.0, 0.0)]);
    let p = Prediction::along_lines(
        &params(),
        &[(v(0.8, 0.0), v(0.3, 0.0))],
        std::slice::from_ref(&line),
        &[0.3],
        0.05,
    );
    // After 1 s at 0.3 m/s it turned at x = 1 and is back at 0.9; constant velocity would say 1.1.
    let at: Vec<_> = p.positions(0, 1.0).collect();
    assert_eq!(at.len(), 1);
    assert!((at[0] - v(0.9, 0.0)).norm() < 1e-9, "{at:?}");
    let o = Prediction::observed(&params(), [(v(0.8, 0.0), v(0.3, 0.0))], 0.05);
    assert!((o.positions(0, 1.0).next().unwrap() - v(1.1, 0.0)).norm() < 1e-9);
    // Nearly stopped: either way.
    let s = Prediction::along_lines(
        &params(),
        &[(v(0.5, 0.0), v(0.01, 0.0))],
        &[line],
        &[0.3],
        0.05,
    );
    let at: Vec<_> = s.positions(0, 1.0).collect();
    assert_eq!(at.len(), 2);
    assert!(at.iter().any(|q| (q - v(0.8, 0.0)).norm() < 1e-9));
    assert!(at.iter().any(|q| (q - v(0.2, 0.0)).norm() < 1e-9));
}

#[test]
fn waiting_outside_a_crossing_is_clear_and_crossing_is_not() {
    // A patrol coming down x = 0 toward a robot that drives east along y = 0.
    let p = Prediction::observed(&params(), [(v(0.0, -0.5), v(0.0, 0.3))], 0.05);
    let reach = 0.08;
    let go = |t: f64| v(-0.5 + 0.4 * t, 0.0);
    let c = p
        .first_conflict(&go, reach)
        .expect("crossing in front of it");
    assert!(c.obstacle == 0 && c.t > 1.0 && c.t < 2.0, "{c:?}");
    assert_eq!(p.standing_conflict(v(-0.5, 0.0), reach), None);
    // Standing on its way is not clear: it does not stop for the robot.
    assert!(p.standing_conflict(v(0.0, 0.0), reach).is_some());
    assert!(p.smallest_gap(&go, 2.0) < reach);
}

#[test]
fn cells_reached_come_with_their_earliest_time() {
    // One cell a second east from the centre of cell (0, 0), cells of 1: the grid's units.
    let p = Prediction::observed(&params(), [(v(0.5, 0.5), v(1.0, 0.0))], 0.0);
    let cells = p.cells_reached(1.0, 0.0, 2.0);
    let t_of = |x: i32| {
        cells
            .iter()
            .find(|(c, _)| *c == Cell::new(x, 0))
            .map(|(_, t)| *t)
    };
    assert_eq!(t_of(0), Some(0.0));
    assert!((t_of(1).unwrap() - 0.5).abs() < 1e-9, "{cells:?}");
    assert!(t_of(2).is_some() && t_of(3).is_none());
    assert!(cells.iter().all(|(c, _)| c.y == 0));
}

#[test]
fn velocity_is_the_slope_of_the_tracked_positions() {
    let mut e = VelocityEstimator::new(2, 0.2);
    for i in 0..10 {
        let t = f64::from(i) * 0.05;
        e.observe(t, [v(0.3 * t, -0.1 * t), v(1.0, 1.0)]);
    }
    assert!((e.velocity(0) - v(0.3, -0.1)).norm() < 1e-9);
    assert!(e.velocity(1).norm() < 1e-12);
    // A repeated frame adds nothing.
    let before = e.velocity(0);
    e.observe(0.45, [v(9.0, 9.0), v(1.0, 1.0)]);
    assert_eq!(e.velocity(0), before);
    assert_eq!(VelocityEstimator::new(1, 0.2).velocity(0), Vector2::zeros());
}

/// Each cell once, at the earliest instant any disc covers it, in the order the obstacles
/// and instants first reach it: as a plain search of the list built so far finds it.
#[test]
fn cells_reached_are_each_cell_once_at_its_earliest_instant_in_order() {
    let line = Line::new(vec![v(0.2, 0.1), v(0.2, 0.9), v(0.6, 0.9)]);
    let now = [
        (v(0.3, 0.3), v(0.25, 0.1)),
        (v(0.2, 0.5), v(0.0, 0.01)),
        (v(0.9, 0.2), v(-0.3, 0.0)),
    ];
    let lines = [line.clone(), line.clone(), line];
    for p in [
        Prediction::observed(&params(), now, 0.05),
        Prediction::along_lines(&params(), &now, &lines, &[0.3, 0.3, 0.3], 0.05),
    ] {
        let (cell, reach, within) = (0.05, 0.07, 1.5);
        let mut plain: Vec<(Cell, f64)> = Vec::new();
        let n = (within / p.step_s()).ceil() as u32;
        for k in 0..p.obstacles().len() {
            for i in 0..=n {
                let t = (f64::from(i) * p.step_s()).min(within);
                for q in p.positions(k, t) {
                    for c in cells_within(q, 0.05 + reach, cell) {
                        match plain.iter_mut().find(|(d, _)| *d == c) {
                            Some(e) => e.1 = e.1.min(t),
                            None => plain.push((c, t)),
                        }
                    }
                }
            }
        }
        assert!(plain.len() > 50, "{} cells", plain.len());
        assert_eq!(p.cells_reached(cell, reach, within), plain);
    }
}

#[test]
fn a_stopping_obstacle_is_also_predicted_back_the_way_it_came_and_a_driving_one_not() {
    // It drove +x at 0.3 m/s and has all but stopped (turning): it may come back.
    let peak = [v(0.3, 0.0)];
    let stopping =
        Prediction::observed_with_reversals(&params(), &[(v(1.0, 0.0), v(0.02, 0.0))], &peak, 0.05);
    let at: Vec<_> = stopping.positions(0, 1.0).collect();
    assert_eq!(at.len(), 2, "{at:?}");
    assert!(at.iter().any(|q| (q - v(0.7, 0.0)).norm() < 1e-9), "{at:?}");
    // Still at speed: its velocity only.
    let driving =
        Prediction::observed_with_reversals(&params(), &[(v(1.0, 0.0), v(0.29, 0.0))], &peak, 0.05);
    assert_eq!(driving.positions(0, 1.0).count(), 1);
    // Switched off: its velocity only, stopping or not.
    let off = Prediction::observed_with_reversals(
        &PredictionParams {
            reversal_fraction: 0.0,
            ..params()
        },
        &[(v(1.0, 0.0), v(0.02, 0.0))],
        &peak,
        0.05,
    );
    assert_eq!(off.positions(0, 1.0).count(), 1);
}

#[test]
fn the_peak_is_the_fastest_estimate_of_the_last_second() {
    let mut e = VelocityEstimator::new(1, 0.2);
    // 0.3 m/s for 1 s, then standing for 0.5 s: the peak remembers the drive.
    for i in 0..=30 {
        let t = f64::from(i) * 0.05;
        let x = 0.3 * t.min(1.0);
        e.observe(t, [v(x, 0.0)]);
    }
    assert!(e.velocity(0).norm() < 1e-9);
    assert!((e.peak(0) - v(0.3, 0.0)).norm() < 1e-6, "{:?}", e.peak(0));
    // A second more of standing: forgotten.
    for i in 31..=55 {
        e.observe(f64::from(i) * 0.05, [v(0.3, 0.0)]);
    }
    assert!(e.peak(0).norm() < 1e-9);
}

#[test]
fn standing_after_a_drive_is_judged_as_the_whole_path_would_be() {
    // A patrol coming down x = 0.5; an AMR that drives along y = 0 and stops.
    let p = Prediction::observed(&params(), [(v(0.5, -0.6), v(0.0, 0.3))], 0.05);
    let reach = 0.08;
    let mut seen = (false, false);
    for &(x0, stop) in &[(0.1, 0.3), (0.3, 0.5), (0.44, 0.1), (-0.5, 1.0)] {
        let drive = |t: f64| v(x0 + 0.4 * t.min(stop), 0.0);
        let whole = p.first_conflict_within(&drive, reach, 4.0);
        let after = p.standing_conflict_after(drive(stop), reach, stop, 4.0);
        // The way there is clear in each case; then both see the same contact.
        assert!(
            p.first_conflict_within(&|t| drive(t.min(stop)), reach, stop)
                .is_none()
        );
        assert_eq!(whole, after, "from {x0}, stopping at {stop} s");
        if after.is_some() {
            seen.0 = true;
        } else {
            seen.1 = true;
        }
    }
    assert_eq!(
        seen,
        (true, true),
        "both a contact and none among the cases"
    );
}

/// The conflict queries skip an obstacle too far away to come within reach by a step's
/// end: they must answer as the plain walk over every step and obstacle does.
#[test]
fn skipping_far_obstacles_changes_no_conflict() {
    use rand::{RngExt, SeedableRng};
    let plain = |p: &Prediction, path: &dyn Fn(f64) -> Vector2<f64>, reach: f64, from: u32| {
        let (step, horizon) = (p.step_s(), p.horizon_s());
        let n = (horizon / step).ceil() as u32;
        (from + 1..=n).find_map(|j| {
            let t = (f64::from(j - 1) * step, (f64::from(j) * step).min(horizon));
            (0..p.obstacles().len())
                .find(|&k| p.gap_between(k, (path(t.0), path(t.1)), t) < reach)
                .map(|obstacle| Conflict { t: t.0, obstacle })
        })
    };
    let mut rng = crate::Rng::seed_from_u64(7);
    let mut r = |a: f64, b: f64| rng.random_range(a..b);
    let line = Line::new(vec![v(0.2, 0.1), v(0.2, 0.9), v(0.6, 0.9)]);
    let (mut hits, mut clear) = (0, 0);
    for _ in 0..400 {
        let now: Vec<_> = (0..3)
            .map(|_| (v(r(0.0, 1.0), r(0.0, 1.0)), v(r(-0.3, 0.3), r(-0.3, 0.3))))
            .collect();
        let lines = vec![line.clone(); 3];
        let p = if r(0.0, 1.0) < 0.5 {
            Prediction::observed(&params(), now.iter().copied(), 0.05)
        } else {
            Prediction::along_lines(&params(), &now, &lines, &[0.3; 3], 0.05)
        };
        let (q, w) = (v(r(0.0, 1.0), r(0.0, 1.0)), v(r(-0.4, 0.4), r(-0.4, 0.4)));
        let go = move |t: f64| q + w * t;
        let reach = r(0.0, 0.1);
        let c = p.first_conflict(&go, reach);
        assert_eq!(c, plain(&p, &go, reach, 0));
        assert_eq!(p.standing_conflict(q, reach), plain(&p, &|_| q, reach, 0));
        let here = p.standing_conflict_after(q, reach, 0.5, p.horizon_s());
        assert_eq!(here, plain(&p, &|_| q, reach, 5));
        if c.is_some() {
            hits += 1;
        } else {
            clear += 1;
        }
    }
    assert!(hits > 40 && clear > 40, "{hits} conflicts, {clear} clear");
}

#[test]
fn a_shuttle_whose_far_end_was_not_seen_may_turn_back_at_any_moment() {
    let vel = v(-0.44, 0.0);
    // Turned at 0.75, heading -x for an end not seen yet: its velocity, and back at once.
    let (t, p) = trail::patrol(1.0);
    let pred = Prediction::observed(&params(), [(p, vel)], 0.05).with_beats(&t, &params());
    let at: Vec<_> = pred.positions(0, 0.5).collect();
    assert_eq!(at.len(), 2, "{at:?}");
    assert!(
        at.iter().any(|q| (q - (p + vel * 0.5)).norm() < 1e-9),
        "{at:?}"
    );
    assert!(
        at.iter().any(|q| (q - (p - vel * 0.5)).norm() < 1e-9),
        "{at:?}"
    );
    // So whoever follows it, standing behind it on its beat, is in its way.
    let behind = p + v(0.1, 0.0);
    assert!(pred.standing_conflict(behind, 0.04).is_some());
    // Without reversals, or before it was seen to turn, only its velocity.
    let off = PredictionParams {
        reversal_fraction: 0.0,
        ..params()
    };
    let pred = Prediction::observed(&off, [(p, vel)], 0.05).with_beats(&t, &off);
    assert_eq!(pred.positions(0, 0.5).count(), 1);
    assert!(pred.standing_conflict(behind, 0.04).is_none());
    let (t, p) = trail::patrol(0.3);
    let pred = Prediction::observed(&params(), [(p, -vel)], 0.05).with_beats(&t, &params());
    assert_eq!(pred.positions(0, 0.5).count(), 1);
    // Once both ends were seen, the beat stands in for it: to the turn ahead and back.
    let (t, p) = trail::patrol(2.0);
    let pred = Prediction::observed(&params(), [(p, -vel)], 0.05).with_beats(&t, &params());
    assert_eq!(pred.positions(0, 0.5).count(), 1);
}
