//! The execution loop on small worlds: a static run, patrols crossing, a plan that never
//! was, a cancelled run, the planner's waits and online modes, determinism, the trace.

use super::*;
use crate::Rng;
use crate::control::ControlMode;
use crate::control::registry::{ControllerConfig, Registry as Controllers};
use crate::grid::{Cell, Grid};
use crate::plan::astar::AStarPlanner;
use crate::plan::doql::{Doql, DoqlParams};
use crate::plan::{Episode, GridWorld, Mode, Plan, Planner, Situation, Step, TraceStep};
use crate::robot::kinematics::DriveParams;
use crate::robot::sim::SimParams;
use crate::robot::{
    Backend, BackendError, Collision, Contact, LinkStatus, MotorCommand, Observation, Pose,
};
use rand::SeedableRng;
use std::ops::ControlFlow;
use std::sync::Arc;

/// The controller of `[execution.controller]` with these keys (`cone` unless `kind` says).
fn controller(toml: &str) -> Arc<dyn ControllerConfig> {
    let table: toml::Table = toml::from_str(toml).expect("toml");
    let kind = table
        .get("kind")
        .and_then(|k| k.as_str())
        .unwrap_or("cone")
        .to_string();
    let mut params = table.clone();
    params.remove("kind");
    Controllers::builtin()
        .get(&kind)
        .expect("a kind")
        .configure(params)
        .expect("its keys")
}

/// One execution's setup over `world` with `plan`.
fn job<'a>(
    world: ExecWorld<'a>,
    grid_world: &'a GridWorld,
    plan: &'a Plan,
    params: &'a ExecutionParams,
    drive: &'a DriveParams,
    controller: &'a dyn ControllerConfig,
    cache: &'a ExecCache,
) -> Execution<'a> {
    Execution {
        world,
        grid_world,
        plan,
        params,
        drive,
        controller,
        cache,
    }
}

/// A 37x29 map (the seed's size) with three walls, 0.05 m cells (1.85 x 1.45 m).
fn walls() -> Grid {
    let mut g = Grid::new(37, 29);
    for y in 0..20 {
        g.set_blocked(Cell::new(10, y), true);
    }
    for y in 9..29 {
        g.set_blocked(Cell::new(20, y), true);
    }
    for x in 26..37 {
        g.set_blocked(Cell::new(x, 14), true);
    }
    g
}

fn learned(world: &GridWorld, planner: &mut dyn Planner, seed: u64) -> Plan {
    planner.learn(
        world,
        &mut Rng::seed_from_u64(seed),
        &mut crate::plan::keep_learning,
    )
}

/// Drive `planner`'s plan of `world` among `patrols` on a simulator with `sim`'s noise
/// and the `cone` controller of `keys`.
#[allow(clippy::too_many_arguments)]
fn drive_with(
    world: &GridWorld,
    planner: &mut dyn Planner,
    patrols: &[PatrolLine],
    phases: &[Option<f64>],
    params: &ExecutionParams,
    sim: &SimParams,
    keys: &str,
    seed: u64,
) -> (ExecutionOutcome, Vec<TickRecord>) {
    let plan = learned(world, planner, seed);
    let w = ExecWorld {
        grid: &world.grid,
        cell_size_m: 0.05,
        patrols,
    };
    let c = controller(keys);
    let cache = ExecCache::default();
    let d = job(w, world, &plan, params, &sim.drive, c.as_ref(), &cache);
    let mut sim = sim_backend(&d.start_route(), &w, params, sim, seed, phases);
    let mut ticks = Vec::new();
    let mut on_tick = |t: &TickRecord| ticks.push(t.clone());
    let out = execute(
        &d,
        planner,
        &mut Rng::seed_from_u64(seed ^ 7),
        &mut sim,
        &|| false,
        Some(&mut on_tick),
    );
    (out, ticks)
}

