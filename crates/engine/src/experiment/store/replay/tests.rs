use super::*;
use crate::experiment::runner::{self, Job, Quiet, RunOptions};
use crate::experiment::spec;
use crate::experiment::sweep::with_seed;
use std::path::Path;

fn paper_dynamic(runs: u32) -> Experiment {
    let mut e = spec::load(&crate::repo_file("experiments/paper-dynamic.toml")).expect("loads");
    e.runs = runs;
    e
}

/// Record the jobs of `exps` (every planner x run of each) into `dir` on `threads`.
fn record(dir: &Path, exps: &[Experiment], threads: usize, resume: bool) -> Vec<RunRecord> {
    let rec = Recorder::open(dir, ReplayHeader::of(&exps[0], "f"), resume).unwrap();
    let jobs: Vec<Job> = exps
        .iter()
        .flat_map(|exp| {
            (0..exp.planners.len())
                .flat_map(move |planner| (1..=exp.runs).map(move |run| Job { exp, planner, run }))
        })
        .collect();
    let opts = RunOptions {
        threads,
        tick_events: true,
        ..RunOptions::default()
    };
    let obs = rec.observer(&Quiet);
    runner::run_jobs(&jobs, &opts, &obs, &|job, r| {
        rec.append(job.exp.seed, r).unwrap();
    })
    .into_iter()
    .map(|(_, r)| r)
    .collect()
}

#[test]
fn every_tick_of_every_run_is_recorded_whatever_the_thread_count() {
    let exps: Vec<Experiment> = [1, 2].map(|s| with_seed(&paper_dynamic(2), s)).to_vec();
    let one = tempfile::tempdir().unwrap();
    let records = record(one.path(), &exps, 1, false);
    let many = tempfile::tempdir().unwrap();
    record(many.path(), &exps, 3, false);
    let canonical = |d: &Path| {
        let rec = Recorder::open(d, ReplayHeader::of(&exps[0], "f"), true).unwrap();
        rec.canonical().unwrap().1
    };
    // Two seeds' runs interleave on three threads: each line still holds its own ticks.
    assert_eq!(canonical(one.path()), canonical(many.path()));

    let replay = read(one.path()).unwrap();
    assert_eq!(replay.seeds(), vec![1, 2]);
    assert_eq!(replay.runs.len(), 8);
    assert_eq!(replay.header.grid().width(), exps[0].world.grid.width());
    // The jobs of seed 1 come first.
    let seed_1 = &records[..4];
    for r in replay.runs.iter().filter(|r| r.seed == 1) {
        let rec = seed_1
            .iter()
            .find(|x| x.planner == r.planner && x.run == r.run)
            .unwrap();
        let e = rec.execution.as_ref().unwrap();
        assert_eq!(r.ticks.len() as u64, e.ticks, "one tick a control tick");
        assert_eq!(r.ticks[0].poses.len(), 1 + exps[0].obstacles.len());
        assert!(r.ticks.windows(2).all(|w| w[0].time_s < w[1].time_s));
        // The AMR's recorded positions are its travelled path: each within a tick's drive
        // of the one before (under a cell), ending where the results say.
        let amr: Vec<(f64, f64)> = r
            .ticks
            .iter()
            .map(|t| (t.poses[0].x_m, t.poses[0].y_m))
            .collect();
        let steps: Vec<f64> = amr
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .collect();
        assert!(steps.iter().all(|&s| s < 0.05), "{steps:?}");
        let [x, y] = *e.trajectory_m.last().unwrap();
        assert_eq!(
            amr.last(),
            Some(&((x * 1e3).round() / 1e3, (y * 1e3).round() / 1e3))
        );
        assert_eq!(r.outcome.execution_success, Some(e.success));
        assert_eq!(r.modes_at(0).map(|m| m.0), Some("follow"));
        assert_eq!(r.learned.first(), Some(&exps[0].world.start));
        assert_eq!(r.walked, rec.path);
    }
}

#[test]
fn a_torn_line_is_dropped_and_a_run_recorded_again_keeps_its_last_line() {
    let exp = paper_dynamic(1);
    let dir = tempfile::tempdir().unwrap();
    let records = record(dir.path(), std::slice::from_ref(&exp), 1, false);
    let path = dir.path().join(REPLAY_FILE);
    let whole = std::fs::read(&path).unwrap();
    // A crash in the middle of a third append.
    std::fs::write(&path, [&whole[..], b"{\"seed\":1,\"plan"].concat()).unwrap();
    let rec = Recorder::open(dir.path(), ReplayHeader::of(&exp, "f"), true).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        whole,
        "cut back to its whole lines"
    );
    // QL run 1 again, as a resume after a kill between the two appends would.
    let mut again = records[0].clone();
    again.planning.episodes += 1;
    rec.append(1, &again).unwrap();
    let replay = read(dir.path()).unwrap();
    assert_eq!(replay.runs.len(), 2);
    assert_eq!(replay.runs[0].outcome.episodes, again.planning.episodes);
    // Another world (here: another fingerprint) starts the file afresh.
    Recorder::open(dir.path(), ReplayHeader::of(&exp, "g"), true).unwrap();
    assert!(read(dir.path()).unwrap().runs.is_empty());
}

#[test]
fn shards_merge_into_the_single_run_file() {
    let exp = paper_dynamic(2);
    let whole = tempfile::tempdir().unwrap();
    record(whole.path(), std::slice::from_ref(&exp), 1, false);
    let single = Recorder::open(whole.path(), ReplayHeader::of(&exp, "f"), true)
        .unwrap()
        .canonical()
        .unwrap();
    // Two shards: run 1 in one, run 2 in the other.
    let shards: Vec<tempfile::TempDir> = (0..2).map(|_| tempfile::tempdir().unwrap()).collect();
    for (k, d) in shards.iter().enumerate() {
        let rec = Recorder::open(d.path(), ReplayHeader::of(&exp, "f"), false).unwrap();
        let jobs: Vec<Job> = (0..exp.planners.len())
            .map(|planner| Job {
                exp: &exp,
                planner,
                run: k as u32 + 1,
            })
            .collect();
        let opts = RunOptions {
            threads: 1,
            tick_events: true,
            ..RunOptions::default()
        };
        let obs = rec.observer(&Quiet);
        runner::run_jobs(&jobs, &opts, &obs, &|job, r| {
            rec.append(job.exp.seed, r).unwrap();
        });
    }
    let dirs: Vec<PathBuf> = shards
        .iter()
        .rev()
        .map(|d| d.path().to_path_buf())
        .collect();
    assert_eq!(merge(&dirs).unwrap(), Some(single));
    assert_eq!(merge(&[PathBuf::from("/nonexistent")]).unwrap(), None);
}

#[test]
fn the_header_keeps_the_world() {
    let exp = paper_dynamic(1);
    let h = ReplayHeader::of(&exp, "f");
    assert_eq!(
        h.grid(),
        exp.world
            .grid
            .clone()
            .with_corner_rule(h.grid().corner_rule())
    );
    assert_eq!(h.patrols.len(), exp.obstacles.len());
    assert_eq!(h.kinds, vec!["ql", "doql"]);
}
