//! The execution loop (seed sec. 4, 4.4-4.5): one control tick after another on any
//! [`Backend`], at the control rate of `[execution]`, wiring the roles and nothing else:
//!
//! observe -> meter and end checks -> predict -> patrols -> planner online -> recovery ->
//! local controller -> command -> advance.
//!
//! Metrics (seed sec. 4, Eq. 5): time taken on the backend's clock; distance travelled =
//! sum of the Euclidean steps between the AMR positions observed at successive ticks, in
//! metres and in image pixels (the seed's "units": `px_per_cell` per cell); deviation = the
//! distance from the AMR's centre to the planned polyline (cell centres) at every tick,
//! mean and max; clearance = the gap between the AMR's disc and an obstacle's disc.
//! Success = target area reached, no collision of the AMR, within the time limit.

use super::cache::ExecCache;
use super::collide::pose_collision;
use super::latency::{Cadence, CommandLog, LagParams};
use super::meter::Meter;
use super::online::{Change, Online};
use super::outcome::{ExecutionOutcome, FailureReason, TickRecord};
use super::params::ExecutionParams;
use super::patrols::Patrols;
use super::recovery::{Directive, Recovery, RecoveryState, View};
use super::world::ExecWorld;
use crate::Rng;
use crate::control::follow::target_reached;
use crate::control::monitor::Monitor;
use crate::control::registry::ControllerConfig;
use crate::control::route::Route;
use crate::control::{ControlInput, ControlOutput, ControllerSetup, LocalController};
use crate::grid::Cell;
use crate::plan::{GridWorld, Plan, Planner};
use crate::predict::{Prediction, PredictionKind, Trails, VelocityEstimator};
use crate::robot::kinematics::DriveParams;
use crate::robot::{Backend, Contact, MotorCommand, Observation, Pose};
use nalgebra::Vector2;
use std::time::Instant;

/// What one execution drives: the plan of a run, in its world, with its controller.
#[derive(Clone, Copy)]
pub struct Execution<'a> {
    /// The continuous world: the grid, the cell size, the patrols (robots 1..).
    pub world: ExecWorld<'a>,
    /// The grid world the planner learned on (its online decisions use it).
    pub grid_world: &'a GridWorld,
    pub plan: &'a Plan,
    pub params: &'a ExecutionParams,
    /// The AMR's drive train (`[robot.drive]`).
    pub drive: &'a DriveParams,
    /// The AMR's local controller (`[execution.controller]`).
    pub controller: &'a dyn ControllerConfig,
    /// What the executions of its experiment share (the first route's image and more).
    pub cache: &'a ExecCache,
}

impl Execution<'_> {
    /// Why there is nothing to drive, if so: planning gave no route to the goal.
    pub fn without_plan(&self) -> Option<FailureReason> {
        let reached = self.plan.success && self.plan.path.last() == Some(&self.grid_world.goal);
        (!reached).then(|| {
            FailureReason::NoPlan(
                self.plan
                    .failure
                    .clone()
                    .unwrap_or_else(|| "planning did not reach the goal".into()),
            )
        })
    }

    /// The route the AMR starts on: the plan's cells without repeats (waits).
    pub fn start_route(&self) -> Vec<Cell> {
        let mut route = self.plan.path.clone();
        route.dedup();
        route
    }
}