/// [`drive_with`] without noise, with the default controller.
fn drive(
    world: &GridWorld,
    planner: &mut dyn Planner,
    patrols: &[PatrolLine],
    phases: &[Option<f64>],
    params: &ExecutionParams,
    seed: u64,
) -> (ExecutionOutcome, Vec<TickRecord>) {
    drive_with(
        world,
        planner,
        patrols,
        phases,
        params,
        &SimParams::default(),
        "",
        seed,
    )
}

#[test]
fn a_static_route_is_driven_to_the_target() {
    let world = GridWorld::new(walls(), Cell::new(3, 3), Cell::new(33, 24));
    let params = ExecutionParams::default();
    let (out, ticks) = drive(&world, &mut AStarPlanner, &[], &[], &params, 1);
    assert!(out.success, "{:?}", out.failure);
    assert!(out.collisions.is_empty() && out.min_clearance_m.is_none());
    // The A* route is 30 + 19 sqrt 2 = 56.9 cells = 2.84 m; the robot rounds corners.
    let distance = out.distance_m.expect("it drove");
    assert!((2.7..3.1).contains(&distance), "{distance}");
    assert!((out.distance_px.unwrap() - distance * 200.0).abs() < 1e-9);
    // The follower drives the route's straight lines (the smoother), within a cell of it.
    assert!(
        out.max_deviation_m.unwrap() < 0.06,
        "{:?}",
        out.max_deviation_m
    );
    assert_eq!(out.ticks as usize, ticks.len() + 1);
    // Every decision of A* on its own route is the route's next cell.
    assert_eq!(out.decisions.total(), out.decisions.normal);
    assert!(out.decisions.normal > 20);
}

/// The two patrols of a crossing: down x = 14 and x = 24 of an open 37x29 room, across
/// the AMR's row 14, as fast as the robot.
fn crossing() -> (GridWorld, [PatrolLine; 2]) {
    let world = GridWorld::new(Grid::new(37, 29), Cell::new(2, 14), Cell::new(34, 14));
    let speed = ExecutionParams::default().patrol_speed_mps(&DriveParams::default(), Some(1.0));
    let lines = [14, 24].map(|x| PatrolLine {
        cells: vec![Cell::new(x, 2), Cell::new(x, 26)],
        speed_mps: speed,
        drive: DriveParams::default(),
    });
    (world, lines)
}

#[test]
fn patrols_crossing_the_route_hit_a_blind_robot_and_not_an_avoiding_one() {
    let (world, lines) = crossing();
    // Blind: neither the controller's avoidance nor recovery's back-off and gap acceptance
    // (which also keep a robot out of a patrol's way).
    let mut params = ExecutionParams::default();
    params.recovery.backoff_cells = 0;
    params.recovery.clear_ahead_s = 0.0;
    let sim = SimParams::default();
    let blind = |p: &[Option<f64>]| {
        drive_with(
            &world,
            &mut AStarPlanner,
            &lines,
            p,
            &params,
            &sim,
            "range_m = 0",
            1,
        )
    };
    let phases: Vec<[Option<f64>; 2]> = (0..12)
        .flat_map(|a| (0..12).map(move |b| [Some(f64::from(a) / 12.0), Some(f64::from(b) / 12.0)]))
        .collect();
    let hit = phases
        .iter()
        .find(|p| !blind(&p[..]).0.success)
        .expect("some start phases make the blind robot collide");
    let (out, _) = blind(&hit[..]);
    assert!(matches!(
        out.failure,
        Some(FailureReason::Collision(Collision {
            with: Contact::Robot(_),
            ..
        }))
    ));
    let (out, ticks) = drive(
        &world,
        &mut AStarPlanner,
        &lines,
        &hit[..],
        &ExecutionParams::default(),
        1,
    );
    assert!(out.success, "{:?}", out.failure);
    assert!(out.min_clearance_m.unwrap() > 0.0);
    assert!(out.avoid_ticks > 0);
    assert_eq!(
        ticks.iter().filter(|t| t.mode.is_avoiding()).count() as u64,
        out.avoid_ticks
    );
}

