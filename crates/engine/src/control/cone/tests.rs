//! The cone controller on small scenes: it follows when nothing threatens, answers a
//! threat by Eq. 21 so that gamma leaves the cone, stops when nothing is safe, and stands
//! when told to unless standing is in a cone.

use super::*;
use crate::control::collision_cone::Cone;
use crate::control::follow::FollowParams;
use crate::control::route::Route;
use crate::grid::{Cell, Grid};
use crate::predict::{Prediction, PredictionParams};
use crate::robot::Pose;
use crate::robot::kinematics::DriveParams;

fn setup() -> ControllerSetup {
    ControllerSetup {
        follow: FollowParams::default(),
        drive: DriveParams::default(),
        amr_radius_m: 0.05,
        safety_margin_m: 0.03,
        period_s: 0.05,
    }
}

/// A route east along row 5 of `grid`.
fn east(grid: &Grid) -> Route {
    let mut r = FollowParams::default().route(grid, 0.05);
    let cells: Vec<Cell> = (2..(grid.width() as i32 - 2))
        .map(|x| Cell::new(x, 5))
        .collect();
    r.set(None, &cells, 0.05);
    r
}

fn obstacle(p: (f64, f64), v: (f64, f64)) -> Prediction {
    Prediction::observed(
        &PredictionParams::default(),
        [(Vector2::new(p.0, p.1), Vector2::new(v.0, v.1))],
        0.05,
    )
}

fn input<'a>(
    grid: &'a Grid,
    route: &'a Route,
    prediction: &'a Prediction,
    hold: bool,
) -> ControlInput<'a> {
    ControlInput {
        pose: Pose {
            x_m: 0.3,
            y_m: 0.275,
            heading_rad: 0.0,
        },
        velocity: Vector2::new(0.44, 0.0),
        route,
        prediction,
        grid,
        cell_size_m: 0.05,
        speed_mps: DriveParams::default().wheel_speed_mps(100),
        hold,
    }
}

#[test]
fn with_nothing_near_it_follows_its_line_at_table_3_speed() {
    let g = Grid::new(40, 11);
    let route = east(&g);
    let empty = Prediction::empty(&PredictionParams::default());
    let mut c = ConeController::new(ConeParams::default(), setup());
    let cmd = c.command(&input(&g, &route, &empty, false));
    assert_eq!(
        (cmd.mode, cmd.left, cmd.right),
        (ControlMode::Follow, 100, 100)
    );
    // Held with nothing near: it stands.
    let cmd = c.command(&input(&g, &route, &empty, true));
    assert_eq!((cmd.mode, cmd.left, cmd.right), (ControlMode::Hold, 0, 0));
}

#[test]
fn a_head_on_obstacle_is_answered_by_eq_21_out_of_its_cone() {
    let g = Grid::new(40, 11);
    let route = east(&g);
    // Head-on 0.5 m ahead, slightly to the right, coming west.
    let p = obstacle((0.8, 0.28), (-0.3, 0.0));
    let mut c = ConeController::new(ConeParams::default(), setup());
    let i = input(&g, &route, &p, false);
    let cmd = c.command(&i);
    assert_eq!(
        (cmd.mode, cmd.obstacle),
        (ControlMode::Avoid, Some(0)),
        "{cmd:?}"
    );
    // The answer it steers toward leaves the cone: the motion it chose is safe.
    let (_, side) = c.active.expect("an answered obstacle");
    let desired = Motion2 {
        speed: i.speed_mps,
        heading: 0.0,
    };
    let m = c.eq21(&i, 0, desired, side);
    let o = &p.obstacles()[0];
    let cone = Cone::new(
        Vector2::new(0.3, 0.275),
        m.velocity(),
        o.p,
        o.v,
        c.rho(o.radius),
    );
    assert!(!cone.threat() || cone.gamma_rad >= cone.mu_rad, "{cone:?}");
    assert!(cmd.left != cmd.right, "it turns: {cmd:?}");
    // The ablation: with its range 0 the cone judges nothing and the AMR drives on.
    let mut blind = ConeController::new(
        ConeParams {
            range_m: 0.0,
            ..ConeParams::default()
        },
        setup(),
    );
    assert_eq!(blind.command(&i).mode, ControlMode::Follow);
}

#[test]
fn a_crossing_obstacle_is_let_past_and_a_heavy_speed_weight_slows_for_it() {
    let g = Grid::new(40, 11);
    let route = east(&g);
    // Crossing ahead from the right (+y), toward the AMR's line.
    let p = obstacle((0.6, 0.5), (0.0, -0.3));
    let mut c = ConeController::new(ConeParams::default(), setup());
    let cmd = c.command(&input(&g, &route, &p, false));
    assert_eq!(cmd.mode, ControlMode::Avoid, "{cmd:?}");
    // Speed changes made cheap (turns dear): Eq. 21's answer is mostly a slow-down.
    let mut slow = ConeController::new(
        ConeParams {
            speed_weight: 20.0,
            ..ConeParams::default()
        },
        setup(),
    );
    let cmd = slow.command(&input(&g, &route, &p, false));
    assert_eq!(cmd.mode, ControlMode::Avoid, "{cmd:?}");
    assert!(cmd.left + cmd.right < 200, "slower than cruise: {cmd:?}");
}

#[test]
fn boxed_in_with_an_obstacle_coming_it_stops_and_says_for_whom() {
    // A corridor one cell wide: no turn keeps to the free cells.
    let mut g = Grid::new(40, 11);
    for x in 0..40 {
        g.set_blocked(Cell::new(x, 4), true);
        g.set_blocked(Cell::new(x, 6), true);
    }
    let route = east(&g);
    let p = obstacle((0.6, 0.275), (-0.3, 0.0));
    let mut c = ConeController::new(ConeParams::default(), setup());
    let cmd = c.command(&input(&g, &route, &p, false));
    assert_eq!(
        (cmd.mode, cmd.blocked(), cmd.left, cmd.right),
        (ControlMode::Stop, Some(0), 0, 0)
    );
    // Held, it is still the safety layer: standing in the obstacle's way is no answer.
    assert_eq!(
        c.command(&input(&g, &route, &p, true)).mode,
        ControlMode::Stop
    );
}