/// Execute `job.plan` on `backend` with `planner` in the loop (its online decisions draw
/// from `rng`), calling `on_tick` after every tick. The backend's robot 0 is the AMR and
/// robots 1.. are the patrols in order. Stops when `cancelled()` says so. Always stops the
/// motors before returning. Fails (never panics) without a plan, on a collision of the
/// AMR, the time limit, a planner that gives up, or a backend error.
pub fn execute(
    job: &Execution<'_>,
    planner: &mut dyn Planner,
    rng: &mut Rng,
    backend: &mut dyn Backend,
    cancelled: &dyn Fn() -> bool,
    mut on_tick: Option<&mut dyn FnMut(&TickRecord)>,
) -> ExecutionOutcome {
    let wall = Instant::now();
    if let Some(why) = job.without_plan() {
        return ExecutionOutcome::not_run(why);
    }
    let mut l = Loop::new(job);
    let dt = 1.0 / job.params.control_rate_hz;
    let failure = loop {
        if cancelled() {
            break Some(FailureReason::Cancelled);
        }
        let obs = match backend.observe() {
            Ok(o) if o.poses.len() >= l.robots => o,
            Ok(o) => {
                break Some(FailureReason::Backend {
                    message: format!("{} robots observed, {} needed", o.poses.len(), l.robots),
                    link_lost: false,
                });
            }
            Err(e) => break Some(FailureReason::backend(&e)),
        };
        if let Some(end) = l.observe(&obs, backend) {
            break end;
        }
        let latency = backend.latency_s();
        let ahead = match l.ahead(&obs, latency) {
            Ok(a) => a,
            Err(f) => break Some(f),
        };
        let prediction = l.predict(obs.time_s, &ahead);
        let mut commands = Vec::with_capacity(l.robots);
        commands.push(MotorCommand {
            robot: 0,
            left: 0,
            right: 0,
        });
        let mut errors = Vec::with_capacity(l.robots);
        errors.push(None);
        l.patrols.step(&ahead, &mut commands, &mut errors);
        let t = l.out.time_taken_s.unwrap_or(0.0);
        if let Some(why) = l.decide(planner, rng, &obs.poses[0], &ahead[0], &prediction, t) {
            break Some(FailureReason::Stuck(why));
        }
        let cmd = l.control(&ahead[0], &prediction);
        commands[0] = MotorCommand {
            robot: 0,
            left: cmd.left,
            right: cmd.right,
        };
        errors[0] = cmd.measured;
        l.log_commands(&commands, obs.time_s, latency);
        if let Err(e) = backend.command(&commands) {
            break Some(FailureReason::backend(&e));
        }
        if let Some(f) = on_tick.as_mut() {
            f(&l.record(&obs, commands, errors));
        }
        if let Err(e) = backend.advance(dt) {
            break Some(FailureReason::backend(&e));
        }
    };
    backend.stop_all();
    l.finish(failure, wall)
}

/// The state of one execution between ticks.
struct Loop<'a> {
    job: &'a Execution<'a>,
    robots: usize,
    out: ExecutionOutcome,
    meter: Meter,
    patrols: Patrols,
    online: Online,
    recovery: Recovery,
    route: Route,
    controller: Box<dyn LocalController>,
    last: Option<ControlOutput>,
    hold: bool,
    /// Recovery drives the wheels this tick (a back-off).
    wheels: Option<(i16, i16)>,
    velocities: VelocityEstimator,
    trails: Trails,
    monitor: std::sync::Arc<Monitor>,
    lag: LagParams,
    logs: Vec<CommandLog>,
    cadence: Cadence,
    speed_factor: f64,
    seen_collisions: usize,
    t0: Option<f64>,
    deviation_m: f64,
    /// Recovery's transitions already put in a tick record.
    transitions_told: usize,
}