#[test]
fn doql_decides_online_while_driving_and_its_modes_show() {
    let (world, lines) = crossing();
    let params = ExecutionParams::default();
    let mut distorted = 0;
    for k in 0..6u32 {
        let phases = [Some(f64::from(k) / 6.0), Some(0.5 - f64::from(k) / 12.0)];
        let mut doql = Doql::new(DoqlParams::default());
        let (out, ticks) = drive(&world, &mut doql, &lines, &phases, &params, u64::from(k));
        assert!(out.success, "phases {phases:?}: {:?}", out.failure);
        assert_eq!(
            out.decisions.distortion > 0,
            ticks.iter().any(|t| t.plan_mode == Mode::Distortion)
        );
        distorted += out.decisions.distortion;
    }
    assert!(distorted > 0, "DOQL never met a patrol in distortion mode");
}

#[test]
fn a_run_without_a_plan_fails_without_driving() {
    let world = GridWorld::new(walls(), Cell::new(3, 3), Cell::new(33, 24));
    let plan = Plan {
        path: vec![world.start],
        success: false,
        episodes: 7,
        failure: Some("the greedy policy loops".into()),
    };
    let params = ExecutionParams::default();
    let (drive_train, c) = (DriveParams::default(), controller(""));
    let w = ExecWorld {
        grid: &world.grid,
        cell_size_m: 0.05,
        patrols: &[],
    };
    let cache = ExecCache::default();
    let d = job(w, &world, &plan, &params, &drive_train, c.as_ref(), &cache);
    let mut b = Counting::default();
    let out = execute(
        &d,
        &mut AStarPlanner,
        &mut Rng::seed_from_u64(1),
        &mut b,
        &|| false,
        None,
    );
    assert_eq!(
        out.failure.as_ref().map(ToString::to_string).as_deref(),
        Some("no plan: the greedy policy loops")
    );
    assert_eq!((out.ticks, b.observed), (0, 0));
}

/// A backend that stands still and counts what it was asked.
#[derive(Default)]
struct Counting {
    observed: u32,
    stops: u32,
}

impl Backend for Counting {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        self.observed += 1;
        Ok(Observation {
            time_s: f64::from(self.observed) * 0.05,
            poses: vec![Pose {
                x_m: 0.175,
                y_m: 0.175,
                heading_rad: 0.0,
            }],
        })
    }
    fn command(&mut self, _: &[MotorCommand]) -> Result<(), BackendError> {
        Ok(())
    }
    fn advance(&mut self, _: f64) -> Result<(), BackendError> {
        Ok(())
    }
    fn stop_all(&mut self) {
        self.stops += 1;
    }
    fn status(&self) -> LinkStatus {
        LinkStatus::default()
    }
}

#[test]
fn a_cancelled_run_stops_the_robots() {
    let world = GridWorld::new(walls(), Cell::new(3, 3), Cell::new(33, 24));
    let plan = learned(&world, &mut AStarPlanner, 1);
    let params = ExecutionParams::default();
    let (drive_train, c) = (DriveParams::default(), controller(""));
    let w = ExecWorld {
        grid: &world.grid,
        cell_size_m: 0.05,
        patrols: &[],
    };
    let cache = ExecCache::default();
    let d = job(w, &world, &plan, &params, &drive_train, c.as_ref(), &cache);
    let mut b = Counting::default();
    let calls = std::cell::Cell::new(0);
    let out = execute(
        &d,
        &mut AStarPlanner,
        &mut Rng::seed_from_u64(1),
        &mut b,
        &|| {
            calls.set(calls.get() + 1);
            calls.get() > 5
        },
        None,
    );
    assert_eq!(out.failure, Some(FailureReason::Cancelled));
    assert_eq!(b.observed, 5);
    assert!(b.stops >= 1, "the robots were not stopped");
}

/// A planner that waits in its cell for ever (after A*'s plan).
struct Waiter;

impl Planner for Waiter {
    fn learn(
        &mut self,
        world: &GridWorld,
        rng: &mut Rng,
        on: &mut dyn FnMut(Episode) -> ControlFlow<()>,
    ) -> Plan {
        AStarPlanner.learn(world, rng, on)
    }
    fn react(&mut self, _: &Situation<'_>, _: &mut Rng, note: Option<&mut TraceStep>) -> Step {
        if let Some(n) = note {
            n.mode = Mode::Wait;
        }
        Step::Wait
    }
}

