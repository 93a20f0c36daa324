//! Runs every planner x run of an experiment and reports [`RunEvent`]s to an observer.
//! The runner knows nothing of screens: the headless reporters and the console consume the
//! same events, so a scripted and an interactive run cannot disagree.

use super::execute::{ExecWorld, TickRecord, execute};
use super::metrics::{
    ExecutionImprovement, ExecutionRecord, ExecutionSummary, PlanningImprovement, PlanningRecord,
    PlanningSummary,
};
use super::spec::Experiment;
use crate::Rng;
use crate::grid::{Cell, path_length, path_turns};
use crate::plan::dynamic;
use crate::plan::{Episode, Plan, TraceStep};
use crate::robot::{Backend, BackendError, Collision, LinkStatus, MotorCommand, Observation, Pose};
use rand::SeedableRng;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Mutex;

/// What the runner tells its observers, in order per (planner, run).
#[derive(Debug, Clone)]
pub enum RunEvent {
    Started {
        planners: Vec<String>,
        runs: u32,
    },
    Episode {
        planner: usize,
        run: u32,
        episode: Episode,
    },
    /// The plan of `learn`; on a dynamic map `RunFinished`'s record holds the cells
    /// walked. `trace` is filled only with [`RunOptions::trace`].
    PlanReady {
        planner: usize,
        run: u32,
        plan: Plan,
        trace: Vec<TraceStep>,
    },
    /// One control tick of the execution (only with [`RunOptions::tick_events`]).
    Tick {
        planner: usize,
        run: u32,
        tick: TickRecord,
    },
    /// The state of the robot link of the execution in progress: sent after the backend
    /// opened (or failed to), every [`LINK_EVENT_TICKS`] control ticks, and at the end of
    /// the execution. The console's status bar shows it.
    Link(LinkStatus),
    RunFinished {
        record: RunRecord,
    },
    Finished,
}

/// Control ticks between two [`RunEvent::Link`] events (1 s at the default 20 Hz).
pub const LINK_EVENT_TICKS: u64 = 20;

/// Receives events, possibly from several worker threads at once.
pub trait Observer: Sync {
    fn on_event(&self, event: RunEvent);
}

/// An observer that ignores everything.
pub struct Quiet;

impl Observer for Quiet {
    fn on_event(&self, _: RunEvent) {}
}

#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads; 1 runs the jobs in order on the calling thread.
    pub threads: usize,
    /// Send an `Episode` event per learning episode (the console's learning curve).
    pub episode_events: bool,
    /// Record per-step traces (modes, distortions, virtual targets) for `PlanReady`.
    pub trace: bool,
    /// Send a `Tick` event per control tick of the execution (`--trace`, the console).
    pub tick_events: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            episode_events: false,
            trace: false,
            tick_events: false,
        }
    }
}

/// One planner x run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRecord {
    pub planner: usize,
    pub run: u32,
    /// The seed of this run's generator, derived from the experiment seed.
    pub seed: u64,
    pub planning: PlanningRecord,
    /// Present when the experiment executes its plans and planning succeeded.
    pub execution: Option<ExecutionRecord>,
    #[serde(skip)]
    pub path: Vec<Cell>,
}

/// Per-planner aggregates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannerResult {
    pub name: String,
    pub kind: String,
    pub planning: PlanningSummary,
    /// Improvement % against the reference planner (seed Tables 7, 9, 14, 16).
    pub improvement_pct: PlanningImprovement,
    /// Present when the experiment executes its plans (seed Tables 6, 8, 10, 13, 15, 17).
    pub execution: Option<ExecutionResult>,
}

/// Per-planner aggregates of the execution level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExecutionResult {
    #[serde(flatten)]
    pub summary: ExecutionSummary,
    pub improvement_pct: ExecutionImprovement,
}

/// Everything a run produces; every reporter formats this one struct.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Results {
    pub experiment: String,
    pub seed: u64,
    pub runs: u32,
    pub reference: String,
    /// A* optimum from start to goal, in cells.
    pub optimal_length: f64,
    /// Whether the map has dynamic obstacles (adds the collision rate to the tables).
    pub dynamic: bool,
    /// Backend seconds per wall second over all executions (the simulator's speed-up).
    pub execution_time_per_wall_time: Option<f64>,
    pub planners: Vec<PlannerResult>,
    pub records: Vec<RunRecord>,
}

