//! One planner x run: learn on the grid, walk among the patrols on the grid (dynamic
//! maps), then drive the plan on the experiment's robots with the planner in the loop.

use super::events::{LINK_EVENT_TICKS, Observer, RunEvent, RunOptions};
use super::record::{GridLevel, PlanningRecord, RunRecord};
use super::seeds::{execution_seed, noise_seed, phase_seed, planner_seed};
use super::spec::Experiment;
use crate::Rng;
use crate::exec::{
    ExecCache, Execution, ExecutionOutcome, ExecutionParams, FailureReason, RunSetup, TickRecord,
    execute, start_poses,
};
use crate::plan::dynamic::{self, world_phases};
use crate::plan::{Plan, Planner, TraceStep};
use crate::robot::{Backend, BackendError, Collision, LinkStatus, MotorCommand, Observation, Pose};
use crate::thread_cpu_s;
use rand::SeedableRng;
use std::collections::HashSet;
use std::ops::ControlFlow;
use std::sync::Mutex;

/// What the jobs of one experiment run share.
#[derive(Default)]
pub(crate) struct Shared {
    /// Set once an execution lost the robot link: "<planner> run <k>" (k from 1).
    link_lost: Mutex<Option<String>>,
    /// Warnings already reported.
    warned: Mutex<HashSet<String>>,
    /// What the executions compute alike.
    exec: ExecCache,
}

impl Shared {
    fn warn(&self, obs: &dyn Observer, text: String) {
        let fresh = self
            .warned
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(text.clone());
        if fresh {
            obs.on_event(RunEvent::Warning(text));
        }
    }

