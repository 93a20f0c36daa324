//! Full A* check of the bundled Moving AI scenarios (every problem of every file):
//! `cargo run --release --example scen_check [FILE.scen ...]`. Exits 1 on any mismatch.

use amrlab_engine::experiment::scen::{ScenOptions, ScenPlanner, run_scenario};
use std::path::PathBuf;
use std::time::Instant;

const BUNDLED: [&str; 5] = [
    "maps/movingai/arena.map.scen",
    "maps/movingai/arena2.map.scen",
    "maps/movingai/8room_000.map.scen",
    "maps/movingai/random512-10-0.map.scen",
    "maps/movingai/Berlin_0_512.map.scen",
];

fn main() {
    let mut files: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    if files.is_empty() {
        files = BUNDLED.iter().map(PathBuf::from).collect();
    }
    let mut bad = false;
    for f in &files {
        let clock = Instant::now();
        match run_scenario(f, &ScenOptions::new(ScenPlanner::astar()), &mut |_, _| {}) {
            Ok(r) => {
                print!("{}", r.table());
                println!("total wall time: {:.2} s\n", clock.elapsed().as_secs_f64());
                bad |= r.mismatches > 0 || r.solved != r.problems;
            }
            Err(e) => {
                eprintln!("error: {e}");
                bad = true;
            }
        }
    }
    std::process::exit(i32::from(bad));
}
