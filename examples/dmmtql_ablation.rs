//! The DMMTQL ablation of docs/algorithms.md: every static generalisation map
//! (`maps/generalisation/`, all rows of each scenario) and the bundled static maps (the
//! bundled experiment's start and goal plus 7 rows sampled over the map's scenario), 3
//! seeds each, for the full planner and with one part taken away at a time.
//!
//! `cargo run --release --example dmmtql_ablation [--movingai]` (`--movingai` adds 16
//! bucket-sampled problems of each of arena2, 8room_000, random512-10-0, Berlin_0_512).
//!
//! Per map and variant: success rate over problems x seeds, mean length ratio to A* over
//! the successful runs, mean episodes, mean CPU time per query (ms). A map counts as
//! "worse without learning" when alpha = 0 succeeds less often, or as often with a larger
//! mean ratio.

use amrlab_engine::Rng;
use amrlab_engine::experiment::runner::thread_cpu_s;
use amrlab_engine::grid::{Cell, Selection, read_scen};
use amrlab_engine::plan::astar::AStar;
use amrlab_engine::plan::dmmtql::{Dmmtql, DmmtqlParams};
use amrlab_engine::plan::{GridWorld, Planner};
use rand::SeedableRng;
use std::path::{Path, PathBuf};

const SEEDS: [u64; 3] = [1, 2, 3];

struct Variant {
    name: &'static str,
    params: DmmtqlParams,
}

fn variants() -> Vec<Variant> {
    let full = DmmtqlParams::default();
    let with = |f: &dyn Fn(&mut DmmtqlParams)| {
        let mut p = full.clone();
        f(&mut p);
        p
    };
    vec![
        Variant {
            name: "full",
            params: full.clone(),
        },
        Variant {
            name: "alpha = 0",
            params: with(&|p| p.alpha = 0.0),
        },
        Variant {
            name: "no distance metric",
            params: with(&|p| p.distance_metric = false),
        },
        Variant {
            name: "no virtual target",
            params: with(&|p| p.virtual_target = false),
        },
        Variant {
            name: "beta = 0",
            params: with(&|p| p.beta = 0.0),
        },
        Variant {
            name: "no planning updates",
            params: with(&|p| p.planning_updates = 0),
        },
    ]
}

/// A map with its problems (start, goal).
struct MapSet {
    name: String,
    world: GridWorld,
    problems: Vec<(Cell, Cell)>,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(scen: &Path, extra: Option<(Cell, Cell)>, selection: Selection) -> MapSet {
    let s = read_scen(scen).unwrap_or_else(|e| panic!("{e}"));
    let grid = s.load_map().unwrap_or_else(|e| panic!("{e}"));
    let mut problems: Vec<(Cell, Cell)> = extra.into_iter().collect();
    problems.extend(
        selection
            .indices(s.problems.len())
            .into_iter()
            .map(|i| (s.problems[i].start, s.problems[i].goal))
            .filter(|(a, b)| a != b),
    );
    let name = scen
        .file_name()
        .map(|n| {
            n.to_string_lossy()
                .trim_end_matches(".map.scen")
                .to_string()
        })
        .unwrap_or_default();
    let origin = Cell::new(0, 0);
    MapSet {
        name,
        world: GridWorld::new(grid, origin, origin),
        problems,
    }
}

fn maps() -> Vec<MapSet> {
    let dir = root().join("maps/generalisation");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".map.scen"))
        .collect();
    files.sort();
    let mut sets: Vec<MapSet> = files
        .iter()
        .map(|f| load(f, None, Selection::All))
        .collect();
    // The bundled static maps with their experiments' start and goal.
    sets.push(load(
        &root().join("maps/static-37x29.map.scen"),
        Some((Cell::new(2, 14), Cell::new(34, 14))),
        Selection::Sample(7),
    ));
    sets.push(load(
        &root().join("maps/fig1-20x20.map.scen"),
        Some((Cell::new(1, 18), Cell::new(18, 1))),
        Selection::Sample(7),
    ));
    // At scale: 16 problems spread over every bucket of four Moving AI maps.
    if std::env::args().any(|a| a == "--movingai") {
        for name in ["arena2", "8room_000", "random512-10-0", "Berlin_0_512"] {
            let scen = root().join(format!("maps/movingai/{name}.map.scen"));
            sets.push(load(&scen, None, Selection::Sample(16)));
        }
    }
    sets
}

