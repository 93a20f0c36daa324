use super::*;
use crate::grid::{Grid, Move, read_map, read_scen};
use crate::plan::astar::AStar;
use crate::plan::ql::{Ql, QlParams};
use rand::SeedableRng;
use std::time::Instant;

fn data(name: &str) -> std::path::PathBuf {
    crate::repo_file("tests/data").join(name)
}

fn optimum(w: &GridWorld) -> f64 {
    AStar::new(w.grid.len())
        .distance(&w.transitions, &w.grid, w.start, w.goal)
        .expect("reachable")
}

fn plan(w: &GridWorld, p: DmmtqlParams, seed: u64) -> Plan {
    Dmmtql::new(p).learn(
        w,
        &mut Rng::seed_from_u64(seed),
        &mut crate::plan::keep_learning,
    )
}

fn legal(w: &GridWorld, path: &[Cell]) -> bool {
    path.first() == Some(&w.start)
        && path.last() == Some(&w.goal)
        && path
            .windows(2)
            .all(|p| Move::between(p[0], p[1]).and_then(|m| w.grid.step(p[0], m)) == Some(p[1]))
}

/// A C-shaped pocket opening toward the start, across the straight start-goal line.
fn pocket() -> GridWorld {
    let rows = [
        ".............",
        ".....#####...",
        "........##...",
        "S........#..G",
        "........##...",
        ".....#####...",
        ".............",
    ];
    GridWorld::new(Grid::from_ascii(&rows), Cell::new(0, 3), Cell::new(12, 3))
}

#[test]
fn learns_its_way_around_a_pocket_and_the_plan_is_the_table() {
    let w = pocket();
    let mut d = Dmmtql::new(DmmtqlParams::default()).with_trace();
    let plan = d.learn(
        &w,
        &mut Rng::seed_from_u64(1),
        &mut crate::plan::keep_learning,
    );
    assert!(plan.success, "{:?}", plan.failure);
    assert!(legal(&w, &plan.path));
    assert!(
        (plan.length() - optimum(&w)).abs() < 1e-9,
        "{}",
        plan.length()
    );
    // The first episode aims at the goal and walks into the pocket: the distance metric
    // leads straight along y = 3.
    let first = &d.traces[0];
    assert!(first.iter().all(|s| s.virtual_target == Some(w.goal)));
    assert!(
        first.iter().take(8).all(|s| s.cell.y == 3),
        "{:?}",
        &first[..8]
    );
    // Later episodes aim at virtual targets on the route, not at the goal.
    let last = d.best_trace().expect("trace of the last episode");
    assert!(last.iter().any(|s| s.virtual_target != Some(w.goal)));
    assert_eq!(d.traces.len(), plan.episodes as usize);
    // The plan is the greedy roll-out of the table it keeps.
    let table = d.table.as_ref().expect("the table is kept");
    for pair in plan.path.windows(2) {
        let s = w.grid.index(pair[0]);
        let a = Move::between(pair[0], pair[1]).expect("a move").index();
        let best = (0..8)
            .filter(|&b| w.transitions.get(s, b) != crate::grid::Transitions::BLOCKED)
            .map(|b| table.get(s, b))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(table.get(s, a) >= best * (1.0 - 1e-9), "at {}", pair[0]);
    }
}

#[test]
fn without_learning_the_plan_fails_on_the_dead_end() {
    // alpha = 0: the table never changes, so its roll-out is the distance metric's
    // straight walk into the pocket, which loops at its bottom.
    let w = pocket();
    let learned = plan(&w, DmmtqlParams::default(), 1);
    let inert = plan(
        &w,
        DmmtqlParams {
            alpha: 0.0,
            ..DmmtqlParams::default()
        },
        1,
    );
    assert!(learned.success);
    assert!(!inert.success, "{:?}", inert.path);
    assert_ne!(learned.path, inert.path);
    assert!(
        inert.path.iter().any(|c| c.x >= 6 && c.y == 3),
        "into the pocket"
    );
}

#[test]
fn the_visit_penalty_walks_out_of_a_pocket_that_is_not_learned() {
    // With alpha = 0 nothing is learned; only the modified Q-function's visit penalty
    // can take the first episode out of the pocket to the goal.
    let w = pocket();
    let steps = |beta: f64| {
        let p = DmmtqlParams {
            alpha: 0.0,
            beta,
            max_episodes: 1,
            max_steps: 2000,
            ..DmmtqlParams::default()
        };
        let mut reached = false;
        Dmmtql::new(p).learn(&w, &mut Rng::seed_from_u64(1), &mut |e| {
            reached = e.reached;
            std::ops::ControlFlow::Continue(())
        });
        reached
    };
    assert!(steps(0.2), "the penalty gets out");
    assert!(!steps(0.0), "without it the metric loops in the pocket");
}

