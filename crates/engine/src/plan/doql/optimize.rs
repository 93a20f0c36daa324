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
    let d = crate::robot::kinematics::rem_two_pi(a - b);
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
    Sight::new(at, o, rho).in_cone((theta.cos(), theta.sin()))
}

/// What [`in_collision_cone`] works out of an obstacle before any heading: the PSO weighs
/// hundreds of headings against the same obstacles.
struct Sight {
    los: (f64, f64),
    d: f64,
    mu: f64,
    velocity: (f64, f64),
}

impl Sight {
    fn new(at: Cell, o: &Seen, rho: f64) -> Self {
        let los = (f64::from(o.cell.x - at.x), f64::from(o.cell.y - at.y));
        let d = (los.0 * los.0 + los.1 * los.1).sqrt();
        Sight {
            los,
            d,
            mu: (rho / d).min(1.0).asin(),
            velocity: o.velocity,
        }
    }

    /// The test for the heading whose cosine and sine are `cs`.
    fn in_cone(&self, cs: (f64, f64)) -> bool {
        let rel = (cs.0 - self.velocity.0, cs.1 - self.velocity.1);
        let speed = (rel.0 * rel.0 + rel.1 * rel.1).sqrt();
        if self.d == 0.0 {
            return true;
        }
        if speed < 1e-9 {
            return false;
        }
        let cos_gamma =
            ((rel.0 * self.los.0 + rel.1 * self.los.1) / (speed * self.d)).clamp(-1.0, 1.0);
        cos_gamma.acos() < self.mu
    }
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
    // What a heading leads to depends on its move alone: the move's cell when it is not
    // blocked, and the cost from there when the field reaches it, by move index.
    let mut to: [Option<(Cell, f64)>; 8] = [None; 8];
    for m in Move::ALL {
        to[m.index()] = g.step(at, m).filter(|c| !blocked.contains(c)).map(|c| {
            let togo = field
                .as_ref()
                .map_or(f64::INFINITY, |f| f.cost_at(world, c));
            (c, togo)
        });
    }
    let reached = |theta: f64| to[snap(theta).index()].filter(|(_, togo)| togo.is_finite());
    let sights: Vec<Sight> = detected
        .iter()
        .map(|o| Sight::new(at, o, p.cone_radius))
        .collect();
    let cones = |theta: f64| -> u32 {
        let cs = (theta.cos(), theta.sin());
        sights.iter().filter(|s| s.in_cone(cs)).count() as u32
    };
    let fitness = |x: &[f64]| -> f64 {
        let theta = x[0];
        let cone = p.cone_penalty * f64::from(cones(theta));
        match reached(theta) {
            Some((c, togo)) => at.dist(c) + togo + cone,
            None => p.blocked_penalty + cone,
        }
    };
    let (x, f) = Pso::new(p.pso.clone()).minimize(&[(-PI, PI)], fitness, rng);
    let chosen = reached(x[0]).map(|(c, _)| c);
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