    fn lost(&self) -> Option<String> {
        self.link_lost
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    fn set_lost(&self, at: String) {
        self.link_lost
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get_or_insert(at);
    }
}

/// Run `run` (from 1) of planner `planner`; `None` when cancelled before it finished.
pub(crate) fn run_one(
    exp: &Experiment,
    planner: usize,
    run: u32,
    opts: &RunOptions,
    obs: &dyn Observer,
    shared: &Shared,
) -> Option<RunRecord> {
    let cancel = &opts.cancel;
    if cancel.is_cancelled() {
        return None;
    }
    let _polled = cancel.scope();
    let spec = &exp.planners[planner];
    // The streams are keyed by the 0-based index, as they always were: numbering runs
    // from 1 in the outputs changed no result.
    let index = run - 1;
    let seed = planner_seed(exp.seed, &spec.name, index);
    let mut rng = Rng::seed_from_u64(seed);
    let mut p = spec.config.build(opts.trace);
    let mut episode_steps = Vec::new();
    // The observer's share (a console folding the event, a gate waiting for a key) is not
    // the planner's: it is left out of the planning time, so that a run in the console
    // and a headless one time the same learning.
    let mut observer_s = 0.0;
    let t0 = thread_cpu_s();
    let plan = p.learn(&exp.world, &mut rng, &mut |episode| {
        episode_steps.push(episode.steps);
        if opts.episode_events {
            let c0 = thread_cpu_s();
            obs.on_event(RunEvent::Episode {
                planner,
                run,
                episode,
            });
            observer_s += thread_cpu_s() - c0;
        }
        if cancel.is_cancelled() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    let planning_time_s = (thread_cpu_s() - t0 - observer_s).max(0.0);
    if cancel.is_cancelled() {
        return None;
    }
    let phases = world_phases(&exp.obstacles, phase_seed(exp.seed, index));
    let mut trace = Vec::new();
    let level = grid_level(exp, p.as_mut(), &plan, &phases, &mut rng, opts, &mut trace);
    if cancel.is_cancelled() {
        return None;
    }
    let planning = PlanningRecord::measure(&level, planning_time_s, plan.episodes);
    if opts.trace && exp.obstacles.is_empty() {
        trace = p
            .learning_trace()
            .map(<[TraceStep]>::to_vec)
            .unwrap_or_default();
    }
    obs.on_event(RunEvent::PlanReady {
        planner,
        run,
        plan: plan.clone(),
        trace,
    });
    let execution = exp.execution.as_ref().map(|params| {
        let mut rng = Rng::seed_from_u64(execution_seed(exp.seed, &spec.name, index));
        let job = ExecJob {
            exp,
            params,
            planner,
            run,
            plan: &plan,
            phases: &phases,
        };
        job.execute(p.as_mut(), &mut rng, opts, obs, shared)
    });
    if execution
        .as_ref()
        .is_some_and(|e| e.failure == Some(FailureReason::Cancelled))
    {
        return None;
    }
    let record = RunRecord {
        planner,
        seed: exp.seed,
        run,
        learning_seed: seed,
        planning,
        execution,
        path: level.path,
        learned: plan.path.clone(),
        episode_steps,
    };
    obs.on_event(RunEvent::RunFinished {
        record: Box::new(record.clone()),
    });
    Some(record)
}

/// The planning level: on a static map the learned route, on a dynamic map the walk on
/// the grid among the patrols, the planner deciding online (seed sec. 3.4).
fn grid_level(
    exp: &Experiment,
    p: &mut dyn Planner,
    plan: &Plan,
    phases: &[Option<f64>],
    rng: &mut Rng,
    opts: &RunOptions,
    trace: &mut Vec<TraceStep>,
) -> GridLevel {
    if exp.obstacles.is_empty() {
        return GridLevel {
            success: plan.success,
            path: plan.path.clone(),
            collisions: 0,
            failure: plan.failure.clone(),
            decision_time_s: None,
        };
    }
    let cells = dynamic::grid_phases(&exp.obstacles, phases);
    let t0 = thread_cpu_s();
    let o = dynamic::execute(
        p,
        &exp.world,
        plan,
        &exp.obstacles,
        &cells,
        rng,
        opts.trace.then_some(trace),
    );
    let per = (thread_cpu_s() - t0) / o.decisions.len().max(1) as f64;
    GridLevel {
        success: o.success,
        path: o.path,
        collisions: o.collisions,
        failure: o.failure,
        decision_time_s: Some(per),
    }
}

/// The execution of one run.
struct ExecJob<'a> {
    exp: &'a Experiment,
    params: &'a ExecutionParams,
    planner: usize,
    /// From 1.
    run: u32,
    plan: &'a Plan,
    phases: &'a [Option<f64>],
}

impl ExecJob<'_> {
    /// Drive the plan on the experiment's backend. Once an execution lost the robot link
    /// (or could not open it), later ones are not attempted: they fail as skipped.
    fn execute(
        &self,
        planner: &mut dyn Planner,
        rng: &mut Rng,
        opts: &RunOptions,
        obs: &dyn Observer,
        shared: &Shared,
    ) -> ExecutionOutcome {
        let exp = self.exp;
        let here = || format!("{} run {}", exp.planners[self.planner].name, self.run);
        if let Some(at) = shared.lost() {
            return ExecutionOutcome::not_run(FailureReason::Skipped(format!(
                "the robot link was lost in {at}"
            )));
        }
        let patrols = exp.patrol_lines(self.params);
        let world = exp.exec_world(&patrols);
        // The AMR's own drive train (`[[robot.car_drive]]` car 0, where identified).
        let amr_drive = exp.robot.drive_of(0);
        let job = Execution {
            world,
            grid_world: &exp.world,
            plan: self.plan,
            params: self.params,
            drive: &amr_drive,
            controller: exp.controller.as_ref(),
            cache: &shared.exec,
        };
        if let Some(why) = job.without_plan() {
            return ExecutionOutcome::not_run(why);
        }
        let route = job.start_route();
        let start = start_poses(&route, &world, self.params, self.phases);
        let backend_kind = exp.robot.backend();
        let opened = backend_kind.open(&RunSetup {
            world: &world,
            params: self.params,
            start: &start,
            seed: noise_seed(exp.seed, self.run - 1),
            tracking: &exp.tracking,
        });
        let mut opened = match opened {
            Ok(o) => o,
            Err(e) => {
                shared.set_lost(here());
                obs.on_event(RunEvent::Link(LinkStatus {
                    name: backend_kind.label(),
                    connected: false,
                    round_trip_ms: None,
                    frames_dropped: 0,
                    cars: Vec::new(),
                }));
                return ExecutionOutcome::not_run(FailureReason::Skipped(format!(
                    "cannot open the {} backend: {e}",
                    backend_kind.label()
                )));
            }
        };
        for w in opened.warnings.drain(..) {
            shared.warn(obs, w);
        }
        let backend = opened.backend.as_mut();
        obs.on_event(RunEvent::Link(backend.status()));
        let (p, r) = (self.planner, self.run);
        let mut on_tick = |tick: &TickRecord| {
            obs.on_event(RunEvent::Tick {
                planner: p,
                run: r,
                tick: tick.clone(),
            })
        };
        let tick_events: Option<&mut dyn FnMut(&TickRecord)> = if opts.tick_events {
            Some(&mut on_tick)
        } else {
            None
        };
        let cancel = &opts.cancel;
        let mut out = execute(
            &job,
            planner,
            rng,
            &mut LinkEvents {
                inner: backend,
                obs,
                advances: 0,
            },
            &|| cancel.is_cancelled(),
            tick_events,
        );
        backend.stop_all();
        out.tracking = backend.tracking();
        obs.on_event(RunEvent::Link(backend.status()));
        if out
            .failure
            .as_ref()
            .is_some_and(FailureReason::is_link_lost)
        {
            shared.set_lost(here());
        }
        out
    }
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
        if self.advances.is_multiple_of(LINK_EVENT_TICKS) {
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
    fn latency_s(&self) -> f64 {
        self.inner.latency_s()
    }
    fn collisions(&self) -> Option<&[Collision]> {
        self.inner.collisions()
    }
    fn place(&mut self, poses: &[Pose]) -> Result<(), BackendError> {
        self.inner.place(poses)
    }
    fn tracking(&self) -> Option<crate::robot::TrackingStats> {
        self.inner.tracking()
    }
}
