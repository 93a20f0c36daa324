//! DMMTQL and A* per query on 16 problems spread over every bucket of a Moving AI
//! scenario (`Selection::Sample(16)`, as `amrlab scen --sample 16`), in the same run:
//! arena2 (281x209) and Berlin_0_512 (512x512). One iteration solves all 16; divan's
//! item counter is queries per second. DMMTQL uses its defaults and, for problem i, the
//! ChaCha8 stream i of seed 1, as `amrlab scen` does. `cargo bench --bench dmmtql`; see
//! benches/README.md.

use amrlab_engine::Rng;
use amrlab_engine::grid::{Cell, Selection, read_scen};
use amrlab_engine::plan::astar::AStar;
use amrlab_engine::plan::dmmtql::{Dmmtql, DmmtqlParams};
use amrlab_engine::plan::{GridWorld, Planner};
use divan::counter::ItemsCount;
use rand::SeedableRng;
use std::path::Path;

const MAPS: [&str; 2] = ["arena2", "Berlin_0_512"];

fn main() {
    divan::main();
}

/// The map's world and its 16 sampled problems: (row index, start, goal).
fn problems(map: &str) -> (GridWorld, Vec<(usize, Cell, Cell)>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("maps/movingai/{map}.map.scen"));
    let scen = read_scen(&path).expect("the bundled scenario reads");
    let grid = scen.load_map().expect("the bundled map reads");
    let picked = Selection::Sample(16)
        .indices(scen.problems.len())
        .into_iter()
        .map(|i| (i, scen.problems[i].start, scen.problems[i].goal))
        .collect();
    let origin = Cell::new(0, 0);
    (GridWorld::new(grid, origin, origin), picked)
}

#[divan::bench(args = MAPS, sample_count = 10, sample_size = 1)]
fn astar(bencher: divan::Bencher, map: &str) {
    let (mut world, picked) = problems(map);
    let mut a = AStar::new(world.grid.len());
    bencher
        .counter(ItemsCount::new(picked.len()))
        .bench_local(|| {
            let mut total = 0.0;
            for &(_, start, goal) in &picked {
                world.start = start;
                world.goal = goal;
                let (len, _) = a
                    .search(&world.transitions, &world.grid, start, goal)
                    .expect("solvable");
                total += len;
            }
            divan::black_box(total)
        });
}

#[divan::bench(args = MAPS, sample_count = 10, sample_size = 1)]
fn dmmtql(bencher: divan::Bencher, map: &str) {
    let (mut world, picked) = problems(map);
    bencher
        .counter(ItemsCount::new(picked.len()))
        .bench_local(|| {
            let mut total = 0.0;
            for &(i, start, goal) in &picked {
                world.start = start;
                world.goal = goal;
                let mut rng = Rng::seed_from_u64(1);
                rng.set_stream(i as u64);
                let plan = Dmmtql::new(DmmtqlParams::default()).learn(
                    &world,
                    &mut rng,
                    &mut amrlab_engine::plan::keep_learning,
                );
                assert!(plan.success, "{map} problem {i}: {:?}", plan.failure);
                total += plan.length();
            }
            divan::black_box(total)
        });
}
