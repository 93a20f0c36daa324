//! The command guard (CHOICE, docs/algorithms.md "Execution level: robots and
//! controllers"): a wheel command whose arc would, within a short horizon, carry the
//! AMR's centre into a blocked cell or off the map, or within rho of a patrol where
//! standing would not (or, inside rho, closer than standing would), becomes a turn on the
//! spot, the same way round.
//!
//! Why: the grid is C-space (seed sec. 4.2), so the centre must stay in free cells, but
//! the seed's PID (Eq. 10-12) steers by slowing one wheel and speeding the other, so a
//! sharp turn still moves the centre forward along an arc. The planner and the collision
//! cone judge straight lines toward a cell or along a heading; a robot that stands at a
//! cell's edge beside a wall, or just outside a patrol's band, and then turns hard swings
//! its centre into the wall or the band before it faces the way it was sent. Turning on
//! the spot keeps the centre where it is; the next tick's command is judged again.

use crate::grid::{Cell, Grid};
use crate::robot::Pose;
use crate::robot::kinematics::{DriveParams, integrate, wrap_angle};
use std::f64::consts::PI;

/// The arc is checked every this fraction of a cell along it (1 mm at 5 cm cells; at least
/// 4 samples): a centre driving along a cell's edge clips a jamb's corner between coarser
/// samples (both traced with 5 mm).
const SAMPLE_CELLS: f64 = 0.02;

/// Whether the AMR's centre is in a free cell of `grid` (cells of `cell_size_m`).
fn free_at(grid: &Grid, cell_size_m: f64, x_m: f64, y_m: f64) -> bool {
    let (w, h) = (grid.width() as f64, grid.height() as f64);
    let (cx, cy) = (x_m / cell_size_m, y_m / cell_size_m);
    (0.0..w).contains(&cx)
        && (0.0..h).contains(&cy)
        && grid.is_free(Cell::new(cx.floor() as i32, cy.floor() as i32))
}

/// Where the guard looks: the grid, and the smallest gap to a patrol's disc enlarged to rho
/// (m, negative = within rho; infinite = none) of moving at a forward speed and turn rate
/// (m/s, rad/s; 0, 0 = standing) from the AMR's pose within the horizon.
pub struct Surroundings<'a> {
    pub grid: &'a Grid,
    pub cell_size_m: f64,
    pub patrol_gap: &'a dyn Fn(f64, f64) -> f64,
    /// Inside rho, also refuse a command that comes closer to a patrol than standing would.
    pub refuse_closer: bool,
}

/// The guard of one execution: it remembers the way it spins, so that a follower whose
/// turn flips from tick to tick beside a corner does not rock the AMR back and forth.
#[derive(Debug, Default)]
pub struct Guard {
    /// The way round (> 0 = right), the turn made so far, rad, and the last heading.
    spin: Option<(f64, f64, f64)>,
}

impl Guard {
    /// The command to send instead of `(left, right)` when that one is unsafe within
    /// `horizon_s` (see the module docs), or `None` when it is safe, when the AMR is
    /// already outside the free cells (nothing a spin could mend), or when standing would
    /// meet a patrol as well (the avoider's command stands then). The spin keeps the way
    /// round it started with: the command's, or `turn_sign` (> 0 = right) when the command
    /// goes straight. After a whole turn without a safe command it lets the command pass
    /// (a spin that frees nothing must not hold the AMR for ever) and starts afresh.
    pub fn check(
        &mut self,
        at: &Surroundings<'_>,
        drive: &DriveParams,
        pose: Pose,
        (left, right): (i16, i16),
        horizon_s: f64,
        turn_sign: f64,
    ) -> Option<(i16, i16)> {
        if !unsafe_command(at, drive, pose, (left, right), horizon_s) {
            self.spin = None;
            return None;
        }
        let sign = match &mut self.spin {
            Some((sign, turned, last)) => {
                *turned += wrap_angle(pose.heading_rad - *last).abs();
                *last = pose.heading_rad;
                if *turned >= 2.0 * PI {
                    self.spin = None;
                    return None;
                }
                *sign
            }
            None => {
                let sign = match i32::from(left) - i32::from(right) {
                    0 if turn_sign == 0.0 => return Some((0, 0)),
                    0 => turn_sign.signum(),
                    d => f64::from(d.signum()),
                };
                self.spin = Some((sign, 0.0, pose.heading_rad));
                sign
            }
        };
        // As fast as the command turned, at least just above the dead band so the wheels
        // move.
        let half = ((i32::from(left) - i32::from(right)).abs() / 2)
            .max(i32::from(drive.dead_band) + 10)
            .min(255) as i16;
        let m = if sign > 0.0 { half } else { -half };
        Some((m, -m))
    }
}

