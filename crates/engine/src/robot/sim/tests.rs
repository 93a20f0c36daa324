//! The simulator's tests: the clock, contacts with blocks, robots and the map's edge.

use super::*;

fn world(robots: Vec<SimRobot>) -> SimBackend {
    let grid = Grid::from_ascii(&["..........", "..........", ".....#....", ".........."]);
    SimBackend::new(grid, 0.05, SimParams::default(), robots, 7)
}

fn pose(x: f64, y: f64, h: f64) -> Pose {
    Pose {
        x_m: x,
        y_m: y,
        heading_rad: h,
    }
}

/// The open cells' shortcut answers as the look at every cell does, at several radii,
/// on points all over a map with blocks and by its edges.
#[test]
fn open_cells_touch_nothing() {
    let grid = Grid::from_ascii(&[
        "....#...........",
        "................",
        ".....#..........",
        "#...............",
        "................",
        "................",
        "................",
        "................",
        "...........#....",
        "................",
    ]);
    let mut x = 0x9e37_79b9_7f4a_7c15_u64;
    let mut unit = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for r in [0.0, 0.01, 0.025, 0.04, 0.05, 0.08] {
        let params = SimParams {
            static_radius_m: r,
            ..SimParams::default()
        };
        let sim = SimBackend::new(grid.clone(), 0.05, params, Vec::new(), 1);
        let mut shortcuts = 0;
        for _ in 0..20_000 {
            let p = pose(0.8 * unit(), 0.5 * unit(), 0.0);
            let c = Cell::containing(p.x_m, p.y_m, 0.05);
            shortcuts += usize::from(grid.in_bounds(c) && sim.open[grid.index(c)]);
            let inside = p.x_m - r >= 0.0 && p.y_m - r >= 0.0 && p.x_m + r < 0.8 && p.y_m + r < 0.5;
            if inside {
                assert_eq!(
                    sim.static_contact_of(p, r),
                    sim.blocked_cell_touched(p, r),
                    "{p:?} {r}"
                );
            }
        }
        assert!(shortcuts > 0, "no open cell at {r}");
    }
}

#[test]
fn drives_on_the_simulated_clock() {
    let mut sim = world(vec![SimRobot::new(pose(0.025, 0.025, 0.0), 0.04)]);
    sim.command(&[MotorCommand {
        robot: 0,
        left: 255,
        right: 255,
    }])
    .unwrap();
    for _ in 0..4 {
        sim.advance(0.05).unwrap();
    }
    let o = sim.observe().unwrap();
    assert!((o.time_s - 0.2).abs() < 1e-12);
    assert!((o.poses[0].x_m - (0.025 + 0.2 * 1.2966)).abs() < 1e-3);
    assert!(sim.collisions().unwrap().is_empty());
    sim.stop_all();
    sim.advance(1.0).unwrap();
    let o2 = sim.observe().unwrap();
    assert_eq!(o2.poses[0].x_m, o.poses[0].x_m);
}

#[test]
fn reports_static_and_robot_contacts_once() {
    // Robot 0 drives east along row 2 into the blocked cell (5, 2); robot 1 sits still
    // 0.1 m ahead of robot 2 which drives into it.
    let mut sim = world(vec![
        SimRobot::new(pose(0.125, 0.125, 0.0), 0.02),
        SimRobot::new(pose(0.4, 0.025, 0.0), 0.02),
        SimRobot::new(pose(0.3, 0.025, 0.0), 0.02),
    ]);
    sim.command(&[
        MotorCommand {
            robot: 0,
            left: 100,
            right: 100,
        },
        MotorCommand {
            robot: 2,
            left: 100,
            right: 100,
        },
    ])
    .unwrap();
    for _ in 0..7 {
        sim.advance(0.05).unwrap();
    }
    let c = sim.collisions().unwrap();
    assert_eq!(c.len(), 2, "{c:?}");
    let hit = |with| c.iter().find(|k| k.with == with).copied().unwrap();
    let s = hit(Contact::Static(Cell::new(5, 2)));
    assert_eq!(s.robot, 0);
    // 0.125 m to the cell edge at 0.25 m: at 0.4413 m/s that is 0.2833 s.
    let v = DriveParams::default().wheel_speed_mps(100);
    assert!((s.time_s - 0.125 / v).abs() < 0.006, "{}", s.time_s);
    let r = hit(Contact::Robot(2));
    assert_eq!(r.robot, 1);
    assert!((r.time_s - 0.06 / v).abs() < 0.006, "{}", r.time_s);
}

#[test]
fn leaving_the_map_is_a_boundary_contact() {
    let mut sim = world(vec![SimRobot::new(
        pose(0.025, 0.025, std::f64::consts::PI),
        0.02,
    )]);
    sim.command(&[MotorCommand {
        robot: 0,
        left: 200,
        right: 200,
    }])
    .unwrap();
    sim.advance(0.1).unwrap();
    assert_eq!(sim.collisions().unwrap()[0].with, Contact::Boundary);
}

#[test]
fn place_teleports_stops_and_forgets_collisions() {
    let mut sim = world(vec![
        SimRobot::new(pose(0.125, 0.125, 0.0), 0.02),
        SimRobot::new(pose(0.4, 0.025, 0.0), 0.02),
    ]);
    sim.command(&[MotorCommand {
        robot: 0,
        left: 100,
        right: 100,
    }])
    .unwrap();
    for _ in 0..7 {
        sim.advance(0.05).unwrap();
    }
    assert_eq!(sim.collisions().unwrap().len(), 1, "ran into (5, 2)");
    let t = sim.time_s();
    sim.place(&[pose(0.075, 0.175, 1.0)]).unwrap();
    assert!(sim.collisions().unwrap().is_empty());
    assert_eq!(sim.robots()[0].pose, pose(0.075, 0.175, 1.0));
    assert_eq!(sim.robots()[1].pose, pose(0.4, 0.025, 0.0), "robot 1 stays");
    assert_eq!(sim.robots()[0].command(), (0, 0));
    assert_eq!(sim.time_s(), t);
    sim.advance(0.5).unwrap();
    assert_eq!(sim.observe().unwrap().poses[0], pose(0.075, 0.175, 1.0));
    // Placed on the blocked cell: a contact that begins now; placed off it: none.
    sim.place(&[pose(0.275, 0.125, 0.0)]).unwrap();
    assert_eq!(sim.collisions().unwrap().len(), 1);
    sim.place(&[pose(0.025, 0.025, 0.0)]).unwrap();
    assert!(sim.collisions().unwrap().is_empty());
    assert!(sim.place(&[pose(0.0, 0.0, 0.0); 3]).is_err());
    assert!(sim.place(&[pose(f64::NAN, 0.0, 0.0)]).is_err());
}

#[test]
fn noise_is_seeded() {
    let run = |seed| {
        let grid = Grid::new(20, 20);
        let params = SimParams {
            wheel_noise_rel: 0.05,
            pose_noise_m: 0.002,
            ..SimParams::default()
        };
        let mut sim = SimBackend::new(
            grid,
            0.05,
            params,
            vec![SimRobot::new(pose(0.5, 0.5, 0.0), 0.04)],
            seed,
        );
        sim.command(&[MotorCommand {
            robot: 0,
            left: 120,
            right: 100,
        }])
        .unwrap();
        for _ in 0..10 {
            sim.advance(0.05).unwrap();
        }
        sim.observe().unwrap().poses[0]
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3), run(4));
}