#[test]
fn the_planners_wait_holds_the_robot() {
    let world = GridWorld::new(walls(), Cell::new(3, 3), Cell::new(33, 24));
    let params = ExecutionParams {
        time_limit_s: 2.0,
        ..ExecutionParams::default()
    };
    let (out, ticks) = drive(&world, &mut Waiter, &[], &[], &params, 1);
    assert_eq!(out.failure, Some(FailureReason::TimeLimit));
    assert!(out.distance_m.unwrap() < 1e-6, "{:?}", out.distance_m);
    assert!(ticks.iter().all(|t| t.mode == ControlMode::Hold));
    assert!(
        ticks
            .iter()
            .all(|t| (t.commands[0].left, t.commands[0].right) == (0, 0))
    );
    assert_eq!(out.decisions.wait, out.decisions.total());
}

#[test]
fn patrols_drive_at_their_speed_and_start_at_their_phase() {
    let (world, mut lines) = crossing();
    lines[1].speed_mps = 0.15;
    let params = ExecutionParams::default();
    let (_, ticks) = drive(
        &world,
        &mut AStarPlanner,
        &lines,
        &[None, Some(0.25)],
        &params,
        1,
    );
    let speed = |i: usize| {
        let (a, b) = (&ticks[10].poses[i], &ticks[30].poses[i]);
        (b.x_m - a.x_m).hypot(b.y_m - a.y_m) / (ticks[30].time_s - ticks[10].time_s)
    };
    // Patrol 1 at the AMR's cruise speed (speed 1), patrol 2 at 0.15 m/s.
    assert!(
        (speed(1) - params.amr_speed_mps(&DriveParams::default())).abs() < 0.03,
        "{}",
        speed(1)
    );
    assert!((speed(2) - 0.15).abs() < 0.02, "{}", speed(2));
    // No phase: the first cell of the line; phase 0.25: half way out.
    let first = Cell::new(14, 2).centre_m(0.05);
    assert!((ticks[0].poses[1].y_m - first.1).abs() < 0.05);
    assert!(
        (ticks[0].poses[2].y_m - 0.725).abs() < 0.05,
        "{:?}",
        ticks[0].poses[2]
    );
}

#[test]
fn the_same_seed_gives_the_same_execution() {
    let (world, lines) = crossing();
    let params = ExecutionParams::default();
    let sim = SimParams {
        wheel_noise_rel: 0.02,
        pose_noise_m: 0.0005,
        ..SimParams::default()
    };
    let run = |seed| {
        let mut doql = Doql::new(DoqlParams::default());
        let (mut o, t) = drive_with(
            &world,
            &mut doql,
            &lines,
            &[Some(0.3), Some(0.7)],
            &params,
            &sim,
            "",
            seed,
        );
        o.wall_time_s = None;
        o.decision_wall_time_s = None;
        (o, t)
    };
    let (a, ta) = run(5);
    let (b, tb) = run(5);
    assert_eq!(a, b);
    assert_eq!(ta, tb);
    assert_ne!(a.distance_m, run(6).0.distance_m);
}