/// SplitMix64 finaliser: a well-mixed, portable hash of the run's coordinates.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of run `run` of planner `planner`: a pure function of the three numbers, so
/// results do not depend on thread count or scheduling.
pub fn run_seed(seed: u64, planner: usize, run: u32) -> u64 {
    mix(mix(mix(seed) ^ planner as u64) ^ u64::from(run))
}

/// CPU time of the calling thread, in seconds. Planning time is CPU time so that parallel
/// runs on a loaded machine do not inflate each other.
pub fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes only into the timespec we pass it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// The generator of the world's own randomness in run `run` (patrol start phases): one per
/// run, shared by all planners, so that run k of every planner meets the same patrols.
pub fn world_seed(seed: u64, run: u32) -> u64 {
    run_seed(seed, usize::MAX, run)
}

/// Set once an execution lost the robot link: "<planner> run <k>" (k from 1).
type LinkLoss = Mutex<Option<String>>;

fn run_one(
    exp: &Experiment,
    planner: usize,
    run: u32,
    opts: &RunOptions,
    obs: &dyn Observer,
    lost: &LinkLoss,
) -> RunRecord {
    let seed = run_seed(exp.seed, planner, run);
    let mut rng = Rng::seed_from_u64(seed);
    let mut p = exp.planners[planner].config.build(opts.trace);
    let episode_events = opts.episode_events;
    let t0 = thread_cpu_s();
    let plan = p.learn(&exp.world, &mut rng, &mut |episode| {
        if episode_events {
            obs.on_event(RunEvent::Episode {
                planner,
                run,
                episode,
            });
        }
    });
    let mut trace = Vec::new();
    // On a dynamic map the planner also decides online among the patrols (seed sec. 3.4):
    // that CPU time is part of its planning time, and the cells walked are its path.
    let outcome = (!exp.obstacles.is_empty()).then(|| {
        let phases = dynamic::draw_phases(
            &exp.obstacles,
            &mut Rng::seed_from_u64(world_seed(exp.seed, run)),
        );
        dynamic::execute(
            p.as_mut(),
            &exp.world,
            &plan,
            &exp.obstacles,
            &phases,
            &mut rng,
            opts.trace.then_some(&mut trace),
        )
    });
    let planning_time_s = thread_cpu_s() - t0;
    if opts.trace && outcome.is_none() {
        trace = p
            .learning_trace()
            .map(<[TraceStep]>::to_vec)
            .unwrap_or_default();
    }
    let (success, path, collisions, failure) = match outcome {
        Some(o) => (o.success, o.path, o.collisions, o.failure),
        None => (plan.success, plan.path.clone(), 0, plan.failure.clone()),
    };
    // Waits repeat a cell; they are neither distance nor a turn.
    let mut moved = path.clone();
    moved.dedup();
    let planning = PlanningRecord {
        success,
        path_length: path_length(&moved),
        planning_time_s,
        episodes: plan.episodes,
        turns: path_turns(&moved),
        collisions,
        failure,
    };
    // The robots drive the planned route. On a dynamic map the cells walked on the grid
    // dodged the grid's patrols at grid times, which are not the moving robots' times: the
    // live patrols are the collision cone's business (seed sec. 4.5), as in the seed's lab.
    let mut route = plan.path.clone();
    route.dedup();
    obs.on_event(RunEvent::PlanReady {
        planner,
        run,
        plan,
        trace,
    });
    let execution = match &exp.execution {
        Some(params) if success => Some(execute_run(
            exp, params, planner, run, seed, &route, opts, obs, lost,
        )),
        _ => None,
    };
    let record = RunRecord {
        planner,
        run,
        seed,
        execution,
        planning,
        path,
    };
    obs.on_event(RunEvent::RunFinished {
        record: record.clone(),
    });
    record
}

/// A backend that reports its link status every [`LINK_EVENT_TICKS`] advances.
struct LinkEvents<'a> {
    inner: &'a mut dyn Backend,
    obs: &'a dyn Observer,
    advances: u64,
}

impl Backend for LinkEvents<'_> {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        self.inner.observe()
    }
    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        self.inner.command(cmds)
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        let r = self.inner.advance(dt_s);
        self.advances += 1;
        if self.advances % LINK_EVENT_TICKS == 0 {
            self.obs.on_event(RunEvent::Link(self.inner.status()));
        }
        r
    }
    fn stop_all(&mut self) {
        self.inner.stop_all()
    }
    fn status(&self) -> LinkStatus {
        self.inner.status()
    }
    fn collisions(&self) -> Option<&[Collision]> {
        self.inner.collisions()
    }
    fn place(&mut self, poses: &[Pose]) -> Result<(), BackendError> {
        self.inner.place(poses)
    }
}

