//! The execution loop (seed sec. 4, 4.4-4.5): one control tick after another on any
//! [`Backend`], at the control rate of `[execution]`:
//!
//! observe -> metrics -> end checks -> patrols -> AMR (planner online, controller) ->
//! command -> advance.
//!
//! Metrics (seed sec. 4, Eq. 5): time taken on the backend's clock; distance travelled =
//! sum of the Euclidean steps between the AMR positions observed at successive ticks, in
//! metres and in image pixels (the seed's "units": `px_per_cell` per cell); deviation = the
//! distance from the AMR's centre to the planned polyline (cell centres) at every tick,
//! mean and max; clearance = the gap between the AMR's disc and an obstacle's disc.
//! Success = target area reached, no collision of the AMR, within the time limit.

use super::collide::pose_collision;
use super::latency::{Cadence, CommandLog};
use super::meter::Meter;
use super::online::{Change, Online};
use super::outcome::{ExecutionOutcome, FailureReason, TickRecord};
use super::params::ExecutionParams;
use super::patrols::Patrols;
use super::progress::Progress;
use super::world::ExecWorld;
use crate::Rng;
use crate::control::amr::{AmrController, Sight};
use crate::control::avoid::Motion;
use crate::control::follow::target_reached;
use crate::control::route::smooth_zigzags;
use crate::grid::Cell;
use crate::plan::{GridWorld, Plan, Planner};
use crate::robot::{Backend, Contact, MotorCommand, Pose};
use nalgebra::Vector2;
use std::borrow::Cow;
use std::time::Instant;

/// What one execution drives: the plan of a run, in its world.
#[derive(Clone, Copy)]
pub struct Drive<'a> {
    /// The continuous world: the grid, the cell size, the patrols (robots 1..).
    pub world: ExecWorld<'a>,
    /// The grid world the planner learned on (its online decisions use it).
    pub grid_world: &'a GridWorld,
    pub plan: &'a Plan,
    pub params: &'a ExecutionParams,
}

impl Drive<'_> {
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

    /// The route the AMR starts on: the plan's cells without repeats (waits), and without
    /// zigzags when `smooth_zigzags` is on.
    pub fn start_route(&self) -> Vec<Cell> {
        let mut route = self.plan.path.clone();
        route.dedup();
        if self.params.smooth_zigzags {
            route = smooth_zigzags(self.world.grid, &route);
        }
        route
    }
}