#[derive(Default, Clone, Copy)]
struct Tally {
    runs: u32,
    solved: u32,
    ratio: f64,
    episodes: f64,
    cpu_s: f64,
}

impl Tally {
    fn success(&self) -> f64 {
        f64::from(self.solved) / f64::from(self.runs.max(1))
    }
    fn mean_ratio(&self) -> Option<f64> {
        (self.solved > 0).then(|| self.ratio / f64::from(self.solved))
    }
    fn add(&mut self, o: &Tally) {
        self.runs += o.runs;
        self.solved += o.solved;
        self.ratio += o.ratio;
        self.episodes += o.episodes;
        self.cpu_s += o.cpu_s;
    }
    fn cells(&self) -> String {
        let ratio = self
            .mean_ratio()
            .map_or_else(|| "-".to_string(), |r| format!("{r:.4}"));
        format!(
            "{ratio} / {:.2} / {:.1} / {:.2}",
            self.success(),
            self.episodes / f64::from(self.runs.max(1)),
            self.cpu_s / f64::from(self.runs.max(1)) * 1e3
        )
    }
}

fn run(set: &mut MapSet, params: &DmmtqlParams, astar: &mut AStar) -> Tally {
    let mut t = Tally::default();
    for &(start, goal) in &set.problems {
        set.world.start = start;
        set.world.goal = goal;
        let w = &set.world;
        let opt = astar
            .distance(&w.transitions, &w.grid, start, goal)
            .expect("every problem is solvable");
        for seed in SEEDS {
            let clock = thread_cpu_s();
            let plan = Dmmtql::new(params.clone()).learn(
                w,
                &mut Rng::seed_from_u64(seed),
                &mut amrlab_engine::plan::keep_learning,
            );
            t.cpu_s += thread_cpu_s() - clock;
            t.runs += 1;
            t.episodes += f64::from(plan.episodes);
            if plan.success {
                t.solved += 1;
                t.ratio += plan.length() / opt;
            }
        }
    }
    t
}

fn main() {
    let variants = variants();
    let mut sets = maps();
    let mut header = String::from("| map | runs |");
    let mut rule = String::from("|---|---|");
    for v in &variants {
        header += &format!(" {} |", v.name);
        rule += "---|";
    }
    println!("Each cell: mean length ratio to A* / success / episodes / CPU ms per query.\n");
    println!("{header}\n{rule}");
    let mut totals = vec![Tally::default(); variants.len()];
    let mut worse_without_learning = 0;
    for set in &mut sets {
        let mut astar = AStar::new(set.world.grid.len());
        let tallies: Vec<Tally> = variants
            .iter()
            .map(|v| run(set, &v.params, &mut astar))
            .collect();
        let (full, inert) = (&tallies[0], &tallies[1]);
        let worse = inert.success() < full.success()
            || (inert.success() == full.success()
                && inert.mean_ratio().unwrap_or(f64::INFINITY)
                    > full.mean_ratio().unwrap_or(f64::INFINITY) + 1e-9);
        worse_without_learning += usize::from(worse);
        let mut row = format!("| {} | {} |", set.name, set.problems.len() * SEEDS.len());
        for (total, t) in totals.iter_mut().zip(&tallies) {
            total.add(t);
            row += &format!(" {} |", t.cells());
        }
        println!("{row}");
    }
    let mut row = format!("| all {} maps | |", sets.len());
    for t in &totals {
        row += &format!(" {} |", t.cells());
    }
    println!("{row}");
    println!(
        "\nalpha = 0 worse or failing on {worse_without_learning} of {} maps",
        sets.len()
    );
}
