//! The planners on maps nobody tuned them on: every bundled map's scenario (random pairs
//! with optimal lengths from an independent Dijkstra, tools/make_scen.py) and Moving AI's
//! arena. DMMTQL must solve every problem within 1.25 x the optimum on average.

use amrlab::experiment::scen::{ScenPlanner, run_scenario};
use std::path::Path;

#[test]
fn dmmtql_solves_every_bundled_and_arena_problem() {
    for scen in [
        "maps/static-37x29.map.scen",
        "maps/dynamic-37x29.map.scen",
        "maps/fig1-20x20.map.scen",
        "maps/movingai/arena.map.scen",
    ] {
        let r = run_scenario(
            Path::new(scen),
            ScenPlanner::Dmmtql,
            None,
            1,
            &mut |_, _| {},
        )
        .expect(scen);
        assert_eq!(r.solved, r.problems, "{scen}: {}", r.table());
        let ratio = r.mean_length_ratio.expect("solved problems have a ratio");
        assert!((1.0..=1.25).contains(&ratio), "{scen}: mean ratio {ratio}");
    }
}

#[test]
fn bundled_scenarios_agree_with_astar() {
    for scen in [
        "maps/static-37x29.map.scen",
        "maps/dynamic-37x29.map.scen",
        "maps/fig1-20x20.map.scen",
    ] {
        let r =
            run_scenario(Path::new(scen), ScenPlanner::Astar, None, 1, &mut |_, _| {}).expect(scen);
        assert_eq!(
            (r.problems, r.solved, r.mismatches),
            (100, 100, 0),
            "{scen}"
        );
    }
}
