//! DOQL's tests: the modes on small grids, and determinism.

use super::*;
use crate::grid::Grid;
use crate::plan::astar::AStarPlanner;
use crate::plan::dynamic::{DynamicObstacle, DynamicOutcome, rollout};
use rand::SeedableRng;

fn open(w: usize, h: usize, start: (i32, i32), goal: (i32, i32)) -> GridWorld {
    GridWorld::new(
        Grid::new(w, h),
        Cell::new(start.0, start.1),
        Cell::new(goal.0, goal.1),
    )
}

fn run(
    p: &mut dyn Planner,
    w: &GridWorld,
    obs: &[DynamicObstacle],
    seed: u64,
) -> (DynamicOutcome, Vec<TraceStep>) {
    let mut tr = Vec::new();
    let out = rollout(p, w, obs, &mut Rng::seed_from_u64(seed), Some(&mut tr));
    (out, tr)
}

#[test]
fn collision_cone_holds_headings_toward_the_obstacle() {
    let o = Seen {
        cell: Cell::new(3, 0),
        velocity: (0.0, 0.0),
    };
    let at = Cell::new(0, 0);
    assert!(in_collision_cone(at, 0.0, &o, 1.0));
    assert!(in_collision_cone(at, 0.3, &o, 1.0), "mu = asin(1/3) = 0.34");
    assert!(!in_collision_cone(at, 0.4, &o, 1.0));
    assert!(!in_collision_cone(at, PI, &o, 1.0));
    // An obstacle crossing ahead: heading straight at where it is now is safe once
    // its own motion carries it out of the way...
    let crossing = Seen {
        cell: Cell::new(3, 0),
        velocity: (0.0, 1.0),
    };
    assert!(!in_collision_cone(at, 0.0, &crossing, 1.0));
    // ...and leading it by 60 degrees, toward where it goes, is not: the relative
    // velocity (0.5, -0.13) is 15 degrees off the line of sight, inside mu = 19.5.
    assert!(in_collision_cone(at, PI / 3.0, &crossing, 1.0));
    assert_eq!(snap(0.1), Move::E);
    assert_eq!(snap(-PI / 2.0 + 0.2), Move::N);
    assert_eq!(snap(3.0 * PI / 4.0), Move::SW);
}

#[test]
fn head_on_obstacle_is_avoided_by_distortion() {
    let w = open(14, 5, (0, 2), (13, 2));
    let obs = [DynamicObstacle::new(
        vec![Cell::new(13, 2), Cell::new(0, 2)],
        1.0,
    )];
    let (out, tr) = run(&mut Doql::new(DoqlParams::default()), &w, &obs, 2);
    assert!(out.success, "{:?}", out.failure);
    assert_eq!(out.collisions, 0);
    let d = tr
        .iter()
        .find(|s| s.mode == Mode::Distortion)
        .expect("distortion mode");
    assert!(!d.distorted.is_empty());
    assert!(d.obstacles[0].chebyshev(d.cell) <= 3);
    assert!(out.path.iter().any(|c| c.y != 2), "steps aside");
    // The same obstacle hits a robot that only follows its plan.
    let (follow, _) = run(&mut AStarPlanner, &w, &obs, 2);
    assert_eq!(follow.collisions, 1);
}

#[test]
fn distortion_is_an_overlay_never_written_into_the_table() {
    let w = open(14, 5, (0, 2), (13, 2));
    let obs = [DynamicObstacle::new(
        vec![Cell::new(13, 2), Cell::new(0, 2)],
        1.0,
    )];
    let mut d = Doql::new(DoqlParams::default());
    let plan = d.learn(
        &w,
        &mut Rng::seed_from_u64(2),
        &mut crate::plan::keep_learning,
    );
    let before = d.table.clone();
    let out = crate::plan::dynamic::execute(
        &mut d,
        &w,
        &plan,
        &obs,
        &[0.0],
        &mut Rng::seed_from_u64(3),
        None,
    );
    assert!(out.success);
    assert_eq!(d.table, before);
}

#[test]
fn distortion_trap_switches_to_optimization() {
    // An obstacle that stands in the middle of a 3-wide corridor: every way past it is
    // distorted, so the overlay backs the robot off, the table pulls it in again, and
    // the revisit calls the optimizer, which heads out of the obstacle's cone.
    let rows = [
        "################",
        "................",
        "................",
        "................",
        "################",
    ];
    let w = GridWorld::new(Grid::from_ascii(&rows), Cell::new(1, 2), Cell::new(14, 2));
    let obs = [DynamicObstacle::new(vec![Cell::new(8, 2)], 0.0)];
    let (out, tr) = run(&mut Doql::new(DoqlParams::default()), &w, &obs, 4);
    assert!(out.success, "{:?}", out.failure);
    assert_eq!(out.collisions, 0);
    let o = tr
        .iter()
        .find(|s| s.mode == Mode::Optimization)
        .expect("optimization mode");
    let note = o.optimisation.as_ref().expect("optimisation note");
    assert_eq!(note.cones, 0, "the chosen heading leaves every cone");
    assert_ne!(note.chosen, o.cell);
    assert!(tr.iter().any(|s| s.mode == Mode::Distortion));
    // A plan follower just waits in front of it until the budget runs out.
    let (follow, _) = run(&mut AStarPlanner, &w, &obs, 4);
    assert!(!follow.success && follow.collisions == 0);
}