/// The execution level of one run: the planned cells driven on the experiment's backend.
/// Once an execution lost the robot link (or could not open it), later ones are not
/// attempted: they are recorded as failed with a `skipped:` reason.
#[allow(clippy::too_many_arguments)]
fn execute_run(
    exp: &Experiment,
    params: &super::execute::ExecutionParams,
    planner: usize,
    run: u32,
    seed: u64,
    path: &[Cell],
    opts: &RunOptions,
    obs: &dyn Observer,
    lost: &LinkLoss,
) -> ExecutionRecord {
    if let Some(at) = lost.lock().unwrap_or_else(|p| p.into_inner()).as_ref() {
        return ExecutionRecord::not_executed(format!("skipped: the robot link was lost in {at}"));
    }
    let here = || format!("{} run {}", exp.planners[planner].name, run + 1);
    let patrols = exp.patrol_lines();
    let world = ExecWorld {
        grid: &exp.world.grid,
        cell_size_m: exp.cell_size_m,
        patrols: &patrols,
    };
    // A stream of its own, so the execution's noise does not shift with the planner's draws.
    let exec_seed = seed ^ 0x5EED;
    // Every planner of run k meets the patrols at the same start phases.
    let phases = super::execute::draw_patrol_phases(world_seed(exp.seed, run), patrols.len());
    let mut backend = match exp.robot.open(path, &world, params, exec_seed, &phases) {
        Ok(b) => b,
        Err(e) => {
            *lost.lock().unwrap_or_else(|p| p.into_inner()) = Some(here());
            obs.on_event(RunEvent::Link(LinkStatus {
                name: match (&exp.robot.backend, &exp.robot.port) {
                    (super::backend::BackendKind::Microbit, Some(p)) => {
                        format!("microbit {}", p.display())
                    }
                    (kind, _) => kind.as_str().to_string(),
                },
                connected: false,
                round_trip_ms: None,
                frames_dropped: 0,
            }));
            return ExecutionRecord::not_executed(format!(
                "cannot open the {} backend: {e}",
                exp.robot.backend.as_str()
            ));
        }
    };
    obs.on_event(RunEvent::Link(backend.status()));
    let mut on_tick = |tick: &TickRecord| {
        obs.on_event(RunEvent::Tick {
            planner,
            run,
            tick: tick.clone(),
        })
    };
    let trace: Option<&mut dyn FnMut(&TickRecord)> = if opts.tick_events {
        Some(&mut on_tick)
    } else {
        None
    };
    let out = execute(
        path,
        &world,
        &mut LinkEvents {
            inner: backend.as_mut(),
            obs,
            advances: 0,
        },
        params,
        trace,
    );
    backend.stop_all();
    obs.on_event(RunEvent::Link(backend.status()));
    if out.failure.as_ref().is_some_and(|f| f.is_link_lost()) {
        *lost.lock().unwrap_or_else(|p| p.into_inner()) = Some(here());
    }
    ExecutionRecord::from(out)
}

/// Run the experiment (its `runs`, or `runs_override`) and aggregate.
pub fn run(exp: &Experiment, opts: &RunOptions, obs: &dyn Observer) -> Results {
    obs.on_event(RunEvent::Started {
        planners: exp.planners.iter().map(|p| p.name.clone()).collect(),
        runs: exp.runs,
    });
    let jobs: Vec<(usize, u32)> = (0..exp.planners.len())
        .flat_map(|p| (0..exp.runs).map(move |r| (p, r)))
        .collect();
    let lost = LinkLoss::default();
    let lost = &lost;
    let records: Vec<RunRecord> = if opts.threads <= 1 {
        jobs.iter()
            .map(|&(p, r)| run_one(exp, p, r, opts, obs, lost))
            .collect()
    } else {
        match rayon::ThreadPoolBuilder::new()
            .num_threads(opts.threads)
            .build()
        {
            Ok(pool) => pool.install(|| {
                jobs.par_iter()
                    .map(|&(p, r)| run_one(exp, p, r, opts, obs, lost))
                    .collect()
            }),
            Err(_) => jobs
                .iter()
                .map(|&(p, r)| run_one(exp, p, r, opts, obs, lost))
                .collect(),
        }
    };
    let results = aggregate(exp, records);
    obs.on_event(RunEvent::Finished);
    results
}