/// Whether `(left, right)` is unsafe within `horizon_s` from `pose` (see the module docs).
fn unsafe_command(
    at: &Surroundings<'_>,
    drive: &DriveParams,
    pose: Pose,
    (left, right): (i16, i16),
    horizon_s: f64,
) -> bool {
    let (grid, cell_size_m) = (at.grid, at.cell_size_m);
    if horizon_s <= 0.0 || !free_at(grid, cell_size_m, pose.x_m, pose.y_m) {
        return false;
    }
    let (v, omega) = drive.body_velocity(drive.wheel_speed_mps(left), drive.wheel_speed_mps(right));
    if v <= 0.0 {
        // Spinning or reversing: reversing is never commanded by the follower.
        return false;
    }
    let samples = ((v * horizon_s) / (SAMPLE_CELLS * cell_size_m))
        .ceil()
        .clamp(4.0, 1000.0);
    let static_safe = (1..=samples as u32).all(|k| {
        let p = integrate(pose, v, omega, horizon_s * f64::from(k) / samples);
        free_at(grid, cell_size_m, p.x_m, p.y_m)
    });
    if !static_safe {
        return true;
    }
    // Within rho where standing is not; or, standing within rho as well, closer still (a
    // robot a passing patrol grazes must not drive into it). Spinning keeps standing's gap.
    let moving = (at.patrol_gap)(v, omega);
    if moving >= 0.0 {
        return false;
    }
    let standing = (at.patrol_gap)(0.0, 0.0);
    standing >= 0.0 || (at.refuse_closer && moving < standing)
}

