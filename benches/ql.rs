//! Q-updates per second of our QL hot loop (`plan::ql::run_episode`) on the last problem
//! of arena.map.scen (49x49): 300 episodes from a zero table, step budget 4 * W * H, the
//! ALGORITHMS.md defaults (alpha 0.1, gamma 0.9, epsilon 0, random tie-breaks, a blocked
//! move is -1 and ends the episode). One update per step. `cargo bench --bench ql`;
//! see benches/README.md for the comparison with a pure-Python loop.

use amrlab::Rng;
use amrlab::grid::read_scen;
use amrlab::plan::GridWorld;
use amrlab::plan::ql::{QlParams, run_episode};
use amrlab::plan::qtable::QTable;
use divan::counter::ItemsCount;
use rand::SeedableRng;
use std::path::Path;

const EPISODES: u32 = 300;
const SEED: u64 = 1;

fn main() {
    divan::main();
}

/// The world of the last problem of arena.map.scen.
fn world() -> GridWorld {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/movingai/arena.map.scen");
    let scen = read_scen(&path).expect("the bundled arena scenario reads");
    let grid = scen.load_map().expect("the bundled arena map reads");
    let p = scen.problems.last().expect("arena has problems").clone();
    GridWorld::new(grid, p.start, p.goal)
}

/// 300 episodes from a zero table; returns the Q-updates made (= steps taken).
fn train(w: &GridWorld, p: &QlParams, budget: u32) -> u64 {
    let mut q = QTable::new(w.grid.len());
    let mut rng = Rng::seed_from_u64(SEED);
    let (s, g) = (w.start_index(), w.goal_index());
    (0..EPISODES)
        .map(|_| u64::from(run_episode(&mut q, &w.transitions, s, g, p, budget, &mut rng).0))
        .sum()
}

#[divan::bench(sample_count = 200, sample_size = 1)]
fn ql_300_episodes_arena_last(bencher: divan::Bencher) {
    let w = world();
    let p = QlParams::default();
    let budget = (4 * w.grid.len()) as u32;
    // Seeded, so every iteration makes exactly this many updates.
    let updates = train(&w, &p, budget);
    eprintln!("ql: {EPISODES} episodes, {updates} Q-updates an iteration");
    bencher
        .counter(ItemsCount::new(updates))
        .bench_local(|| divan::black_box(train(&w, &p, budget)));
}