#[test]
fn the_trace_has_one_row_per_tick_with_every_robot() {
    let (world, lines) = crossing();
    let (_, ticks) = drive(
        &world,
        &mut AStarPlanner,
        &lines,
        &[],
        &ExecutionParams::default(),
        1,
    );
    let mut w = TraceWriter::new(Vec::new());
    for t in &ticks[..2] {
        w.write("A*", 1, t).unwrap();
    }
    let text = String::from_utf8(w.finish().unwrap()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(lines[0].starts_with(
        "planner,run,tick,time_s,mode,plan_mode,recovery,recovery_event,cell_x,cell_y,next_x,next_y,deviation_m,r0_x_m"
    ));
    assert_eq!(lines[0].split(',').count(), 13 + 3 * 6);
    let f: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(f.len(), 13 + 3 * 6, "{}", lines[1]);
    assert_eq!(&f[..4], ["A*", "1", "0", "0.0000"]);
    assert_eq!(
        &f[5..13],
        ["normal", "follow", "", "2", "14", "3", "14", "0.00000"]
    );
    assert_eq!(&f[13..15], ["0.12500", "0.72500"]);
    // Patrol 1 starts at the first cell of its line, facing down it, at cruise.
    assert_eq!(&f[19..21], ["0.72500", "0.12500"]);
}

#[test]
fn params_from_toml_by_role() {
    let p: ExecutionParams = toml::from_str("").unwrap();
    assert_eq!(p, ExecutionParams::default());
    let p: ExecutionParams = toml::from_str(
        "[follow]\nmotor_initial = 120\n[controller]\nkind = \"dwa\"\nrollout_s = 0.5\n\
         [prediction]\nkind = \"lines\"\n[recovery]\nmax_wait_s = 2\n",
    )
    .unwrap();
    assert_eq!(p.follow.motor_initial, 120.0);
    assert_eq!(p.controller.kind, "dwa");
    assert_eq!(p.controller.params["rollout_s"].as_float(), Some(0.5));
    assert_eq!(p.prediction.kind, crate::predict::PredictionKind::Lines);
    assert_eq!(p.recovery.max_wait_s, 2.0);
    assert!(toml::from_str::<ExecutionParams>("speed = 1").is_err());
    assert!(toml::from_str::<ExecutionParams>("[recovery]\npatience = 1").is_err());
    // One grid step is one cell at the AMR's cruise speed; a patrol without a speed of its
    // own drives at Table 4's motor initial: 0.625 of the AMR's at the defaults.
    let (d, drive) = (ExecutionParams::default(), DriveParams::default());
    assert!((d.grid_step_s(&drive, 0.05) * d.amr_speed_mps(&drive) - 0.05).abs() < 1e-12);
    assert!((d.patrol_speed_mps(&drive, Some(0.5)) - 0.5 * d.amr_speed_mps(&drive)).abs() < 1e-12);
    assert!((d.default_patrol_cells_per_step(&drive) - 0.625).abs() < 1e-12);
    assert_eq!(d.patrol_speed_mps(&drive, None), drive.wheel_speed_mps(70));
}

#[test]
fn cells_given_up_on_are_forgotten_once_they_wall_the_goal_off() {
    // Open 12 x 5, from (1, 2) to (10, 2). Recovery gave up on column 5 but row 4
    // (a way round stays), then on what is left of it: only the later cells are avoided.
    let world = GridWorld::new(Grid::new(12, 5), Cell::new(1, 2), Cell::new(10, 2));
    let mut planner = AStarPlanner;
    let plan = learned(&world, &mut planner, 1);
    let mut online = online::Online::new(0.1, 0.05, 0.05, &plan.path);
    let pose = Pose {
        x_m: 0.075,
        y_m: 0.125,
        heading_rad: 0.0,
    };
    let col = |ys: std::ops::Range<i32>| ys.map(|y| Cell::new(5, y)).collect::<Vec<_>>();
    let round = online
        .detour(&planner, &world, &plan, pose, &col(0..4))
        .expect("round by row 4");
    assert!(round.contains(&Cell::new(5, 4)), "{round:?}");
    // Row 4 given up on as well: no way round both, so round row 4 alone.
    let later = [Cell::new(5, 4)];
    let again = online
        .detour(&planner, &world, &plan, pose, &later)
        .expect("round row 4 alone");
    assert!(!again.contains(&Cell::new(5, 4)), "{again:?}");
    assert!(again.iter().any(|c| c.x == 5 && c.y < 4), "{again:?}");
    // And the whole column at once: no way round it, and nothing is kept avoided.
    assert!(
        online
            .detour(&planner, &world, &plan, pose, &col(0..5))
            .is_none()
    );
    let free = online
        .way_on_from_here(&planner, &world, &plan, pose)
        .expect("the plain way on");
    assert_eq!(free.last(), Some(&Cell::new(10, 2)));
}