impl<'a> Loop<'a> {
    fn new(job: &'a Execution<'a>) -> Self {
        let p = job.params;
        let cs = job.world.cell_size_m;
        let start = job.start_route();
        let route = job.cache.first_route(job.world.grid, cs, &p.follow, &start);
        let mut planned = job.plan.path.clone();
        planned.dedup();
        let planned: Vec<(f64, f64)> = planned.iter().map(|&c| c.centre_m(cs)).collect();
        let setup = ControllerSetup {
            follow: p.follow.clone(),
            drive: job.drive.clone(),
            amr_radius_m: p.amr_radius_m,
            safety_margin_m: p.safety_margin_m,
            period_s: 1.0 / p.control_rate_hz,
        };
        let patrols = Patrols::new(&job.world, p, job.cache);
        let robots = 1 + patrols.len();
        let mut out = ExecutionOutcome::not_run(FailureReason::Cancelled);
        out.failure = None;
        Loop {
            job,
            robots,
            out,
            meter: Meter::new(planned, p.amr_radius_m, p.obstacle_radius_m),
            patrols,
            online: Online::new(p.grid_step_s(job.drive, cs), cs, setup.reach_m(), &start),
            recovery: Recovery::new(p.recovery.clone(), job.grid_world),
            route,
            controller: job.controller.build(&setup),
            last: None,
            hold: false,
            wheels: None,
            velocities: VelocityEstimator::new(robots, p.prediction.window_s),
            trails: Trails::new(robots - 1, cs, p.prediction.trail_s),
            monitor: job
                .cache
                .monitor(&p.monitor, job.world.grid, cs, p.amr_speed_mps(job.drive)),
            lag: p.lag_params(job.drive, cs),
            logs: vec![CommandLog::default(); robots],
            cadence: Cadence::default(),
            speed_factor: 1.0,
            seen_collisions: 0,
            t0: None,
            deviation_m: 0.0,
            transitions_told: 0,
        }
    }

    /// Meter the observation and check the ends: collision, target, time. `Some(end)` ends
    /// the run (`None` inside: success).
    fn observe(
        &mut self,
        obs: &Observation,
        backend: &dyn Backend,
    ) -> Option<Option<FailureReason>> {
        let (p, world) = (self.job.params, &self.job.world);
        let poses = &obs.poses[..self.robots];
        let start = *self.t0.get_or_insert(obs.time_s);
        let t = obs.time_s - start;
        self.out.time_taken_s = Some(t);
        self.deviation_m = self.meter.observe(&mut self.out, poses);
        match backend.collisions() {
            Some(list) => {
                for c in &list[self.seen_collisions..] {
                    if c.robot == 0 || c.with == Contact::Robot(0) {
                        self.out.collisions.push(*c);
                    }
                }
                self.seen_collisions = list.len();
            }
            None => self
                .out
                .collisions
                .extend(pose_collision(world, p, poses, obs.time_s)),
        }
        if let Some(c) = self.out.collisions.first() {
            return Some(Some(FailureReason::Collision(*c)));
        }
        let goal = self.job.grid_world.goal.centre_m(world.cell_size_m);
        if target_reached(poses[0], goal.0, goal.1, p.target_radius_m) {
            return Some(None);
        }
        (t >= p.time_limit_s).then_some(Some(FailureReason::TimeLimit))
    }

    /// Where the robots are when this tick's commands take effect (over a slow link's
    /// round trip), and the speed the link allows.
    fn ahead(&mut self, obs: &Observation, latency: f64) -> Result<Vec<Pose>, FailureReason> {
        let period = self.cadence.tick(obs.time_s);
        self.speed_factor =
            self.lag
                .speed_factor(latency, period)
                .map_err(|e| FailureReason::LinkTooSlow {
                    rtt_ms: e.latency_ms,
                    limit_ms: e.limit_ms,
                    period_ms: e.period_ms,
                })?;
        let poses = &obs.poses[..self.robots];
        if !(self.lag.predict && latency > 0.0) {
            return Ok(poses.to_vec());
        }
        let drive = self.job.drive;
        Ok(poses
            .iter()
            .zip(&self.logs)
            .map(|(p, log)| log.predict(drive, *p, obs.time_s, latency))
            .collect())
    }

