//! The planners on maps nobody tuned them on: the static generalisation set
//! (`maps/generalisation/`: designed start/goal pairs across each trap, then random ones,
//! optimal lengths from an independent Dijkstra, tools/make_generalisation.py), every
//! bundled map's scenario, and Moving AI's arena; and the dynamic layouts'
//! experiments (`experiments/generalisation/dyn-*.toml`), each with a patrol on its route.

use amrlab_engine::Rng;
use amrlab_engine::exec::ExecutionParams;
use amrlab_engine::experiment::scen::{ScenOptions, ScenPlanner, run_scenario};
use amrlab_engine::experiment::spec;
use amrlab_engine::grid::{Cell, read_scen};
use amrlab_engine::plan::astar::AStar;
use amrlab_engine::plan::dmmtql::{Dmmtql, DmmtqlParams};
use amrlab_engine::plan::{GridWorld, Planner};
use rand::SeedableRng;
use std::path::{Path, PathBuf};

/// Every scenario of `maps/generalisation/`, the dynamic layouts' (`dyn-*`) included.
fn generalisation_scenarios() -> Vec<PathBuf> {
    sorted_files("maps/generalisation", ".map.scen")
}

/// The static maps' scenarios: the traps.
fn static_scenarios() -> Vec<PathBuf> {
    generalisation_scenarios()
        .into_iter()
        .filter(|p| !file_name(p).starts_with("dyn-"))
        .collect()
}

fn sorted_files(dir: &str, suffix: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| file_name(p).ends_with(suffix))
        .collect();
    files.sort();
    files
}

fn file_name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

#[test]
fn the_generalisation_set_has_ten_maps() {
    let names: Vec<String> = static_scenarios().iter().map(|p| file_name(p)).collect();
    assert_eq!(names.len(), 10, "{names:?}");
    for name in [
        "u-trap",
        "cul-de-sacs",
        "bug-trap",
        "pockets",
        "comb",
        "spiral",
        "rooms",
    ] {
        assert!(names.iter().any(|n| n.starts_with(name)), "{name}");
    }
}

#[test]
fn dmmtql_solves_every_problem_near_the_optimum() {
    let mut scens = static_scenarios();
    scens.extend(
        [
            "maps/static-37x29.map.scen",
            "maps/dynamic-37x29.map.scen",
            "maps/fig1-20x20.map.scen",
            "maps/movingai/arena.map.scen",
        ]
        .map(PathBuf::from),
    );
    for scen in &scens {
        let r = run_scenario(
            scen,
            &ScenOptions::new(ScenPlanner::of("dmmtql").unwrap()),
            &mut |_, _| {},
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.solved, r.problems, "{}: {}", scen.display(), r.table());
        let ratio = r.mean_length_ratio.expect("solved problems have a ratio");
        assert!(
            (1.0 - 1e-6..=1.05).contains(&ratio),
            "{}: mean ratio {ratio}",
            scen.display()
        );
    }
}

/// With alpha = 0 the table never learns and its greedy roll-out is the distance
/// metric's walk: on the first (designed) problem of each trap map it must fail or be
/// longer than with learning, on at least three quarters of the maps.
#[test]
fn without_learning_the_plan_is_worse_on_most_trap_maps() {
    let mut worse = 0;
    let scens = static_scenarios();
    for scen in &scens {
        let s = read_scen(scen).unwrap();
        let grid = s.load_map().unwrap();
        let p = &s.problems[0];
        let world = GridWorld::new(grid, p.start, p.goal);
        let run = |alpha: f64| {
            let params = DmmtqlParams {
                alpha,
                ..DmmtqlParams::default()
            };
            Dmmtql::new(params).learn(
                &world,
                &mut Rng::seed_from_u64(1),
                &mut amrlab_engine::plan::keep_learning,
            )
        };
        let (learned, inert) = (run(1.0), run(0.0));
        assert!(learned.success, "{}", scen.display());
        if !inert.success || inert.length() > learned.length() + 1e-9 {
            worse += 1;
        }
    }
    assert!(
        4 * worse >= 3 * scens.len(),
        "worse on {worse} of {}",
        scens.len()
    );
}

