//! Recovery's back-off (Nav2's back-up behaviour, on a grid and against a prediction):
//! where to go when standing here is predicted to be hit, and how to drive there.
//!
//! The way is searched by arrival time, not by cell count: the AMR turns in place at its
//! cruise wheel speed and then drives straight at its cruise speed, forward or in reverse,
//! whichever needs the smaller turn, so that each leg costs its turn and its length. A
//! cell may be passed only if the AMR is predicted to have left it before an obstacle
//! reaches it. The refuge is the cell within `backoff_cells` moves where the AMR, once
//! there, can stand longest before an obstacle reaches it, judged over twice the horizon
//! (a cell only just out of reach now is no refuge), and of those the one reached soonest.
//! The drive is the same motion the search timed: turn, then go, so that the plan holds.

use crate::control::route::point_clear;
use crate::control::wheel_commands;
use crate::grid::{Cell, Move, Transitions};
use crate::plan::GridWorld;
use crate::predict::Prediction;
use crate::robot::Pose;
use crate::robot::kinematics::{DriveParams, wrap_angle};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A heading error beyond which the AMR turns in place before it drives, rad (CHOICE 0.3,
/// about 17 degrees: the drift of a leg started so stays under a tenth of a cell a cell).
const TURN_FIRST_RAD: f64 = 0.3;

/// What the search needs of the tick.
pub(crate) struct Ask<'a> {
    /// The AMR (the search starts from the cell under its centre).
    pub pose: Pose,
    pub speed_mps: f64,
    pub reach_m: f64,
    pub drive: &'a DriveParams,
    pub prediction: &'a Prediction,
    pub world: &'a GridWorld,
    pub cell_size_m: f64,
    pub max_cells: u32,
}

/// The AMR's fastest turn in place with its wheels at `speed_mps`, rad/s.
fn turn_rate(drive: &DriveParams, speed_mps: f64) -> f64 {
    2.0 * speed_mps / drive.wheel_base_m.max(1e-6)
}

/// The turn before a straight leg along `dir` for an AMR facing `facing`: it drives
/// forward or in reverse, whichever is nearer (rad, 0..=pi/2).
fn turn_to(facing: f64, dir: f64) -> f64 {
    let e = wrap_angle(dir - facing).abs();
    e.min(std::f64::consts::PI - e)
}

/// How far the first leg keeps the AMR's centre from blocked cells, m (CHOICE 0.01, the
/// dynamic window's static clearance: a turn in place ends a little off its heading).
const LEG_CLEARANCE_M: f64 = 0.01;

/// Whether the straight leg from `a` to `b` (m) keeps [`LEG_CLEARANCE_M`] from blocked
/// cells, sampled every tenth of a cell.
fn leg_clear(world: &GridWorld, cs: f64, a: (f64, f64), b: (f64, f64)) -> bool {
    let n = ((b.0 - a.0).hypot(b.1 - a.1) / (0.1 * cs)).ceil().max(1.0) as u32;
    (0..=n).all(|i| {
        let u = f64::from(i) / f64::from(n);
        let p = (a.0 + u * (b.0 - a.0), a.1 + u * (b.1 - a.1));
        point_clear(&world.grid, p, cs, LEG_CLEARANCE_M)
    })
}

/// The obstacles whose enlarged disc covers, at some instant that
/// [`Prediction::cells_reached_by`] samples within `window`, a cell the search may read:
/// one within `max_cells` moves of `here`. A disc covers only cells within `ceil(r /
/// cell)` of its centre's cell, so the others add nothing to the refuge, and their
/// cells over twice the horizon were most of the search's cost.
fn near_obstacles(a: &Ask<'_>, here: Cell, window: f64) -> Vec<usize> {
    let p = a.prediction;
    let cs = a.cell_size_m;
    let within = window.max(0.0);
    let n = (within / p.step_s()).ceil() as u32;
    (0..p.obstacles().len())
        .filter(|&k| {
            let r = p.obstacles()[k].radius + a.reach_m;
            let limit = i64::from(a.max_cells) + i64::from((r / cs).ceil() as i32);
            (0..=n).any(|i| {
                let t = (f64::from(i) * p.step_s()).min(within);
                p.positions(k, t).any(|q| {
                    let c = Cell::containing(q.x, q.y, cs);
                    let dx = (i64::from(c.x) - i64::from(here.x)).abs();
                    let dy = (i64::from(c.y) - i64::from(here.y)).abs();
                    dx.max(dy) <= limit
                })
            })
        })
        .collect()
}

