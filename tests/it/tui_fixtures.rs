//! Fixture models for the console's panel snapshots: runs with chosen numbers, plans along
//! hand-drawn routes, a recording with made-up ticks. No planner runs, so a change of a
//! planner never changes these screens (only the experiment files and the panels do).
//! How a record is built is in one place ([`record`]), for when its fields change.

use amrlab::tui::app::Options;
use amrlab::tui::overlay::RobotView;
use amrlab::tui::replay::ReplayView;
use amrlab::tui::run_view::RunView;
use amrlab::tui::scripted_options;
use amrlab_engine::exec::{ExecutionOutcome, FailureReason};
use amrlab_engine::experiment::record::PlanningRecord;
use amrlab_engine::experiment::results::RunRecord;
use amrlab_engine::experiment::runner::RunEvent;
use amrlab_engine::experiment::spec::{self, Experiment};
use amrlab_engine::experiment::store::replay::{
    DistortedChange, ModeChange, Replay, ReplayHeader, ReplayOutcome, ReplayRun, ReplayTick,
};
use amrlab_engine::grid::Cell;
use amrlab_engine::plan::{Episode, Plan};
use amrlab_engine::robot::Pose;
use std::path::Path;

pub fn experiment(file: &str, runs: u32) -> Experiment {
    let mut e = spec::load(Path::new(file)).expect("experiment loads");
    e.runs = runs;
    e
}

/// The cells of an 8-connected walk through `points`.
pub fn route(points: &[(i32, i32)]) -> Vec<Cell> {
    let mut out = vec![Cell::new(points[0].0, points[0].1)];
    for w in points.windows(2) {
        let (mut x, mut y) = w[0];
        while (x, y) != w[1] {
            x += (w[1].0 - x).signum();
            y += (w[1].1 - y).signum();
            out.push(Cell::new(x, y));
        }
    }
    out
}

/// What one fixture run planned and how it drove.
pub struct Made {
    pub path_cells: f64,
    pub cpu_s: f64,
    pub episodes: u32,
    /// (time taken s, distance m), or none for a run that did not drive.
    pub drove: Option<(f64, f64)>,
}

/// A run's record with the numbers of `m`.
pub fn record(planner: usize, run: u32, path: Vec<Cell>, m: &Made) -> RunRecord {
    let execution = m.drove.map(|(t, d)| {
        let mut e = ExecutionOutcome::not_run(FailureReason::TimeLimit);
        e.success = true;
        e.failure = None;
        e.time_taken_s = Some(t);
        e.distance_m = Some(d);
        e.distance_px = Some(d * 640.0);
        e.mean_deviation_m = Some(0.01);
        e.max_deviation_m = Some(0.03);
        e.ticks = (t / 0.05).round() as u64;
        e.wall_time_s = Some(t / 500.0);
        e
    });
    RunRecord {
        planner,
        seed: 1,
        run,
        learning_seed: 7,
        planning: PlanningRecord {
            success: true,
            path_length: Some(m.path_cells),
            planning_time_s: m.cpu_s,
            decision_time_s: None,
            episodes: m.episodes,
            turns: Some(9),
            collisions: 0,
            failure: None,
        },
        execution,
        learned: path.clone(),
        path,
        episode_steps: Vec::new(),
    }
}