/// Execute `drive.plan` on `backend` with `planner` in the loop (its online decisions draw
/// from `rng`), calling `on_tick` after every tick. The backend's robot 0 is the AMR and
/// robots 1.. are the patrols in order. Stops when `cancelled()` says so. Always stops the
/// motors before returning. Fails (never panics) without a plan, on a collision of the
/// AMR, the time limit, a planner that gives up, or a backend error.
pub fn execute(
    drive: &Drive<'_>,
    planner: &mut dyn Planner,
    rng: &mut Rng,
    backend: &mut dyn Backend,
    cancelled: &dyn Fn() -> bool,
    mut on_tick: Option<&mut dyn FnMut(&TickRecord)>,
) -> ExecutionOutcome {
    let wall = Instant::now();
    let params = drive.params;
    let world = &drive.world;
    if let Some(why) = drive.without_plan() {
        return ExecutionOutcome::not_run(why);
    }
    let route = drive.start_route();
    let goal = drive.grid_world.goal;
    let mut out = ExecutionOutcome::not_run(FailureReason::Cancelled);
    out.failure = None;
    let cs = world.cell_size_m;
    let mut amr = AmrController::new(params.amr_params(), world.grid, cs, &route);
    let px_per_m = amr.raster().px_per_m();
    let mut patrols = Patrols::new(world, params);
    // Deviation is from the planned path as drawn (the seed's black line), not from
    // whatever the AMR drives now.
    let mut plan_cells = drive.plan.path.clone();
    plan_cells.dedup();
    let planned: Vec<(f64, f64)> = plan_cells.iter().map(|&c| c.centre_m(cs)).collect();
    let mut meter = Meter::new(planned, params.amr_radius_m, params.obstacle_radius_m);
    let footprint_m = if params.footprint {
        params.amr_radius_m + params.obstacle_radius_m + params.avoid.safety_margin_m
    } else {
        0.0
    };
    let mut online = Online::new(
        params.grid_step_s(cs),
        cs,
        footprint_m,
        params.smooth_zigzags,
        &route,
    );
    let goal_m = goal.centre_m(cs);
    let dt = 1.0 / params.control_rate_hz;
    let robots = 1 + patrols.len();
    let mut seen_collisions = 0usize;
    let mut t0: Option<f64> = None;
    let mut prev: Option<(f64, Vec<Pose>)> = None;
    let mut commands: Vec<MotorCommand> = Vec::with_capacity(robots);
    let mut errors: Vec<Option<f64>> = Vec::with_capacity(robots);
    // Since when the AMR has stood still for a patrol, or (`wait_without_progress`) not
    // got nearer the goal (the bounded wait), and whether the wait just ran out.
    let mut waiting_since: Option<f64> = None;
    let mut progress = Progress::new(drive.grid_world);
    let mut overrule = false;
    // A patrol's corridor: the band its disc sweeps, enlarged by the AMR's and the margin.
    let corridor_m = params.amr_radius_m + params.obstacle_radius_m + params.avoid.safety_margin_m;
    let lag = params.lag_params(cs);
    let mut logs: Vec<CommandLog> = vec![CommandLog::default(); robots];
    let mut cadence = Cadence::default();

    let failure = loop {
        if cancelled() {
            break Some(FailureReason::Cancelled);
        }
        let obs = match backend.observe() {
            Ok(o) => o,
            Err(e) => break Some(FailureReason::backend(&e)),
        };
        if obs.poses.len() < robots {
            break Some(FailureReason::Backend {
                message: format!("{} robots observed, {robots} needed", obs.poses.len()),
                link_lost: false,
            });
        }
        let poses = &obs.poses[..robots];
        let start = *t0.get_or_insert(obs.time_s);
        let t = obs.time_s - start;
        out.time_taken_s = Some(t);
        let deviation = meter.observe(&mut out, poses);

        // End checks: collision, target, time.
        match backend.collisions() {
            Some(list) => {
                for c in &list[seen_collisions..] {
                    if c.robot == 0 || c.with == Contact::Robot(0) {
                        out.collisions.push(*c);
                    }
                }
                seen_collisions = list.len();
            }
            None => out
                .collisions
                .extend(pose_collision(world, params, poses, obs.time_s)),
        }
        if let Some(c) = out.collisions.first() {
            break Some(FailureReason::Collision(*c));
        }
        if target_reached(poses[0], goal_m.0, goal_m.1, params.target_radius_m) {
            break None;
        }
        if t >= params.time_limit_s {
            break Some(FailureReason::TimeLimit);
        }
        let latency = backend.latency_s();
        let period = cadence.tick(obs.time_s);
        match lag.speed_factor(latency, period) {
            Ok(f) => amr.set_speed_factor(f),
            Err(e) => {
                break Some(FailureReason::LinkTooSlow {
                    rtt_ms: e.latency_ms,
                    limit_ms: e.limit_ms,
                    period_ms: e.period_ms,
                });
            }
        }
        // The controllers act on where the robots are when their commands take effect;
        // metrics and collisions stay with what was observed.
        let ahead: Cow<[Pose]> = if lag.predict && latency > 0.0 {
            Cow::Owned(
                poses
                    .iter()
                    .zip(&logs)
                    .map(|(p, log)| log.predict(&params.drive, *p, obs.time_s, latency))
                    .collect(),
            )
        } else {
            Cow::Borrowed(poses)
        };

        // Velocities from the previous observation (a camera gives poses only).
        let velocity = |i: usize| -> Vector2<f64> {
            match &prev {
                Some((tp, pp)) if obs.time_s > *tp => Vector2::new(
                    (poses[i].x_m - pp[i].x_m) / (obs.time_s - tp),
                    (poses[i].y_m - pp[i].y_m) / (obs.time_s - tp),
                ),
                _ => Vector2::zeros(),
            }
        };
        commands.clear();
        errors.clear();
        commands.push(MotorCommand {
            robot: 0,
            left: 0,
            right: 0,
        });
        errors.push(None);
        patrols.step(&ahead, &mut commands, &mut errors);

        // The planner's online decision at a cell crossing, then the controller.
        let motions: Vec<Motion> = (1..robots)
            .map(|i| Motion {
                p: Vector2::new(ahead[i].x_m, ahead[i].y_m),
                v: velocity(i),
            })
            .collect();
        let tracks = patrols.tracks(&motions);
        let sight = Sight {
            pose: ahead[0],
            velocity: velocity(0),
            tracks: &tracks,
        };
        if online.due(poses[0], t) {
            let seen: Vec<(Pose, Vector2<f64>)> =
                (1..robots).map(|i| (poses[i], motions[i - 1].v)).collect();
            let change = online.decide(
                planner,
                drive.grid_world,
                drive.plan,
                poses[0],
                &seen,
                &|route, own| amr.hazard_s(&sight, route, own),
                t,
                rng,
            );
            match change {
                Change::Keep => {}
                Change::Hold => amr.set_hold(true),
                // The safety layer judges a new route against the one driven: a route
                // that meets a patrol within `veto_s`, sooner than the route driven can be
                // kept clear, is refused (CHOICE: the planner proposes, the low-level
                // layer disposes).
                Change::Route(cells)
                    if params.veto_s > 0.0
                        && !overrule
                        && amr.route_conflict_s(&sight, &cells)
                            < amr.current_conflict_s(&sight).min(params.veto_s) =>
                {
                    online.reject();
                }
                Change::Route(cells) | Change::Resume(cells) => {
                    amr.set_hold(false);
                    amr.set_route(Some((ahead[0].x_m, ahead[0].y_m)), &cells);
                }
                Change::Stuck(why) => break Some(FailureReason::Stuck(why)),
            }
            // The planner's state is the one truth of whether the AMR holds.
            amr.set_hold(online.holding());
        }
        let cmd = amr.step(&sight);
        if cmd.mode.is_avoiding() {
            out.avoid_ticks += 1;
        }
        // The bounded wait: stood still for a patrol too long, or gone as long without
        // getting nearer the goal, take another way around its corridor, or with none go
        // when the cone's own test lets it.
        // Standing still because of a patrol: the one the avoider answered, else (the
        // planner waits) the nearest.
        let still = velocity(0).norm() < 0.01 && cmd.left == 0 && cmd.right == 0;
        let reason = cmd.obstacle.or_else(|| {
            (1..robots)
                .map(|i| {
                    let d = (poses[i].x_m - poses[0].x_m).hypot(poses[i].y_m - poses[0].y_m);
                    (d, i - 1)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, k)| k)
        });
        overrule = false;
        let stalled = params.wait_without_progress
            && progress.stalled(drive.grid_world, poses[0], cs, t, params.max_wait_s);
        match reason {
            Some(k) if (still || stalled) && params.max_wait_s > 0.0 => {
                let since = *waiting_since.get_or_insert(t);
                if stalled || t - since >= params.max_wait_s {
                    waiting_since = None;
                    progress.restart(t);
                    // The planner's next route is taken as it comes, even if it is worse
                    // than standing here.
                    overrule = true;
                    let cells = patrols.corridor_cells(k, world.grid, cs, corridor_m);
                    match online.detour(planner, drive.grid_world, drive.plan, poses[0], &cells) {
                        Some(route) => {
                            amr.set_hold(false);
                            amr.set_route(Some((ahead[0].x_m, ahead[0].y_m)), &route);
                        }
                        None => amr.release(k),
                    }
                }
            }
            _ => waiting_since = None,
        }
        commands[0] = MotorCommand {
            robot: 0,
            left: cmd.left,
            right: cmd.right,
        };
        errors[0] = cmd.measured;
        if latency > 0.0 {
            for c in &commands {
                if let Some(log) = logs.get_mut(usize::from(c.robot)) {
                    log.commanded(&params.drive, obs.time_s, latency, c.left, c.right);
                }
            }
        }

        if let Err(e) = backend.command(&commands) {
            break Some(FailureReason::backend(&e));
        }
        if let Some(f) = on_tick.as_mut() {
            f(&TickRecord {
                tick: out.ticks - 1,
                time_s: t,
                poses: poses.to_vec(),
                commands: commands.clone(),
                errors: errors.clone(),
                mode: cmd.mode,
                plan_mode: online.mode,
                cell: online.cell(poses[0]),
                next_cell: online.next,
                distorted: online.distorted.clone(),
                deviation_m: deviation,
            });
        }
        if let Err(e) = backend.advance(dt) {
            break Some(FailureReason::backend(&e));
        }
        prev = Some((obs.time_s, obs.poses));
    };
    backend.stop_all();
    if let Some(f @ FailureReason::LinkTooSlow { .. }) = &failure
        && out.ticks == 1
    {
        // Refused before the first command: the robots never drove.
        let mut not_run = ExecutionOutcome::not_run(f.clone());
        not_run.wall_time_s = Some(wall.elapsed().as_secs_f64());
        return not_run;
    }
    meter.finish(&mut out, px_per_m);
    out.decisions = online.counts;
    out.decision_time_s = Some(online.cpu_s);
    out.vetoed_routes = online.vetoed;
    out.success = failure.is_none();
    out.failure = failure;
    out.wall_time_s = Some(wall.elapsed().as_secs_f64());
    out
}