/// The trap above with a swarm of 10,000 particles for 100,000 iterations (minutes a
/// decision): cancelled mid-swarm, the walk ends within half a second.
#[test]
fn a_cancelled_swarm_ends_the_walk_at_once() {
    let rows = [
        "################",
        "................",
        "................",
        "................",
        "################",
    ];
    let w = GridWorld::new(Grid::from_ascii(&rows), Cell::new(1, 2), Cell::new(14, 2));
    let obs = [DynamicObstacle::new(vec![Cell::new(8, 2)], 0.0)];
    let mut p = DoqlParams::default();
    p.pso.particles = 10_000;
    p.pso.iterations = 100_000;
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let _run = crate::cancel::scope(std::sync::Arc::clone(&flag));
    let setter = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(300));
        flag.store(true, std::sync::atomic::Ordering::SeqCst);
        std::time::Instant::now()
    });
    let (out, tr) = run(&mut Doql::new(p), &w, &obs, 4);
    let ended = std::time::Instant::now();
    let cancelled = setter.join().unwrap();
    assert!(
        tr.iter().any(|s| s.mode == Mode::Optimization),
        "it optimized"
    );
    assert!(
        out.failure
            .as_deref()
            .is_some_and(|f| f.ends_with("cancelled")),
        "{:?}",
        out.failure
    );
    let took = ended.duration_since(cancelled);
    assert!(took < std::time::Duration::from_millis(500), "{took:?}");
}

#[test]
fn ql_walks_into_an_obstacle_that_crosses_its_path() {
    let w = open(10, 21, (0, 10), (9, 10));
    let mut ql = Ql::new(QlParams::default());
    let plan = ql.learn(
        &w,
        &mut Rng::seed_from_u64(1),
        &mut crate::plan::keep_learning,
    );
    assert!(plan.success);
    // Time the patrol down column 5 to enter the robot's cell as the robot does.
    let (k, c) = plan
        .path
        .iter()
        .enumerate()
        .find(|(_, c)| c.x == 5)
        .map(|(k, c)| (k as i32, *c))
        .unwrap();
    let top = Cell::new(5, c.y - k);
    assert!(top.y >= 0);
    let obs = [DynamicObstacle::new(vec![top, Cell::new(5, 20)], 1.0)];
    let out = crate::plan::dynamic::execute(
        &mut ql,
        &w,
        &plan,
        &obs,
        &[0.0],
        &mut Rng::seed_from_u64(1),
        None,
    );
    assert_eq!(out.collisions, 1, "{:?}", out.failure);
    assert_eq!(out.path.last(), Some(&c));
    // DOQL, learning the same table, sees it coming.
    let (d, _) = run(&mut Doql::new(DoqlParams::default()), &w, &obs, 1);
    assert!(d.success && d.collisions == 0, "{:?}", d.failure);
}

/// Two patrols crossing an open room at seeded phases.
fn crossing_room() -> (GridWorld, Vec<DynamicObstacle>) {
    let w = open(20, 12, (1, 6), (18, 6));
    let mut obs = vec![
        DynamicObstacle::new(vec![Cell::new(7, 0), Cell::new(7, 11)], 1.0),
        DynamicObstacle::new(vec![Cell::new(13, 11), Cell::new(13, 0)], 1.0),
    ];
    for o in &mut obs {
        o.random_phase = true;
    }
    (w, obs)
}

#[test]
fn dynamic_runs_are_deterministic() {
    let (w, obs) = crossing_room();
    let once = |seed: u64, doql: bool| {
        let mut p: Box<dyn Planner> = if doql {
            Box::new(Doql::new(DoqlParams::default()))
        } else {
            Box::new(Ql::new(QlParams::default()))
        };
        run(p.as_mut(), &w, &obs, seed)
    };
    for doql in [true, false] {
        let a = once(11, doql);
        assert_eq!(a, once(11, doql));
        assert!(a.0.path.len() > 15);
    }
    // Another seed moves the patrols' start phases.
    assert_ne!(once(11, true).1[0].obstacles, once(12, true).1[0].obstacles);
}

