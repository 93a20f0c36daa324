//! Recovery's transitions on a small open world: each with its reason.

use super::*;
use crate::grid::Grid;
use crate::predict::PredictionParams;
use nalgebra::Vector2;

fn world() -> GridWorld {
    GridWorld::new(Grid::new(20, 11), Cell::new(1, 5), Cell::new(18, 5))
}

/// No obstacle seen before the test's tick.
static NO_TRAILS: std::sync::LazyLock<Trails> =
    std::sync::LazyLock::new(|| Trails::new(0, 0.05, 0.0));

fn view<'a>(
    t: f64,
    w: &'a GridWorld,
    p: &'a Prediction,
    drive: &'a DriveParams,
    blocked: Option<usize>,
) -> View<'a> {
    let here = Vector2::new(0.275, 0.275);
    View {
        t,
        cell: Cell::new(5, 5),
        blocked,
        holding: false,
        reach_m: 0.08,
        speed_mps: 0.44,
        pose: Pose {
            x_m: 0.275,
            y_m: 0.275,
            heading_rad: 0.0,
        },
        drive,
        period_s: 0.05,
        prediction: p,
        standing: p.standing_conflict(here, 0.08),
        route_conflict: None,
        gap_refused: None,
        trails: &NO_TRAILS,
        world: w,
        cell_size_m: 0.05,
    }
}

#[test]
fn a_blocked_robot_waits_then_replans_around_the_obstacle_after_max_wait() {
    let w = world();
    let d = DriveParams::default();
    // An obstacle standing 0.3 m ahead: standing where the AMR is stays safe.
    let p = Prediction::observed(
        &PredictionParams::default(),
        [(Vector2::new(0.575, 0.275), Vector2::zeros())],
        0.05,
    );
    let mut r = Recovery::new(RecoveryParams::default(), &w);
    assert_eq!(r.step(&view(0.0, &w, &p, &d, Some(0))), Directive::Hold);
    assert_eq!(r.state(), RecoveryState::Wait);
    assert_eq!(r.step(&view(2.0, &w, &p, &d, Some(0))), Directive::Hold);
    let Directive::Replan(avoid) = r.step(&view(5.0, &w, &p, &d, Some(0))) else {
        panic!("a replan after max_wait_s");
    };
    assert!(
        avoid.contains(&Cell::new(11, 5)),
        "the obstacle's cell: {avoid:?}"
    );
    assert_eq!(
        r.replanned(&view(5.0, &w, &p, &d, Some(0)), true),
        Directive::Go
    );
    assert_eq!(r.state(), RecoveryState::Follow);
    assert_eq!((r.counts.waits, r.counts.replans), (1, 1));
    let reasons: Vec<&str> = r.transitions.iter().map(|t| t.reason.as_str()).collect();
    assert_eq!(reasons[0], "the controller stops for obstacle 1");
    assert!(
        reasons.iter().any(|s| s.starts_with("waited 5.0 s")),
        "{reasons:?}"
    );
}

#[test]
fn standing_in_an_obstacles_way_backs_off_out_of_it() {
    let w = world();
    let d = DriveParams::default();
    // Coming down x = 0.275 at 0.3 m/s from 0.25 m above: it will run the AMR over.
    let p = Prediction::observed(
        &PredictionParams::default(),
        [(Vector2::new(0.275, 0.025), Vector2::new(0.0, 0.3))],
        0.05,
    );
    let mut r = Recovery::new(RecoveryParams::default(), &w);
    let first = r.step(&view(0.0, &w, &p, &d, Some(0)));
    assert_eq!(r.state(), RecoveryState::BackOff);
    let Directive::Wheels(l, rr) = first else {
        panic!("recovery drives the back-off itself: {first:?}");
    };
    assert!(l != 0 || rr != 0);
    // Its refuge is out of the obstacle's band: at least two cells aside.
    let target = *r.backoff.back().expect("a way");
    // The way starts next to the AMR's cell, not on it.
    let first = *r.backoff.front().expect("a way");
    assert_eq!(first.chebyshev(Cell::new(5, 5)), 1, "{:?}", r.backoff);
    assert!((target.x - 5).abs() >= 2, "{target}");
    assert_eq!(r.counts.backoffs, 1);
    // Without back-off cells, it can only wait.
    let mut none = Recovery::new(
        RecoveryParams {
            backoff_cells: 0,
            ..RecoveryParams::default()
        },
        &w,
    );
    assert_eq!(none.step(&view(0.0, &w, &p, &d, Some(0))), Directive::Hold);
    assert_eq!(none.state(), RecoveryState::Wait);
}

#[test]
fn no_nearer_the_goal_for_max_wait_replans_even_while_driving() {
    let w = world();
    let d = DriveParams::default();
    let p = Prediction::empty(&PredictionParams::default());
    let mut r = Recovery::new(RecoveryParams::default(), &w);
    assert!(r.new_best(&view(0.0, &w, &p, &d, None)));
    assert_eq!(r.step(&view(1.0, &w, &p, &d, None)), Directive::Go);
    assert!(matches!(
        r.step(&view(5.5, &w, &p, &d, None)),
        Directive::Replan(_)
    ));
    // With the wait unbounded, never.
    let mut patient = Recovery::new(
        RecoveryParams {
            max_wait_s: 0.0,
            ..RecoveryParams::default()
        },
        &w,
    );
    assert!(patient.new_best(&view(0.0, &w, &p, &d, None)));
    assert_eq!(patient.step(&view(100.0, &w, &p, &d, None)), Directive::Go);
}