    /// The tick's one prediction of the obstacles, from what was observed.
    fn predict(&mut self, time_s: f64, ahead: &[Pose]) -> Prediction {
        self.velocities
            .observe(time_s, ahead.iter().map(|q| Vector2::new(q.x_m, q.y_m)));
        self.trails.observe(
            time_s,
            ahead[1..].iter().map(|q| Vector2::new(q.x_m, q.y_m)),
        );
        let p = &self.job.params;
        let now: Vec<(Vector2<f64>, Vector2<f64>)> = (1..self.robots)
            .map(|i| {
                (
                    Vector2::new(ahead[i].x_m, ahead[i].y_m),
                    self.velocities.velocity(i),
                )
            })
            .collect();
        match p.prediction.kind {
            PredictionKind::Observed => {
                let peaks: Vec<Vector2<f64>> =
                    (1..self.robots).map(|i| self.velocities.peak(i)).collect();
                Prediction::observed_with_reversals(
                    &p.prediction,
                    &now,
                    &peaks,
                    p.obstacle_radius_m,
                )
                .with_beats(&self.trails, &p.prediction)
            }
            PredictionKind::Lines => Prediction::along_lines(
                &p.prediction,
                &now,
                &self.patrols.lines,
                &self.patrols.speeds,
                p.obstacle_radius_m,
            ),
        }
    }

    /// The planner's decision at a cell crossing, then recovery's; `Some(why)` when the
    /// planner gave up.
    fn decide(
        &mut self,
        planner: &mut dyn Planner,
        rng: &mut Rng,
        observed: &Pose,
        ahead: &Pose,
        prediction: &Prediction,
        t: f64,
    ) -> Option<String> {
        let job = self.job;
        let cs = job.world.cell_size_m;
        let here = Some((ahead.x_m, ahead.y_m));
        let backing_off = self.recovery.state() == RecoveryState::BackOff;
        if !backing_off && self.online.due(*observed, t) {
            match self.online.decide(
                planner,
                (job.grid_world, job.plan),
                *observed,
                prediction,
                t,
                rng,
            ) {
                Change::Keep => {}
                Change::Hold => self.hold = true,
                Change::Route(cells) | Change::Resume(cells) => {
                    self.hold = false;
                    self.route.set(here, &cells, cs);
                }
                Change::Stuck(why) => return Some(why),
            }
            self.hold = self.online.holding();
        }
        let speed_mps = job.params.amr_speed_mps(job.drive) * self.speed_factor;
        let reach_m = job.params.amr_radius_m + job.params.safety_margin_m;
        let here_m = Vector2::new(ahead.x_m, ahead.y_m);
        let standing = prediction.standing_conflict(here_m, reach_m);
        let s0 = self.route.progress();
        let route = &self.route;
        let along = |t: f64| {
            let (x, y) = route.point_at(s0 + speed_mps * t);
            Vector2::new(x, y)
        };
        // The route's roll-outs are worked out only on the ticks recovery reads them. Going
        // on is unsafe when the route meets an obstacle before any safe stop, for the
        // back-off as for the gap acceptance (a contact past a safe stop is the next
        // decision's).
        let busy = !prediction.is_empty();
        let route_conflict = (busy && self.recovery.reads_route_conflict(standing.is_some()))
            .then(|| super::gap::refused(prediction, &along, reach_m, prediction.horizon_s()))
            .flatten();
        let blocked = self.last.and_then(|c| c.blocked());
        let gap_refused = self
            .recovery
            .gap_window_unless(standing.is_some(), blocked.is_some() || self.hold)
            .filter(|_| busy)
            .and_then(|within| super::gap::refused(prediction, &along, reach_m, within));
        let view = View {
            t,
            cell: self.online.cell(*observed),
            blocked,
            holding: self.hold,
            reach_m,
            speed_mps,
            pose: *ahead,
            drive: job.drive,
            period_s: 1.0 / job.params.control_rate_hz,
            prediction,
            standing,
            route_conflict,
            gap_refused,
            trails: &self.trails,
            world: job.grid_world,
            cell_size_m: cs,
        };
        if self.recovery.new_best(&view) {
            self.online.clear_avoid();
        }
        let was = self.recovery.state();
        let mut directive = self.recovery.step(&view);
        if was == RecoveryState::BackOff
            && self.recovery.state() != RecoveryState::BackOff
            && let Some(r) =
                self.online
                    .way_on_from_here(planner, job.grid_world, job.plan, *observed)
        {
            self.route.set(here, &r, cs);
        }
        if let Directive::Replan(avoid) = &directive {
            let found = self
                .online
                .detour(planner, job.grid_world, job.plan, *observed, avoid);
            if let Some(r) = &found {
                self.route.set(here, r, cs);
                self.hold = false;
            }
            directive = self.recovery.replanned(&view, found.is_some());
        }
        self.wheels = None;
        match directive {
            Directive::Wheels(l, r) => self.wheels = Some((l, r)),
            Directive::Hold => self.hold = true,
            Directive::Go | Directive::Replan(_) => {}
        }
        None
    }