/// The way to the refuge (the next cell first), or `None` when no cell within reach
/// beats standing where the AMR is.
pub(crate) fn refuge(a: &Ask<'_>) -> Option<Vec<Cell>> {
    if a.max_cells == 0 {
        return None;
    }
    let cs = a.cell_size_m;
    let window = 2.0 * a.prediction.horizon_s();
    let here = Cell::containing(a.pose.x_m, a.pose.y_m, cs);
    let reached =
        a.prediction
            .cells_reached_by(near_obstacles(a, here, window), cs, a.reach_m, window);
    let g = &a.world.grid;
    let mut first_reach = vec![f64::INFINITY; g.len()];
    for &(c, t) in &reached {
        if g.in_bounds(c) {
            let i = g.index(c);
            first_reach[i] = first_reach[i].min(t);
        }
    }
    let v = a.speed_mps.max(1e-6);
    let w = turn_rate(a.drive, v);
    let cell_s = cs / v;
    if !g.is_free(here) {
        return None;
    }
    let start = g.index(here);
    // Arrival time, the direction the AMR arrived driving, moves from the start, parent.
    let mut arrive = vec![f64::INFINITY; g.len()];
    let mut facing = vec![a.pose.heading_rad; g.len()];
    let mut depth = vec![u32::MAX; g.len()];
    let mut parent = vec![u32::MAX; g.len()];
    arrive[start] = 0.0;
    depth[start] = 0;
    let mut heap = BinaryHeap::from([Reverse((0u64, start))]);
    let mut best: Option<(f64, f64, usize)> = None;
    while let Some(Reverse((_, s))) = heap.pop() {
        let t = arrive[s];
        if s != start {
            let r = (first_reach[s] - t).min(window);
            let better = match best {
                None => true,
                Some((br, bt, _)) => r > br + 1e-9 || (r >= br - 1e-9 && t < bt),
            };
            if better {
                best = Some((r, t, s));
            }
        }
        if depth[s] >= a.max_cells {
            continue;
        }
        let (sx, sy) = if s == start {
            (a.pose.x_m, a.pose.y_m)
        } else {
            g.cell(s).centre_m(cs)
        };
        for m in Move::ALL {
            let nb = a.world.transitions.get(s, m.index());
            if nb == Transitions::BLOCKED {
                continue;
            }
            let nb = nb as usize;
            let (nx, ny) = g.cell(nb).centre_m(cs);
            let dir = (ny - sy).atan2(nx - sx);
            let leg = (nx - sx).hypot(ny - sy);
            // From the AMR's own position (off its cell's centre) the first leg is not a
            // grid move: it must keep its centre on free cells all the way.
            if s == start && !leg_clear(a.world, cs, (sx, sy), (nx, ny)) {
                continue;
            }
            let t_nb = t + turn_to(facing[s], dir) / w + leg / v;
            // Left again before an obstacle gets there (a cell's crossing later), or the
            // last cell, stood on for the rest of the horizon: judged as the refuge.
            if first_reach[nb] <= t_nb + cell_s || t_nb >= arrive[nb] - 1e-12 {
                continue;
            }
            arrive[nb] = t_nb;
            facing[nb] = dir;
            depth[nb] = depth[s] + 1;
            parent[nb] = s as u32;
            heap.push(Reverse(((t_nb * 1e9) as u64, nb)));
        }
    }
    let (r, _, target) = best?;
    if r <= first_reach[start].min(window) + 1e-9 {
        return None;
    }
    let mut way = vec![g.cell(target)];
    let mut s = target;
    while parent[s] != u32::MAX && parent[s] as usize != start {
        s = parent[s] as usize;
        way.push(g.cell(s));
    }
    way.reverse();
    Some(way)
}