#[test]
fn bundled_scenarios_agree_with_astar() {
    let mut scens: Vec<PathBuf> = [
        "maps/static-37x29.map.scen",
        "maps/dynamic-37x29.map.scen",
        "maps/fig1-20x20.map.scen",
    ]
    .map(PathBuf::from)
    .to_vec();
    scens.extend(generalisation_scenarios());
    for scen in &scens {
        let r = run_scenario(
            scen,
            &ScenOptions::new(ScenPlanner::astar()),
            &mut |_, _| {},
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (r.solved, r.mismatches),
            (r.problems, 0),
            "{}",
            scen.display()
        );
    }
}

#[test]
fn every_static_generalisation_experiment_loads_on_its_first_problem() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/generalisation");
    let scens = static_scenarios();
    for scen in &scens {
        let name = scen.file_name().unwrap().to_string_lossy();
        let name = name.trim_end_matches(".map.scen");
        let file = dir.join(format!("static-{name}.toml"));
        let e = amrlab_engine::experiment::spec::load(&file).unwrap_or_else(|e| panic!("{e}"));
        let first = &read_scen(scen).unwrap().problems[0];
        assert_eq!(
            (e.world.start, e.world.goal),
            (first.start, first.goal),
            "{name}"
        );
        let names: Vec<&str> = e.planners.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "QL",
                "DMMTQL",
                "DMMTQL alpha 0",
                "DMMTQL no metric",
                "DMMTQL no target",
                "A*"
            ],
            "{name}"
        );
    }
}

/// The nearest a patrol's track comes to `route`, in cells (Chebyshev).
fn track_gap(track: &[Cell], route: &[Cell]) -> i32 {
    track
        .iter()
        .flat_map(|t| route.iter().map(|r| t.chebyshev(*r)))
        .min()
        .unwrap_or(i32::MAX)
}

/// A dynamic layout is only a test of the execution level if a patrol meets the robot:
/// one patrol's line at most two cells from the A* route, so a layout whose patrols all
/// drive where the robot never goes fails here rather than passing every run.
#[test]
fn every_generalisation_experiment_loads_and_each_dynamic_one_has_a_patrol_on_its_route() {
    let files = sorted_files("experiments/generalisation", ".toml");
    let mut dynamic = 0;
    for file in &files {
        let e = spec::load(file).unwrap_or_else(|e| panic!("{e}"));
        let name = file_name(file);
        if !name.starts_with("dyn-") {
            assert!(
                e.obstacles.is_empty(),
                "{name}: a static layout with patrols"
            );
            continue;
        }
        dynamic += 1;
        assert!(!e.obstacles.is_empty(), "{name}: no patrol");
        let planners: Vec<&str> = e.planners.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            (planners, e.planners[e.reference].name.as_str()),
            (vec!["QL", "DOQL"], "DOQL"),
            "{name}"
        );
        assert_eq!(e.cell_size_m, 0.05, "{name}");
        assert_eq!(
            e.execution,
            Some(ExecutionParams::default()),
            "{name}: [execution] with its defaults only"
        );
        let w = &e.world;
        let (length, route) = AStar::new(w.grid.len())
            .search(&w.transitions, &w.grid, w.start, w.goal)
            .expect("load checked that the goal is reachable");
        assert_eq!(length, e.optimal_length, "{name}");
        let gaps: Vec<i32> = e
            .obstacles
            .iter()
            .map(|o| track_gap(&o.track(), &route))
            .collect();
        assert!(
            gaps.iter().any(|&g| g <= 2),
            "{name}: every patrol more than two cells from the A* route (gaps {gaps:?})"
        );
        // A dynamic map with a scenario starts it with the experiment's problem.
        let scen = e.map_path.with_extension("map.scen");
        if scen.exists() {
            let first = &read_scen(&scen).unwrap().problems[0];
            assert_eq!((first.start, first.goal), (w.start, w.goal), "{name}");
        }
    }
    assert!(dynamic >= 14, "{dynamic} dynamic layouts");
}