    /// The local controller's command for the AMR (recovery's while it backs off).
    fn control(&mut self, ahead: &Pose, prediction: &Prediction) -> ControlOutput {
        let job = self.job;
        self.route.update((ahead.x_m, ahead.y_m));
        if let Some((left, right)) = self.wheels {
            let cmd = ControlOutput {
                left,
                right,
                mode: crate::control::ControlMode::Recover,
                measured: None,
                obstacle: None,
            };
            self.last = Some(cmd);
            return cmd;
        }
        let input = ControlInput {
            pose: *ahead,
            velocity: self.velocities.velocity(0),
            route: &self.route,
            prediction,
            grid: job.world.grid,
            cell_size_m: job.world.cell_size_m,
            speed_mps: job.params.amr_speed_mps(job.drive) * self.speed_factor,
            hold: self.hold,
        };
        let mut cmd = self.controller.command(&input);
        if let Some((left, right)) = self.monitor.check(job.drive, *ahead, (cmd.left, cmd.right)) {
            (cmd.left, cmd.right) = (left, right);
        }
        if cmd.mode.is_avoiding() {
            self.out.avoid_ticks += 1;
        }
        self.last = Some(cmd);
        cmd
    }

    fn log_commands(&mut self, commands: &[MotorCommand], time_s: f64, latency: f64) {
        if latency <= 0.0 {
            return;
        }
        for c in commands {
            if let Some(log) = self.logs.get_mut(usize::from(c.robot)) {
                log.commanded(self.job.drive, time_s, latency, c.left, c.right);
            }
        }
    }

    fn record(
        &mut self,
        obs: &Observation,
        commands: Vec<MotorCommand>,
        errors: Vec<Option<f64>>,
    ) -> TickRecord {
        let pose = obs.poses[0];
        TickRecord {
            tick: self.out.ticks - 1,
            time_s: self.out.time_taken_s.unwrap_or(0.0),
            poses: obs.poses[..self.robots].to_vec(),
            commands,
            errors,
            mode: self
                .last
                .map_or(crate::control::ControlMode::Follow, |c| c.mode),
            plan_mode: self.online.mode,
            recovery: self.recovery.state(),
            recovery_events: self.new_transitions(),
            cell: self.online.cell(pose),
            next_cell: self.online.next,
            distorted: self.online.distorted.clone(),
            deviation_m: self.deviation_m,
        }
    }

    /// Recovery's transitions since the last tick record.
    fn new_transitions(&mut self) -> Vec<super::recovery::Transition> {
        let all = &self.recovery.transitions;
        let new = all[self.transitions_told.min(all.len())..].to_vec();
        self.transitions_told = all.len();
        new
    }

    fn finish(mut self, failure: Option<FailureReason>, wall: Instant) -> ExecutionOutcome {
        if let Some(f @ FailureReason::LinkTooSlow { .. }) = &failure
            && self.out.ticks == 1
        {
            // Refused before the first command: the robots never drove.
            let mut not_run = ExecutionOutcome::not_run(f.clone());
            not_run.wall_time_s = Some(wall.elapsed().as_secs_f64());
            return not_run;
        }
        let px_per_m = self.route.image().px_per_m();
        self.meter.finish(&mut self.out, px_per_m);
        self.out.decisions = self.online.counts;
        self.out.decision_wall_time_s = Some(self.online.decision_wall_time_s);
        self.out.recovery = self.recovery.counts;
        self.out.success = failure.is_none();
        self.out.failure = failure;
        self.out.wall_time_s = Some(wall.elapsed().as_secs_f64());
        self.out
    }
}
