//! Q-updates per second of our QL hot loop (`plan::ql::run_episode`) on the last problem
//! of arena.map.scen (49x49): 300 episodes from a zero table, step budget 4 * W * H, the
//! docs/algorithms.md defaults (alpha 0.1, gamma 0.9, epsilon 0, random tie-breaks, a blocked
//! move is -1 and ends the episode). One update per step.
//!
//! In the same run, `tight_loop_probe` runs the same workload written as tightly as we
//! can: one flat `[f64; 8]` row per state, the argmax, the tie count and the row max in
//! one pass, no abstraction. It makes the same random draws in the same order, so it
//! walks the same episodes and makes exactly the same updates (checked before timing).
//! `cargo bench --bench ql`; benches/README.md has the figures and the comparison with
//! a pure-Python loop.

use amrlab_engine::Rng;
use amrlab_engine::grid::{Transitions, read_scen};
use amrlab_engine::plan::GridWorld;
use amrlab_engine::plan::ql::{QlParams, run_episode};
use amrlab_engine::plan::qtable::QTable;
use divan::counter::ItemsCount;
use rand::{RngExt, SeedableRng};
use std::path::Path;

const EPISODES: u32 = 300;
const SEED: u64 = 1;

fn main() {
    let w = world();
    let p = QlParams::default();
    let budget = (4 * w.grid.len()) as u32;
    let (ours, ours_q) = train(&w, &p, budget);
    let (probe, probe_q) = probe(&w, &rows(&w), &p, budget);
    assert_eq!(ours, probe, "the probe must make the same updates");
    assert!(
        probe_q
            .iter()
            .enumerate()
            .all(|(s, row)| ours_q.row(s) == row),
        "and learn the same table"
    );
    eprintln!("ql: {EPISODES} episodes, {ours} Q-updates an iteration (probe: the same)");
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

/// 300 episodes from a zero table; returns the Q-updates made (= steps taken) and the
/// table.
fn train(w: &GridWorld, p: &QlParams, budget: u32) -> (u64, QTable) {
    let mut q = QTable::new(w.grid.len());
    let mut rng = Rng::seed_from_u64(SEED);
    let (s, g) = (w.start_index(), w.goal_index());
    let updates = (0..EPISODES)
        .map(|_| u64::from(run_episode(&mut q, &w.transitions, s, g, p, budget, &mut rng).0))
        .sum();
    (updates, q)
}

/// The transition table as one `[u32; 8]` row per state, built before timing (ours
/// reads the prebuilt `Transitions` too).
fn rows(w: &GridWorld) -> Vec<[u32; 8]> {
    w.transitions
        .next
        .chunks_exact(8)
        .map(|c| <[u32; 8]>::try_from(c).expect("chunks of 8"))
        .collect()
}

/// The same 300 episodes, hand-written (epsilon 0 as in the defaults).
fn probe(w: &GridWorld, next: &[[u32; 8]], p: &QlParams, budget: u32) -> (u64, Vec<[f64; 8]>) {
    let n = w.grid.len();
    let mut q = vec![[0.0f64; 8]; n];
    let mut rng = Rng::seed_from_u64(SEED);
    let (start, goal) = (w.start_index(), w.goal_index());
    let (alpha, gamma) = (p.alpha, p.gamma);
    let mut updates = 0u64;
    for _ in 0..EPISODES {
        let mut s = start;
        for _ in 0..budget {
            let row = &q[s];
            let mut best = row[0];
            let mut mask = 1u32;
            for (a, &v) in row.iter().enumerate().skip(1) {
                if v > best {
                    best = v;
                    mask = 1 << a;
                } else if v == best {
                    mask |= 1 << a;
                }
            }
            let ties = mask.count_ones();
            let a = if ties == 1 {
                mask.trailing_zeros() as usize
            } else {
                let mut k = rng.random_range(0..ties);
                let mut m = mask;
                while k > 0 {
                    m &= m - 1;
                    k -= 1;
                }
                m.trailing_zeros() as usize
            };
            let s2 = next[s][a];
            let old = q[s][a];
            updates += 1;
            if s2 == Transitions::BLOCKED {
                q[s][a] = old + alpha * (-1.0 - old);
                break;
            }
            let s2 = s2 as usize;
            if s2 == goal {
                q[s][a] = old + alpha * (1.0 - old);
                break;
            }
            let ahead = q[s2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
            q[s][a] = old + alpha * (gamma * ahead - old);
            s = s2;
        }
    }
    (updates, q)
}

#[divan::bench(sample_count = 200, sample_size = 1)]
fn ql_300_episodes_arena_last(bencher: divan::Bencher) {
    let w = world();
    let p = QlParams::default();
    let budget = (4 * w.grid.len()) as u32;
    let updates = train(&w, &p, budget).0;
    bencher
        .counter(ItemsCount::new(updates))
        .bench_local(|| divan::black_box(train(&w, &p, budget)));
}

#[divan::bench(sample_count = 200, sample_size = 1)]
fn tight_loop_probe(bencher: divan::Bencher) {
    let w = world();
    let p = QlParams::default();
    let budget = (4 * w.grid.len()) as u32;
    let next = rows(&w);
    let updates = probe(&w, &next, &p, budget).0;
    bencher
        .counter(ItemsCount::new(updates))
        .bench_local(|| divan::black_box(probe(&w, &next, &p, budget)));
}