/// A run view of `exp` filled by hand: each planner's plan along `routes[i]`, its runs
/// finished with `made[i][k]`, a learning curve, and the first planner's robot half way
/// along its route with the trail behind it.
pub fn run_view(
    exp: Experiment,
    routes: &[Vec<Cell>],
    made: &[Vec<Made>],
    opts: &Options,
) -> RunView {
    let mut v = RunView::detached(exp, opts);
    let exp = v.exp.clone();
    let m = &mut v.model;
    m.apply(
        &exp,
        RunEvent::Started {
            planners: exp.planners.iter().map(|p| p.name.clone()).collect(),
            runs: exp.runs,
        },
    );
    for (p, runs) in made.iter().enumerate() {
        for (k, made) in runs.iter().enumerate() {
            let run = k as u32 + 1;
            for n in 1..=made.episodes.min(60) {
                let steps = 400 / n + 40;
                let episode = Episode {
                    n,
                    steps,
                    reached: true,
                };
                m.apply(
                    &exp,
                    RunEvent::Episode {
                        planner: p,
                        run,
                        episode,
                    },
                );
            }
            let plan = Plan {
                path: routes[p].clone(),
                success: true,
                episodes: made.episodes,
                failure: None,
            };
            m.apply(
                &exp,
                RunEvent::PlanReady {
                    planner: p,
                    run,
                    plan,
                    trace: Vec::new(),
                },
            );
            let record = record(p, run, routes[p].clone(), made);
            m.apply(
                &exp,
                RunEvent::RunFinished {
                    record: Box::new(record),
                },
            );
        }
    }
    let half = &routes[0][..routes[0].len() / 2];
    m.planners[0].trail = half
        .iter()
        .map(|c| (f64::from(c.x) + 0.55, f64::from(c.y) + 0.45))
        .collect();
    if let Some(c) = half.last() {
        m.overlay.robots = vec![RobotView {
            x: f64::from(c.x) + 0.5,
            y: f64::from(c.y) + 0.5,
            heading_rad: -0.7,
        }];
    }
    v
}

/// paper-static's three planners (QL, DMMTQL, A*), two runs each, as a finished run.
pub fn paper_static() -> RunView {
    let mut v = paper_static_runs();
    let exp = v.exp.clone();
    v.model.apply(&exp, RunEvent::Finished);
    v
}

fn paper_static_runs() -> RunView {
    let exp = experiment("experiments/paper-static.toml", 2);
    let north = route(&[
        (2, 14),
        (6, 10),
        (11, 5),
        (25, 5),
        (26, 6),
        (26, 17),
        (27, 18),
        (30, 18),
        (34, 14),
    ]);
    let south = route(&[
        (2, 14),
        (9, 21),
        (13, 25),
        (22, 25),
        (26, 21),
        (26, 18),
        (30, 18),
        (34, 14),
    ]);
    let made = |path: [f64; 2], cpu: [f64; 2], episodes: u32, drove: [(f64, f64); 2]| {
        (0..2)
            .map(|k| Made {
                path_cells: path[k],
                cpu_s: cpu[k],
                episodes,
                drove: Some(drove[k]),
            })
            .collect::<Vec<_>>()
    };
    run_view(
        exp,
        &[north, south.clone(), south],
        &[
            made(
                [63.65, 50.52],
                [0.0401, 0.0423],
                869,
                [(6.30, 2.843), (5.10, 2.321)],
            ),
            made(
                [44.28, 44.28],
                [0.00071, 0.00069],
                40,
                [(4.65, 2.073), (4.70, 2.081)],
            ),
            made(
                [42.28, 42.28],
                [0.000018, 0.000017],
                0,
                [(4.70, 2.073), (4.70, 2.073)],
            ),
        ],
        &scripted_options(),
    )
}

/// A route for DOQL on paper-dynamic's map, around the patrols.
fn doql_route() -> Vec<Cell> {
    route(&[
        (2, 14),
        (6, 18),
        (12, 18),
        (16, 14),
        (20, 14),
        (23, 11),
        (27, 11),
        (30, 14),
        (34, 14),
    ])
}

/// paper-dynamic's QL and DOQL, one run each, mid-execution: patrols where they are,
/// cells DOQL distorted around the first one.
pub fn paper_dynamic() -> RunView {
    let exp = experiment("experiments/paper-dynamic.toml", 1);
    let ql = route(&[(2, 14), (34, 14)]);
    let doql = doql_route();
    let one = |path_cells, cpu_s, episodes, drove| {
        vec![Made {
            path_cells,
            cpu_s,
            episodes,
            drove: Some(drove),
        }]
    };
    let mut v = run_view(
        exp,
        &[ql, doql],
        &[
            one(32.0, 0.082, 665, (5.45, 1.925)),
            one(38.6, 0.091, 658, (5.50, 1.774)),
        ],
        &scripted_options(),
    );
    v.selected = 1;
    let m = &mut v.model;
    m.planners[1].trail = m.planners[0].trail.clone();
    m.executing = Some(1);
    m.overlay.obstacles = vec![
        RobotView {
            x: 14.5,
            y: 12.5,
            heading_rad: 1.57,
        },
        RobotView {
            x: 24.5,
            y: 19.5,
            heading_rad: -1.57,
        },
    ];
    m.overlay.distorted = route(&[(13, 11), (15, 11), (15, 13), (13, 13), (13, 12)]);
    m.overlay.mode = Some("distortion · avoid-slow t=2.35s".into());
    v
}