#[test]
fn a_threat_that_following_and_standing_both_meet_sends_the_amr_off_its_route_early() {
    let w = world();
    let d = DriveParams::default();
    // Head-on along the AMR's row, 0.6 m away at 0.3 m/s: the cone would not stop yet.
    let p = Prediction::observed(
        &PredictionParams::default(),
        [(Vector2::new(0.875, 0.275), Vector2::new(-0.3, 0.0))],
        0.05,
    );
    let ahead = Some(Conflict {
        t: 0.6,
        obstacle: 0,
    });
    let mut r = Recovery::new(RecoveryParams::default(), &w);
    let mut v = view(0.0, &w, &p, &d, None);
    v.route_conflict = ahead;
    assert!(matches!(r.step(&v), Directive::Wheels(..)));
    assert_eq!(r.state(), RecoveryState::BackOff);
    assert!(
        r.transitions[0]
            .reason
            .starts_with("the route ahead meets obstacle 1"),
        "{:?}",
        r.transitions
    );
    // The route ahead meeting it while standing stays safe: the controller's business.
    let still = Prediction::observed(
        &PredictionParams::default(),
        [(Vector2::new(0.575, 0.275), Vector2::zeros())],
        0.05,
    );
    let mut calm = Recovery::new(RecoveryParams::default(), &w);
    let mut v = view(0.0, &w, &still, &d, None);
    v.route_conflict = ahead;
    assert_eq!(calm.step(&v), Directive::Go);
    assert_eq!(calm.state(), RecoveryState::Follow);
}

#[test]
fn a_replan_routes_around_the_obstacles_beat_as_well_as_its_prediction() {
    let w = world();
    let d = DriveParams::default();
    // Standing still now at (11, 5), but seen earlier down the whole column x = 11.
    let p = Prediction::observed(
        &PredictionParams::default(),
        [(Vector2::new(0.575, 0.275), Vector2::zeros())],
        0.05,
    );
    let mut trails = Trails::new(1, 0.05, 10.0);
    for y in 0..11 {
        trails.observe(
            f64::from(y) * 0.1,
            [Vector2::new(0.575, 0.025 + 0.05 * f64::from(y))],
        );
    }
    let mut r = Recovery::new(RecoveryParams::default(), &w);
    let mut v = view(0.0, &w, &p, &d, Some(0));
    v.trails = &trails;
    r.step(&v);
    let mut v = view(5.0, &w, &p, &d, Some(0));
    v.trails = &trails;
    let Directive::Replan(avoid) = r.step(&v) else {
        panic!("a replan after max_wait_s");
    };
    assert!(
        avoid.contains(&Cell::new(11, 0)),
        "the beat's end: {avoid:?}"
    );
    // Without the beat, only what the prediction reaches.
    let mut r = Recovery::new(RecoveryParams::default(), &w);
    r.step(&view(0.0, &w, &p, &d, Some(0)));
    let Directive::Replan(avoid) = r.step(&view(5.0, &w, &p, &d, Some(0))) else {
        panic!("a replan after max_wait_s");
    };
    assert!(!avoid.contains(&Cell::new(11, 0)), "{avoid:?}");
}

#[test]
fn a_refused_gap_holds_the_amr_where_standing_is_safe_until_the_route_clears() {
    let w = world();
    let d = DriveParams::default();
    // An obstacle crossing far ahead: standing here is safe.
    let p = Prediction::observed(
        &PredictionParams::default(),
        [(Vector2::new(0.775, 0.0), Vector2::new(0.0, 0.3))],
        0.05,
    );
    let mut r = Recovery::new(RecoveryParams::default(), &w);
    assert_eq!(r.gap_window(false), Some(2.0));
    assert_eq!(
        r.gap_window(true),
        None,
        "standing hit is the back-off's case"
    );
    let mut v = view(0.0, &w, &p, &d, None);
    assert_eq!(v.standing, None);
    v.gap_refused = Some(Conflict {
        t: 0.8,
        obstacle: 0,
    });
    assert_eq!(r.step(&v), Directive::Hold);
    assert_eq!(r.state(), RecoveryState::Wait);
    let last = r.transitions.last().expect("a transition");
    assert!(
        last.reason.contains("route ahead meets obstacle 1"),
        "{last}"
    );
    // Still refused: it keeps waiting, though neither the controller nor the planner holds.
    v.t = 0.5;
    assert_eq!(r.step(&v), Directive::Hold);
    assert_eq!(r.state(), RecoveryState::Wait);
    // The route clears: on.
    v.t = 1.0;
    v.gap_refused = None;
    assert_eq!(r.step(&v), Directive::Go);
    assert_eq!(r.state(), RecoveryState::Follow);
    // Off: never read.
    let off = Recovery::new(
        RecoveryParams {
            clear_ahead_s: 0.0,
            ..RecoveryParams::default()
        },
        &w,
    );
    assert_eq!(off.gap_window(false), None);
}
