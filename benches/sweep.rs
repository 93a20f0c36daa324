//! The runner's speed-up from rayon: one experiment (`experiments/fig1.toml`, 16 runs of
//! QL and A*, planning only) on 1 and on 2 worker threads, in the same run. The records
//! are identical whatever the thread count (tests/cli_run.rs); only the wall time may
//! differ. `cargo bench --bench sweep`; the ratio of the two medians is the speed-up
//! (benches/README.md).

use amrlab_engine::experiment::runner::{Quiet, RunOptions, run};
use amrlab_engine::experiment::spec;
use std::path::Path;

fn main() {
    divan::main();
}

#[divan::bench(args = [1, 2], sample_count = 30, sample_size = 1)]
fn fig1_16_runs(bencher: divan::Bencher, threads: usize) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig1.toml");
    let mut exp = spec::load(&path).expect("the bundled experiment loads");
    exp.runs = 16;
    let opts = RunOptions {
        threads,
        ..RunOptions::default()
    };
    bencher.bench_local(|| divan::black_box(run(&exp, &opts, &Quiet)));
}
