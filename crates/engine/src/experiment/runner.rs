//! Runs every planner x run of an experiment and reports [`RunEvent`]s to an observer.
//! The runner knows nothing of screens: the headless reporters and the console consume the
//! same events, so a scripted and an interactive run cannot disagree.

use super::job::{self, Shared};
use super::results::{Results, RunRecord, aggregate};
use super::spec::Experiment;
use rayon::prelude::*;

pub use super::events::{Cancel, LINK_EVENT_TICKS, Observer, Quiet, RunEvent, RunOptions};
pub use crate::thread_cpu_s;

/// One planner x run of an experiment (a sweep's jobs come from several experiments,
/// one per seed).
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    pub exp: &'a Experiment,
    pub planner: usize,
    pub run: u32,
}

/// Run the experiment and aggregate. A cancelled run returns the runs that finished,
/// with `complete` false.
pub fn run(exp: &Experiment, opts: &RunOptions, obs: &dyn Observer) -> Results {
    obs.on_event(RunEvent::Started {
        planners: exp.planners.iter().map(|p| p.name.clone()).collect(),
        runs: exp.runs,
    });
    let jobs: Vec<Job> = (0..exp.planners.len())
        .flat_map(|planner| (1..=exp.runs).map(move |run| Job { exp, planner, run }))
        .collect();
    let records = run_jobs(&jobs, opts, obs, &|_, _| {})
        .into_iter()
        .map(|(_, r)| r)
        .collect();
    let complete = !opts.cancel.is_cancelled();
    let results = aggregate(exp, records, complete);
    obs.on_event(RunEvent::Finished);
    results
}

/// Run `jobs` (on the robots of the first job's experiment) and return the records of
/// those that finished, each with its job's index: all of them unless cancelled. `done`
/// hears of each record as its job finishes, on the worker thread (a run log appends it).
pub fn run_jobs(
    jobs: &[Job],
    opts: &RunOptions,
    obs: &dyn Observer,
    done: &(dyn Fn(&Job, &RunRecord) + Sync),
) -> Vec<(usize, RunRecord)> {
    let Some(first) = jobs.first() else {
        return Vec::new();
    };
    let backend = first.exp.robot.backend();
    let exclusive = backend.exclusive();
    if exclusive && first.exp.execution.is_some() {
        backend.arm_emergency_stop();
    }
    // More threads than jobs would only idle (and each costs a stack).
    let threads = if exclusive {
        1
    } else {
        opts.threads.clamp(1, jobs.len())
    };
    let shared = Shared::default();
    let one = |(i, j): (usize, &Job)| {
        let record = job::run_one(j.exp, j.planner, j.run, opts, obs, &shared)?;
        done(j, &record);
        Some((i, record))
    };
    if threads == 1 {
        return jobs.iter().enumerate().filter_map(one).collect();
    }
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(|| jobs.par_iter().enumerate().filter_map(one).collect()),
        Err(_) => jobs.iter().enumerate().filter_map(one).collect(),
    }
}