#[test]
fn same_seed_same_plan_and_never_steps_on_an_obstacle() {
    let w = pocket();
    let a = plan(&w, DmmtqlParams::default(), 5);
    assert_eq!(a, plan(&w, DmmtqlParams::default(), 5));
    assert!(legal(&w, &a.path));
}

#[test]
fn seeds_break_ties_differently_where_the_map_is_symmetric() {
    // A wall across the middle: over it or under it is the same length, and which way is
    // learned depends on the random tie-breaks.
    let rows = [
        ".........",
        "....#....",
        "....#....",
        "S...#...G",
        "....#....",
        "....#....",
        ".........",
    ];
    let w = GridWorld::new(Grid::from_ascii(&rows), Cell::new(0, 3), Cell::new(8, 3));
    let opt = optimum(&w);
    let plans: Vec<Plan> = (0..12)
        .map(|s| plan(&w, DmmtqlParams::default(), s))
        .collect();
    assert!(
        plans
            .iter()
            .all(|p| p.success && (p.length() - opt).abs() < 1e-9)
    );
    let over = plans
        .iter()
        .filter(|p| p.path.iter().any(|c| c.y == 0))
        .count();
    let under = plans
        .iter()
        .filter(|p| p.path.iter().any(|c| c.y == 6))
        .count();
    assert!(over > 0 && under > 0, "over {over}, under {under}");
}

fn static_world() -> GridWorld {
    let g = read_map(&data("static-u-37x29.map")).unwrap();
    GridWorld::new(g, Cell::new(2, 14), Cell::new(34, 14))
}

/// The seed's static claim on our 37x29 test map (three obstacles, a U pocket across
/// the line): DMMTQL shorter and faster than QL, both always succeed, DMMTQL within
/// 10% of A*.
#[test]
fn beats_ql_on_the_static_test_map() {
    let w = static_world();
    let opt = optimum(&w);
    let runs = 3;
    let (mut dl, mut dt, mut ql_l, mut ql_t) = (0.0, 0.0, 0.0, 0.0);
    for seed in 0..runs {
        let t0 = Instant::now();
        let d = plan(&w, DmmtqlParams::default(), seed);
        dt += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let q = Ql::new(QlParams::default()).learn(
            &w,
            &mut Rng::seed_from_u64(seed),
            &mut crate::plan::keep_learning,
        );
        ql_t += t0.elapsed().as_secs_f64();
        assert!(d.success && q.success, "{:?} {:?}", d.failure, q.failure);
        assert!(d.episodes < q.episodes, "{} vs {}", d.episodes, q.episodes);
        dl += d.length();
        ql_l += q.length();
    }
    let n = runs as f64;
    assert!(dl / n < ql_l / n, "DMMTQL {} vs QL {}", dl / n, ql_l / n);
    assert!(dt < ql_t, "DMMTQL {dt} s vs QL {ql_t} s");
    assert!(dl / n <= 1.10 * opt, "DMMTQL {} vs A* {opt}", dl / n);
}

#[test]
fn arena_sample_is_solved_near_the_optimum() {
    let scen = read_scen(&crate::repo_file("maps/movingai/arena.map.scen")).unwrap();
    let grid = scen.load_map().unwrap();
    let (mut n, mut ratio) = (0, 0.0);
    for p in scen.problems.iter().step_by(8).filter(|p| p.optimal > 0.0) {
        let w = GridWorld::new(grid.clone(), p.start, p.goal);
        let plan = plan(&w, DmmtqlParams::default(), 1);
        assert!(plan.success && legal(&w, &plan.path), "{:?}", plan.failure);
        n += 1;
        ratio += plan.length() / p.optimal;
    }
    assert!(
        ratio / f64::from(n) <= 1.05,
        "mean ratio {}",
        ratio / f64::from(n)
    );
}

#[test]
fn an_unreachable_goal_fails_with_a_reason() {
    let g = Grid::from_ascii(&["..#..", "..#..", "..#.."]);
    let w = GridWorld::new(g, Cell::new(0, 1), Cell::new(4, 1));
    let p = plan(&w, DmmtqlParams::default(), 1);
    assert!(!p.success);
    let why = p.failure.expect("a reason");
    assert!(why.contains("no episode reached the target"), "{why}");
}
