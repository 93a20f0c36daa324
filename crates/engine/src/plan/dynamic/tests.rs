use super::*;
use crate::plan::astar::AStarPlanner;
use rand::SeedableRng;

#[test]
fn patrol_ping_pongs_along_its_polyline() {
    let o = DynamicObstacle::new(vec![Cell::new(0, 0), Cell::new(2, 0), Cell::new(2, 2)], 1.0);
    let track = o.track();
    assert_eq!(track.len(), 5);
    let cells: Vec<Cell> = (0..10).map(|t| o.cell_at(t)).collect();
    let xy: Vec<(i32, i32)> = cells.iter().map(|c| (c.x, c.y)).collect();
    assert_eq!(
        xy,
        [
            (0, 0),
            (1, 0),
            (2, 0),
            (2, 1),
            (2, 2),
            (2, 1),
            (2, 0),
            (1, 0),
            (0, 0),
            (1, 0)
        ]
    );
    // Velocity prediction at t=2 (moving E then about to turn S): keeps going E.
    assert_eq!(o.predicted(2, 2), vec![Cell::new(3, 0), Cell::new(4, 0)]);
    assert_eq!(o.predicted(4, 1), vec![Cell::new(2, 3)]);
}

#[test]
fn half_speed_and_diagonal_tracks() {
    let o = DynamicObstacle::new(vec![Cell::new(0, 0), Cell::new(3, 3)], 0.5);
    assert_eq!(o.track().len(), 4);
    assert_eq!(o.cell_at(0), Cell::new(0, 0));
    assert_eq!(o.cell_at(2), Cell::new(1, 1));
    assert_eq!(o.cell_at(12), Cell::new(0, 0));
    let s = o.start(0.0).seen(1);
    assert!((s.velocity.0 - 0.5).abs() < 1e-12 && (s.velocity.1 - 0.5).abs() < 1e-12);
}

#[test]
fn serde_form_is_pairs() {
    let o: DynamicObstacle = toml::from_str("path = [[1, 2], [1, 8]]\nspeed = 0.5").unwrap();
    assert_eq!(o.path, vec![Cell::new(1, 2), Cell::new(1, 8)]);
    assert_eq!((o.speed, o.random_phase), (Some(0.5), false));
    let o: DynamicObstacle = toml::from_str("path = [[0, 0]]\nrandom_phase = true").unwrap();
    assert_eq!((o.speed(), o.random_phase), (TABLE4_CELLS_PER_STEP, true));
    assert!(toml::from_str::<DynamicObstacle>("path = [[0, 0]]\nspeeed = 1").is_err());
}

#[test]
fn validate_rejects_blocked_tracks() {
    let g = Grid::from_ascii(&["...", ".#.", "..."]);
    assert!(
        DynamicObstacle::new(vec![Cell::new(0, 0), Cell::new(2, 2)], 1.0)
            .validate(&g)
            .is_err()
    );
    assert!(
        DynamicObstacle::new(vec![Cell::new(0, 0), Cell::new(2, 0)], 1.0)
            .validate(&g)
            .is_ok()
    );
    assert!(DynamicObstacle::new(vec![], 1.0).validate(&g).is_err());
}

fn corridor() -> GridWorld {
    GridWorld::new(
        Grid::from_ascii(&["..........", "..........", ".........."]),
        Cell::new(0, 1),
        Cell::new(9, 1),
    )
}

#[test]
fn static_world_returns_the_plan() {
    let w = corridor();
    let mut a = AStarPlanner;
    let mut tr = Vec::new();
    let out = rollout(&mut a, &w, &[], &mut Rng::seed_from_u64(1), Some(&mut tr));
    assert!(out.success && out.collisions == 0);
    assert_eq!(out.path, out.plan.path);
    assert_eq!(out.steps, 9);
    assert_eq!(tr.len(), 10);
}

#[test]
fn collision_by_swap_and_by_same_cell() {
    let w = corridor();
    // Head-on along the robot's row. An odd gap: they swap cells between two steps.
    let swap = DynamicObstacle::new(vec![Cell::new(9, 1), Cell::new(0, 1)], 1.0);
    let mut tr = Vec::new();
    let out = rollout(
        &mut AStarPlanner,
        &w,
        &[swap],
        &mut Rng::seed_from_u64(1),
        Some(&mut tr),
    );
    assert!(!out.success);
    assert_eq!(out.collisions, 1);
    assert!(out.failure.unwrap().contains("collision"));
    let last = tr.last().unwrap();
    assert_eq!(
        last.cell.x + 1,
        last.obstacles[0].x,
        "adjacent before the swap"
    );
    // An even gap: they meet in the same cell.
    let meet = DynamicObstacle::new(vec![Cell::new(8, 1), Cell::new(0, 1)], 1.0);
    let mut tr = Vec::new();
    let out = rollout(
        &mut AStarPlanner,
        &w,
        &[meet],
        &mut Rng::seed_from_u64(1),
        Some(&mut tr),
    );
    assert_eq!(out.collisions, 1, "{:?}", out.failure);
    let last = tr.last().unwrap();
    assert_eq!(
        last.cell.x + 2,
        last.obstacles[0].x,
        "one cell between before they meet"
    );
    assert_eq!(out.path.last(), Some(&Cell::new(4, 1)));
}

#[test]
fn follower_waits_for_an_occupied_cell_and_random_phase_is_seeded() {
    let w = corridor();
    // Sits on the route at (5, 1) for a while, then leaves the row northward... it
    // never leaves: a one-cell patrol. The follower waits until the budget runs out.
    let sit = DynamicObstacle::new(vec![Cell::new(5, 1)], 1.0);
    let out = rollout(
        &mut AStarPlanner,
        &w,
        &[sit],
        &mut Rng::seed_from_u64(1),
        None,
    );
    assert_eq!(out.collisions, 0);
    assert!(!out.success);
    assert_eq!(out.path.last(), Some(&Cell::new(4, 1)));
    let mut o = DynamicObstacle::new(vec![Cell::new(0, 0), Cell::new(9, 0)], 1.0);
    let fixed = o.clone();
    o.random_phase = true;
    let phases: Vec<f64> = (0..20)
        .map(|s| o.phase_cells(world_phases(&[o.clone()], s)[0]))
        .collect();
    assert!(
        phases
            .iter()
            .all(|p| *p >= 0.0 && *p < 18.0 && p.fract() == 0.0)
    );
    assert!(phases.iter().any(|p| *p != phases[0]));
    assert_eq!(o.phase_cells(world_phases(&[o.clone()], 3)[0]), phases[3]);
    // Without random_phase the obstacle starts at its first cell, and its draw still
    // happens: the other obstacle's phase does not move.
    let both = world_phases(&[fixed.clone(), o.clone()], 5);
    assert_eq!(both[0], None);
    assert_eq!(both[1], world_phases(&[o.clone(), o.clone()], 5)[1]);
    assert_eq!(fixed.phase_cells(both[0]), 0.0);
}
