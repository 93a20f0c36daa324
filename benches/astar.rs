//! A* per query on every problem of arena2.map.scen: ours (`plan::astar::AStar`, reused
//! buffers) against the `pathfinding` crate's `astar` with an equivalent successor
//! closure, in the same run. `cargo bench --bench astar`; see benches/README.md.
//!
//! Both searches read the same precomputed transition table (same 8 moves, no corner
//! cutting) and both return the path. `pathfinding` needs `Ord` costs, so its costs are
//! `u64` in units of 1e-9 cell: straight 1_000_000_000, diagonal 1_414_213_562 (sqrt 2
//! rounded; the error of 4e-10 a step is far below the 1e-4 tolerance), and its heuristic
//! is the octile distance in the same units (admissible and consistent with them).
//! One iteration runs all 910 queries; divan's item counter gives queries per second.

use amrlab_engine::grid::{Grid, Problem, Transitions, read_scen};
use amrlab_engine::plan::astar::AStar;
use divan::counter::ItemsCount;
use std::path::Path;

const STRAIGHT: u64 = 1_000_000_000;
const DIAGONAL: u64 = 1_414_213_562;

struct Data {
    grid: Grid,
    tr: Transitions,
    problems: Vec<Problem>,
}

fn data() -> Data {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/movingai/arena2.map.scen");
    let scen = read_scen(&path).expect("the bundled arena2 scenario reads");
    let grid = scen.load_map().expect("the bundled arena2 map reads");
    let tr = grid.transitions();
    Data {
        grid,
        tr,
        problems: scen.problems,
    }
}

fn main() {
    // Both searches must agree with the stored optima before they are timed.
    let d = data();
    let mut ours = AStar::new(d.grid.len());
    for (i, p) in d.problems.iter().enumerate() {
        let (len, _) = ours
            .search(&d.tr, &d.grid, p.start, p.goal)
            .expect("solvable");
        let (_, cost) = theirs(&d, p).expect("solvable");
        let theirs_len = cost as f64 / STRAIGHT as f64;
        assert!((len - p.optimal).abs() < 1e-4, "ours, problem {i}");
        assert!(
            (theirs_len - p.optimal).abs() < 1e-4,
            "pathfinding, problem {i}"
        );
    }
    divan::main();
}

fn theirs(d: &Data, p: &Problem) -> Option<(Vec<u32>, u64)> {
    let w = d.grid.width() as u32;
    let goal = d.grid.index(p.goal) as u32;
    let (gx, gy) = (goal % w, goal / w);
    pathfinding::prelude::astar(
        &(d.grid.index(p.start) as u32),
        |&u| {
            let row = &d.tr.next[u as usize * 8..u as usize * 8 + 8];
            row.iter().enumerate().filter_map(|(a, &v)| {
                (v != Transitions::BLOCKED)
                    .then_some((v, if a % 2 == 1 { DIAGONAL } else { STRAIGHT }))
            })
        },
        |&u| {
            let dx = (u % w).abs_diff(gx) as u64;
            let dy = (u / w).abs_diff(gy) as u64;
            STRAIGHT * dx.max(dy) + (DIAGONAL - STRAIGHT) * dx.min(dy)
        },
        |&u| u == goal,
    )
}

#[divan::bench(sample_count = 20, sample_size = 1)]
fn ours_amrlab(bencher: divan::Bencher) {
    let d = data();
    let mut a = AStar::new(d.grid.len());
    bencher
        .counter(ItemsCount::new(d.problems.len()))
        .bench_local(|| {
            let mut total = 0.0;
            for p in &d.problems {
                let (len, path) = a.search(&d.tr, &d.grid, p.start, p.goal).expect("solvable");
                total += len + path.len() as f64;
            }
            divan::black_box(total)
        });
}

#[divan::bench(sample_count = 20, sample_size = 1)]
fn pathfinding_crate(bencher: divan::Bencher) {
    let d = data();
    bencher
        .counter(ItemsCount::new(d.problems.len()))
        .bench_local(|| {
            let mut total = 0u64;
            for p in &d.problems {
                let (path, cost) = theirs(&d, p).expect("solvable");
                total += cost + path.len() as u64;
            }
            divan::black_box(total)
        });
}