/// Whether the straight run of `check_m` from `amr` along heading `h` keeps at least
/// `clearance_m` from blocked cells and the map edge (sampled every quarter cell; the
/// first sample a quarter cell out, so a robot already near a wall may still turn away):
/// the avoider's test of a turn.
pub fn heading_free(
    grid: &Grid,
    cell_size_m: f64,
    amr: Pose,
    h: f64,
    check_m: f64,
    clearance_m: f64,
) -> bool {
    let cs = cell_size_m;
    let r = clearance_m.max(0.0);
    let steps = (check_m / (0.25 * cs)).ceil().max(1.0) as usize;
    let (s, c) = h.sin_cos();
    let (w, hgt) = (grid.width() as f64 * cs, grid.height() as f64 * cs);
    (1..=steps).all(|k| {
        let d = check_m * k as f64 / steps as f64;
        let (x, y) = (amr.x_m + d * c, amr.y_m + d * s);
        if x - r < 0.0 || y - r < 0.0 || x + r >= w || y + r >= hgt {
            return false;
        }
        let (x0, x1) = (((x - r) / cs).floor() as i32, ((x + r) / cs).floor() as i32);
        let (y0, y1) = (((y - r) / cs).floor() as i32, ((y + r) / cs).floor() as i32);
        (y0..=y1).all(|cy| {
            (x0..=x1).all(|cx| {
                if grid.is_free(Cell::new(cx, cy)) {
                    return true;
                }
                let nx = x.clamp(f64::from(cx) * cs, f64::from(cx + 1) * cs);
                let ny = y.clamp(f64::from(cy) * cs, f64::from(cy + 1) * cs);
                (nx - x).hypot(ny - y) >= r && r > 0.0
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 5 x 5 cells of 0.05 m, the top row blocked.
    fn walled() -> Grid {
        Grid::from_ascii(&["#####", ".....", ".....", ".....", "....."])
    }

    fn at(x_m: f64, y_m: f64, heading_rad: f64) -> Pose {
        Pose {
            x_m,
            y_m,
            heading_rad,
        }
    }

    fn no_patrol(_: f64, _: f64) -> f64 {
        f64::INFINITY
    }

    fn walls(g: &Grid) -> Surroundings<'_> {
        Surroundings {
            grid: g,
            cell_size_m: 0.05,
            patrol_gap: &no_patrol,
            refuse_closer: true,
        }
    }

    #[test]
    fn a_hard_turn_at_a_wall_becomes_a_spin_the_same_way() {
        let g = walled();
        let d = DriveParams::default();
        // 1.2 cm below the wall, facing it, turning right hard (a traced dyn-rooms hit).
        let pose = at(0.125, 0.062, -1.3);
        let spin = Guard::default()
            .check(&walls(&g), &d, pose, (200, 0), 0.1, 0.0)
            .expect("guarded");
        assert!(spin.0 > 0 && spin.1 == -spin.0, "{spin:?}");
        let left = Guard::default()
            .check(&walls(&g), &d, pose, (0, 200), 0.1, 0.0)
            .expect("guarded");
        assert!(left.0 < 0 && left.1 == -left.0, "{left:?}");
    }

    #[test]
    fn a_command_that_keeps_the_centre_free_passes_unchanged() {
        let g = walled();
        let d = DriveParams::default();
        // Along the wall, and away from it.
        let w = walls(&g);
        assert_eq!(
            Guard::default().check(&w, &d, at(0.125, 0.075, 0.0), (100, 100), 0.1, 0.0),
            None
        );
        assert_eq!(
            Guard::default().check(&w, &d, at(0.125, 0.062, 1.57), (200, 0), 0.1, 0.0),
            None
        );
        // Off: no horizon.
        assert_eq!(
            Guard::default().check(&w, &d, at(0.125, 0.062, -1.3), (200, 0), 0.0, 0.0),
            None
        );
    }

    #[test]
    fn straight_at_the_map_edge_spins_toward_the_aim_or_stops() {
        let g = walled();
        let d = DriveParams::default();
        let pose = at(0.24, 0.125, 0.0);
        let spin = Guard::default()
            .check(&walls(&g), &d, pose, (100, 100), 0.1, -1.0)
            .expect("guarded");
        assert!(spin.0 < 0, "{spin:?}");
        assert_eq!(
            Guard::default().check(&walls(&g), &d, pose, (100, 100), 0.1, 0.0),
            Some((0, 0))
        );
    }

    #[test]
    fn the_spin_keeps_its_way_round_and_gives_up_after_a_whole_turn() {
        let g = walled();
        let d = DriveParams::default();
        let w = walls(&g);
        let mut guard = Guard::default();
        let pose = |h: f64| at(0.125, 0.062, h);
        let first = guard
            .check(&w, &d, pose(-1.3), (200, 0), 0.1, 0.0)
            .expect("guarded");
        assert!(first.0 > 0);
        // The follower now turns the other way: the spin keeps to the right.
        let again = guard
            .check(&w, &d, pose(-1.2), (0, 200), 0.1, 0.0)
            .expect("guarded");
        assert!(again.0 > 0, "{again:?}");
        // A whole turn later with nothing safe, the command passes once.
        let mut h = -1.2;
        let mut passed = false;
        for _ in 0..100 {
            h += 0.1;
            if guard
                .check(&w, &d, pose(-1.3 + (h % 0.2)), (200, 0), 0.1, 0.0)
                .is_none()
            {
                passed = true;
                break;
            }
        }
        assert!(passed);
    }

    #[test]
    fn an_arc_into_a_patrol_spins_unless_standing_meets_it_as_closely() {
        let g = Grid::new(10, 10);
        let d = DriveParams::default();
        let pose = at(0.25, 0.25, 0.0);
        let guarded = |gap: &dyn Fn(f64, f64) -> f64, refuse_closer: bool| {
            let s = Surroundings {
                grid: &g,
                cell_size_m: 0.05,
                patrol_gap: gap,
                refuse_closer,
            };
            Guard::default()
                .check(&s, &d, pose, (240, -40), 0.1, 0.0)
                .is_some()
        };
        // Moving comes within rho, standing does not: spin.
        let moving = |v: f64, _: f64| if v > 0.0 { -0.01 } else { 0.02 };
        assert!(guarded(&moving, true));
        assert!(guarded(&moving, false));
        // Both within rho, moving closer: spin, unless only entering rho is refused.
        let closer = |v: f64, _: f64| if v > 0.0 { -0.03 } else { -0.005 };
        assert!(guarded(&closer, true));
        assert!(!guarded(&closer, false));
        // Both within rho, moving away: the command stands.
        let away = |v: f64, _: f64| if v > 0.0 { -0.001 } else { -0.005 };
        assert!(!guarded(&away, true));
        // Clear either way.
        assert!(!guarded(&no_patrol, true));
    }
}
