//! DOQL's optimization mode (see the module docs of `plan::doql`): PSO over the heading,
//! judged by the cost along the learned route with the distorted cells blocked and by the
//! collision cone of seed sec. 4.5 (Eq. 15-16) on the grid.

use super::DoqlParams;
use crate::Rng;
use crate::grid::{Cell, Move};
use crate::optim::Pso;
use crate::plan::rejoin::PlanField;
use crate::plan::trace::OptimisationNote;
use crate::plan::{GridWorld, Plan};
use std::f64::consts::PI;

/// Heading of a move, radians from +x toward +y (y grows downward on the grid).
fn heading(m: Move) -> f64 {
    let (dx, dy) = m.delta();
    f64::from(dy).atan2(f64::from(dx))
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

/// [`heading`] of each move, by [`Move::index`]: the PSO snaps every particle it weighs.
static HEADINGS: std::sync::LazyLock<[f64; 8]> = std::sync::LazyLock::new(|| {
    let mut h = [0.0; 8];
    for m in Move::ALL {
        h[m.index()] = heading(m);
    }
    h
});

/// The move nearest to a heading (a tie goes to N, then to the earlier of [`Move::ALL`]).
pub fn snap(theta: f64) -> Move {
    let off = |m: Move| angle_diff(theta, HEADINGS[m.index()]);
    let mut best = (Move::N, off(Move::N));
    for m in Move::ALL {
        let d = off(m);
        if d < best.1 {
            best = (m, d);
        }
    }
    best.0
}

/// A detected obstacle as the optimization sees it: its cell and its velocity, cells per
/// step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    pub cell: Cell,
    pub velocity: (f64, f64),
}

/// Collision-cone test (seed sec. 4.5): the robot at `at` moving one cell a step along
/// `theta`, obstacle `o`, combined radius `rho`. True when gamma, the angle between the
/// relative velocity and the line of sight, is below mu = asin(rho / d).
pub fn in_collision_cone(at: Cell, theta: f64, o: &Seen, rho: f64) -> bool {
    let los = (f64::from(o.cell.x - at.x), f64::from(o.cell.y - at.y));
    let d = (los.0 * los.0 + los.1 * los.1).sqrt();
    let rel = (theta.cos() - o.velocity.0, theta.sin() - o.velocity.1);
    let speed = (rel.0 * rel.0 + rel.1 * rel.1).sqrt();
    if d == 0.0 {
        return true;
    }
    if speed < 1e-9 {
        return false;
    }
    let mu = (rho / d).min(1.0).asin();
    let cos_gamma = ((rel.0 * los.0 + rel.1 * los.1) / (speed * d)).clamp(-1.0, 1.0);
    cos_gamma.acos() < mu
}

/// What the optimization found: the cell to go to (None = no feasible heading: wait).
pub(super) struct Found {
    pub chosen: Option<Cell>,
    pub note: OptimisationNote,
}

/// The optimization mode at `at` among the detected obstacles, `blocked` cells infeasible.
pub(super) fn optimize(
    p: &DoqlParams,
    world: &GridWorld,
    plan: &Plan,
    at: Cell,
    detected: &[Seen],
    blocked: &[Cell],
    rng: &mut Rng,
) -> Found {
    let g = &world.grid;
    let neighbours: Vec<Cell> = Move::ALL.iter().filter_map(|&m| g.step(at, m)).collect();
    // The cost along the learned route, around the blocked cells: out of a pocket the way
    // runs back along the route, not toward the goal.
    let field = PlanField::new(world, plan, blocked, &neighbours, at);
    let cell_of =
        |theta: f64| -> Option<Cell> { g.step(at, snap(theta)).filter(|c| !blocked.contains(c)) };
    let cones = |theta: f64| -> u32 {
        detected
            .iter()
            .filter(|o| in_collision_cone(at, theta, o, p.cone_radius))
            .count() as u32
    };
    let togo = |c: Cell| {
        field
            .as_ref()
            .map_or(f64::INFINITY, |f| f.cost_at(world, c))
    };
    let fitness = |x: &[f64]| -> f64 {
        let theta = x[0];
        let cone = p.cone_penalty * f64::from(cones(theta));
        match cell_of(theta) {
            Some(c) if togo(c).is_finite() => at.dist(c) + togo(c) + cone,
            _ => p.blocked_penalty + cone,
        }
    };
    let (x, f) = Pso::new(p.pso.clone()).minimize(&[(-PI, PI)], fitness, rng);
    let chosen = cell_of(x[0]).filter(|c| togo(*c).is_finite());
    Found {
        chosen,
        note: OptimisationNote {
            heading_rad: x[0],
            fitness: f,
            chosen: chosen.unwrap_or(at),
            cones: cones(x[0]),
        },
    }
}