/// DOQL's situation at `at`, decision 1, on the grid's units (a cell of 1, a step of 1).
fn situation<'a>(
    world: &'a GridWorld,
    plan: &'a Plan,
    at: Cell,
    prediction: &'a crate::predict::Prediction,
) -> Situation<'a> {
    Situation {
        world,
        plan,
        t: 1,
        at,
        prediction,
        cell: 1.0,
        step: 1.0,
        reach: 0.0,
        avoid: &[],
    }
}

/// DOQL's decision at (3, 2) of an open 10x5 grid with one obstacle at (6, 2) coming
/// west one cell a step (the grid's units), from DOQL `d` after learning.
fn decide_facing_a_patrol(d: &mut Doql, w: &GridWorld, plan: &Plan) -> (Step, TraceStep) {
    let prediction = crate::plan::dynamic::grid_prediction(&[crate::plan::dynamic::SeenObstacle {
        cell: Cell::new(6, 2),
        velocity: (-1.0, 0.0),
    }]);
    let at = Cell::new(3, 2);
    let sit = situation(w, plan, at, &prediction);
    let mut note = TraceStep::new(1, at, Mode::Normal);
    let step = d.react(&sit, &mut Rng::seed_from_u64(6), Some(&mut note));
    (step, note)
}

fn learned(params: DoqlParams) -> (Doql, GridWorld, Plan) {
    let w = open(10, 5, (0, 2), (9, 2));
    let mut d = Doql::new(params);
    let plan = d.learn(
        &w,
        &mut Rng::seed_from_u64(5),
        &mut crate::plan::keep_learning,
    );
    assert!(plan.success);
    (d, w, plan)
}

#[test]
fn the_distortion_changes_the_tables_choice_and_kappa_0_does_not() {
    let (mut d, w, plan) = learned(DoqlParams::default());
    let (step, note) = decide_facing_a_patrol(&mut d, &w, &plan);
    let table_step = note.table_step.expect("DOQL says what its table would do");
    assert_eq!(
        Some(table_step),
        d.route_from(&w, &plan, Cell::new(3, 2), &[]).map(|r| r[1])
    );
    assert_ne!(note.mode, Mode::Normal);
    assert!(!note.distorted.is_empty());
    assert_ne!(
        step,
        Step::To(table_step),
        "the distortion changed the table's choice"
    );
    // Distortion off: the same table, the same situation, the table's own step.
    let (mut flat, w, plan) = learned(DoqlParams {
        kappa: 0.0,
        ..DoqlParams::default()
    });
    let (step, note) = decide_facing_a_patrol(&mut flat, &w, &plan);
    assert_eq!(step, Step::To(note.table_step.unwrap()));
}

#[test]
fn the_learned_table_drives_the_online_choice() {
    // With nothing in range DOQL is QL on its table: change the table at (3, 2) and the
    // decision follows it (no distance field stands in for the table).
    let (mut d, w, plan) = learned(DoqlParams::default());
    let prediction =
        crate::predict::Prediction::empty(&crate::predict::PredictionParams::default());
    let at = Cell::new(3, 2);
    let decide = |d: &mut Doql| {
        let sit = situation(&w, &plan, at, &prediction);
        d.react(&sit, &mut Rng::seed_from_u64(6), None)
    };
    let s = w.grid.index(at);
    for (prefer, cell) in [(Move::NE, Cell::new(4, 1)), (Move::SE, Cell::new(4, 3))] {
        let t = std::sync::Arc::make_mut(d.table.as_mut().unwrap());
        let top = t.max(s).max(0.01);
        t.set(s, prefer.index(), 2.0 * top);
        assert_eq!(decide(&mut d), Step::To(cell), "preferring {prefer:?}");
    }
}

#[test]
fn an_escape_ends_when_no_obstacle_is_in_range() {
    // Seed sec. 3.4: with nothing detected DOQL is in normal mode, whatever trap it was
    // escaping before (an escape left standing would hold the AMR where nothing is near).
    let (mut d, w, plan) = learned(DoqlParams::default());
    d.escaping = Some(0.0);
    d.optimizing = 7;
    let prediction =
        crate::predict::Prediction::empty(&crate::predict::PredictionParams::default());
    let at = Cell::new(3, 2);
    let sit = situation(&w, &plan, at, &prediction);
    let mut note = TraceStep::new(1, at, Mode::Normal);
    let step = d.react(&sit, &mut Rng::seed_from_u64(6), Some(&mut note));
    assert_eq!(note.mode, Mode::Normal);
    assert_eq!(step, Step::To(note.table_step.expect("the table's step")));
    assert_eq!((d.escaping, d.optimizing), (None, 0));
}