/// Fold per-run records into per-planner summaries (also used by the console as runs
/// finish, so its live table and the final report are computed the same way).
pub fn aggregate(exp: &Experiment, records: Vec<RunRecord>) -> Results {
    let summaries: Vec<PlanningSummary> = (0..exp.planners.len())
        .map(|i| {
            let mine: Vec<&PlanningRecord> = records
                .iter()
                .filter(|r| r.planner == i)
                .map(|r| &r.planning)
                .collect();
            PlanningSummary::of(&mine)
        })
        .collect();
    let reference = &summaries[exp.reference];
    let executions: Option<Vec<ExecutionSummary>> = exp.execution.as_ref().map(|_| {
        (0..exp.planners.len())
            .map(|i| {
                let mine: Vec<&ExecutionRecord> = records
                    .iter()
                    .filter(|r| r.planner == i)
                    .filter_map(|r| r.execution.as_ref())
                    .collect();
                ExecutionSummary::of(&mine)
            })
            .collect()
    });
    let planners = exp
        .planners
        .iter()
        .zip(&summaries)
        .enumerate()
        .map(|(i, (spec, s))| PlannerResult {
            name: spec.name.clone(),
            kind: spec.config.kind().to_string(),
            planning: s.clone(),
            improvement_pct: PlanningImprovement::of(s, reference),
            execution: executions.as_ref().map(|e| ExecutionResult {
                summary: e[i].clone(),
                improvement_pct: ExecutionImprovement::of(&e[i], &e[exp.reference]),
            }),
        })
        .collect();
    Results {
        experiment: exp.name.clone(),
        seed: exp.seed,
        runs: exp.runs,
        reference: exp.planners[exp.reference].name.clone(),
        optimal_length: exp.optimal_length,
        dynamic: !exp.obstacles.is_empty(),
        execution_time_per_wall_time: {
            let (sim, wall) = records
                .iter()
                .filter_map(|r| r.execution.as_ref())
                .fold((0.0, 0.0), |(s, w), e| {
                    (s + e.time_taken_s, w + e.wall_time_s)
                });
            (wall > 0.0).then(|| sim / wall)
        },
        planners,
        records,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_seeds_differ_and_are_stable() {
        assert_eq!(run_seed(1, 0, 0), run_seed(1, 0, 0));
        assert_ne!(run_seed(1, 0, 1), run_seed(1, 1, 0));
        assert_ne!(run_seed(1, 0, 0), run_seed(2, 0, 0));
        // SplitMix64's published first output for state 0.
        assert_eq!(mix(0), 0xE220_A839_7B1D_CDAF);
        // Pinned: a change here changes every published result.
        assert_eq!(run_seed(1, 0, 0), 12_793_040_940_332_582_595);
    }

    #[test]
    fn executions_after_a_lost_link_are_skipped_and_planning_is_kept() {
        let mut exp =
            super::super::spec::load(std::path::Path::new("experiments/paper-static.toml"))
                .expect("paper-static");
        exp.runs = 2;
        exp.robot.backend = super::super::backend::BackendKind::Microbit;
        exp.robot.port = Some("/nonexistent/amrlab-no-relay".into());
        let opts = RunOptions {
            threads: 1,
            ..RunOptions::default()
        };
        let res = run(&exp, &opts, &Quiet);
        let why: Vec<&str> = res
            .records
            .iter()
            .map(|r| r.execution.as_ref().unwrap().failure.as_deref().unwrap())
            .collect();
        assert!(
            why[0].starts_with("cannot open the microbit backend: "),
            "{}",
            why[0]
        );
        for w in &why[1..] {
            assert_eq!(*w, "skipped: the robot link was lost in QL run 1");
        }
        assert!(res.records.iter().all(|r| r.planning.success));
    }

    #[test]
    fn cpu_clock_advances() {
        let t0 = thread_cpu_s();
        let mut x = 0u64;
        for i in 0..2_000_000u64 {
            x = x.wrapping_mul(31).wrapping_add(i);
        }
        std::hint::black_box(x);
        assert!(thread_cpu_s() > t0);
    }
}