/// Wheel commands that take the AMR at `pose` toward `target` (m) the way [`refuge`]
/// timed it: a turn in place while the heading error (forward or in reverse) exceeds
/// [`TURN_FIRST_RAD`], then straight at `speed_mps`, correcting the heading as it goes.
pub(crate) fn drive_to(
    pose: Pose,
    target: (f64, f64),
    speed_mps: f64,
    drive: &DriveParams,
    period_s: f64,
) -> (i16, i16) {
    let bearing = (target.1 - pose.y_m).atan2(target.0 - pose.x_m);
    let ahead = wrap_angle(bearing - pose.heading_rad);
    let (error, sign) = if ahead.abs() <= std::f64::consts::FRAC_PI_2 {
        (ahead, 1.0)
    } else {
        (wrap_angle(ahead - std::f64::consts::PI), -1.0)
    };
    let w_max = turn_rate(drive, speed_mps);
    // Most of the error in one period, never past it.
    let omega = (0.8 * error / period_s.max(1e-3)).clamp(-w_max, w_max);
    let v = if error.abs() > TURN_FIRST_RAD {
        0.0
    } else {
        sign * speed_mps
    };
    wheel_commands(drive, v, omega)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::predict::PredictionParams;
    use nalgebra::Vector2;

    fn ask<'a>(w: &'a GridWorld, p: &'a Prediction, d: &'a DriveParams, pose: Pose) -> Ask<'a> {
        Ask {
            pose,
            speed_mps: 0.44,
            reach_m: 0.08,
            drive: d,
            prediction: p,
            world: w,
            cell_size_m: 0.05,
            max_cells: 6,
        }
    }

    #[test]
    fn the_refuge_is_where_the_amr_can_stand_a_horizon_and_no_cell_is_crossed_too_late() {
        // A corridor along row 6 with a pocket six cells deep up column 6; a patrol coming
        // down the row head-on.
        let mut g = Grid::new(14, 8);
        for x in 0..14 {
            for y in 0..8 {
                if y != 6 && !(x == 6 && y < 6) {
                    g.set_blocked(Cell::new(x, y), true);
                }
            }
        }
        let w = GridWorld::new(g, Cell::new(0, 6), Cell::new(13, 6));
        let d = DriveParams::default();
        let pose = Pose {
            x_m: 0.275,
            y_m: 0.325,
            heading_rad: 0.0,
        };
        let coming = |x: f64, v: f64| {
            Prediction::observed(
                &PredictionParams::default(),
                [(Vector2::new(x, 0.325), Vector2::new(-v, 0.0))],
                0.05,
            )
        };
        // Slow: the pocket, though the row's end is out of reach for a horizon too (the
        // patrol gets there soon after).
        let slow = coming(0.675, 0.2);
        let way = refuge(&ask(&w, &slow, &d, pose)).expect("the pocket, in time");
        let end = *way.last().expect("a cell");
        assert!(end.x == 6 && end.y <= 3, "{way:?}");
        // As fast as the AMR and near: the pocket's mouth is taken first, so back along
        // the row, away from it.
        let fast = coming(0.475, 0.44);
        let way = refuge(&ask(&w, &fast, &d, pose)).expect("a way back");
        assert!(way.iter().all(|c| c.x < 5 && c.y == 6), "{way:?}");
        // Without back-off cells, none.
        let mut none = ask(&w, &slow, &d, pose);
        none.max_cells = 0;
        assert_eq!(refuge(&none), None);
    }

    /// Leaving out the obstacles [`near_obstacles`] leaves out changes no first reach of a
    /// cell the search can read.
    #[test]
    fn far_obstacles_reach_no_cell_the_search_reads() {
        let w = GridWorld::new(Grid::new(40, 20), Cell::new(0, 0), Cell::new(39, 19));
        let d = DriveParams::default();
        let pose = Pose {
            x_m: 0.275,
            y_m: 0.325,
            heading_rad: 0.0,
        };
        let p = Prediction::observed(
            &PredictionParams::default(),
            [
                (Vector2::new(0.6, 0.325), Vector2::new(-0.1, 0.0)),
                (Vector2::new(1.9, 0.9), Vector2::new(0.0, -0.05)),
                (Vector2::new(1.2, 0.1), Vector2::new(-0.3, 0.1)),
            ],
            0.05,
        );
        let a = ask(&w, &p, &d, pose);
        let here = Cell::containing(pose.x_m, pose.y_m, 0.05);
        let window = 2.0 * p.horizon_s();
        let near = near_obstacles(&a, here, window);
        assert!(near.contains(&0) && !near.contains(&1), "{near:?}");
        let box_of = |cells: Vec<(Cell, f64)>| {
            let mut v: Vec<(Cell, u64)> = cells
                .into_iter()
                .filter(|(c, _)| c.chebyshev(here) <= a.max_cells as i32)
                .map(|(c, t)| (c, t.to_bits()))
                .collect();
            v.sort_unstable();
            v.dedup_by_key(|e| e.0);
            v
        };
        let all = box_of(p.cells_reached(0.05, a.reach_m, window));
        assert!(!all.is_empty());
        assert_eq!(
            all,
            box_of(p.cells_reached_by(near, 0.05, a.reach_m, window))
        );
    }

    #[test]
    fn the_drive_turns_in_place_first_then_goes_forward_or_in_reverse() {
        let d = DriveParams::default();
        let pose = Pose {
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
        };
        // Ahead: straight on. Behind: straight back, no turn.
        let (l, r) = drive_to(pose, (0.1, 0.0), 0.44, &d, 0.05);
        assert!(l > 0 && l == r, "{l} {r}");
        let (l, r) = drive_to(pose, (-0.1, 0.0), 0.44, &d, 0.05);
        assert!(l < 0 && l == r, "{l} {r}");
        // Aside: a turn in place, the wheels opposite.
        let (l, r) = drive_to(pose, (0.0, 0.1), 0.44, &d, 0.05);
        assert_eq!(l, -r, "{l} {r}");
        assert!(l != 0);
    }
}