/// A made-up tick of a pose along a polyline of cells, `s` metres in.
fn along(cells: &[Cell], cell_m: f64, s: f64) -> Pose {
    let mut left = s;
    for w in cells.windows(2) {
        let (a, b) = (w[0].centre_m(cell_m), w[1].centre_m(cell_m));
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        if left <= len {
            let f = left / len;
            return Pose {
                x_m: a.0 + (b.0 - a.0) * f,
                y_m: a.1 + (b.1 - a.1) * f,
                heading_rad: (b.1 - a.1).atan2(b.0 - a.0),
            };
        }
        left -= len;
    }
    let (x_m, y_m) = cells.last().map_or((0.0, 0.0), |c| c.centre_m(cell_m));
    Pose {
        x_m,
        y_m,
        heading_rad: 0.0,
    }
}

/// A recorded run along `learned` at 0.4 m/s, the patrols going up and down their lines
/// at 0.3 m/s, with a few changes of mode and one distortion.
fn recorded(h: &ReplayHeader, planner: usize, run: u32, learned: Vec<Cell>) -> ReplayRun {
    let cm = h.cell_size_m;
    let length: f64 = learned.windows(2).map(|w| w[0].dist(w[1]) * cm).sum();
    let n = (length / 0.02).ceil() as usize + 1;
    let patrols: Vec<Vec<Cell>> = h
        .patrols
        .iter()
        .map(|p| p.iter().map(|&[x, y]| Cell::new(x, y)).collect())
        .collect();
    let ticks: Vec<ReplayTick> = (0..n)
        .map(|k| {
            let mut poses = vec![along(&learned, cm, k as f64 * 0.02)];
            for p in &patrols {
                let span: f64 = p.windows(2).map(|w| w[0].dist(w[1]) * cm).sum();
                let s = (k as f64 * 0.015) % (2.0 * span);
                let s = if s > span { 2.0 * span - s } else { s };
                poses.push(along(p, cm, s));
            }
            ReplayTick {
                time_s: k as f64 * 0.05,
                poses,
            }
        })
        .collect();
    let end = ticks.last().map_or(0.0, |t| t.time_s);
    let mode = |k: u64, c: &str, p: &str| ModeChange(k, c.into(), p.into());
    ReplayRun {
        seed: 1,
        planner,
        run,
        walked: learned.clone(),
        learned,
        outcome: ReplayOutcome {
            planning_success: true,
            path_length: Some(length / cm),
            episodes: 600 + 10 * planner as u32,
            execution_success: Some(true),
            failure: None,
            time_taken_s: Some(end),
            distance_m: Some(length),
        },
        modes: vec![
            mode(0, "follow", "normal"),
            mode(20, "avoid-slow", "distortion"),
            mode(30, "follow", "normal"),
        ],
        distorted: vec![
            DistortedChange(20, vec![[13, 12], [14, 12], [15, 12], [13, 13], [15, 13]]),
            DistortedChange(30, Vec::new()),
        ],
        ticks,
    }
}

/// A recording of paper-dynamic's world: QL and DOQL, runs 1 and 2 of seed 1.
pub fn recording() -> Replay {
    let exp = experiment("experiments/paper-dynamic.toml", 2);
    let header = ReplayHeader::of(&exp, "fixture");
    let ql = route(&[(2, 14), (34, 14)]);
    let doql = doql_route();
    let runs = vec![
        recorded(&header, 0, 1, ql.clone()),
        recorded(&header, 0, 2, ql),
        recorded(&header, 1, 1, doql.clone()),
        recorded(&header, 1, 2, doql),
    ];
    Replay { header, runs }
}

pub fn replay_view() -> ReplayView {
    let mut v = ReplayView::new(recording(), &scripted_options());
    v.dir = "results/paper-dynamic".into();
    v
}
