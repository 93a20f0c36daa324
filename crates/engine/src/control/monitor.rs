//! The collision monitor (Nav2's, in its "approach" model): a safety layer under any local
//! controller. The command is rolled out with the differential drive's kinematics for
//! `time_s`; if the AMR's centre would leave the free cells within it, the forward speed
//! is cut (a half, a quarter, none) until the roll-out stays free, the turn rate kept, so
//! that the AMR turns toward its line instead of driving into a wall's corner. A line
//! follower swings a centimetre or two about its line, and a route that rounds a corner
//! passes a quarter cell from it.

use super::clearance::Clearance;
use super::wheel_commands;
use crate::grid::Grid;
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::Pose;
use crate::robot::kinematics::{Arcs, DriveParams};

/// How far the monitor keeps the centre from blocked cells, m (CHOICE 0.005: the
/// controllers' commands are whole motor units, so the robot drives a little off its arc).
const CLEARANCE_M: f64 = 0.005;

/// `[execution.monitor]`.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MonitorParams {
    /// How far ahead a command is rolled out, s (CHOICE 0.3, six control periods; 0 = off).
    pub time_s: f64,
}

impl Default for MonitorParams {
    fn default() -> Self {
        MonitorParams { time_s: 0.3 }
    }
}

impl MonitorParams {
    pub const RANGES: RangeTable = RangeTable {
        keys: &[KeyRange::real("time_s", 0.0, 10.0, "s; 0 = off")],
        tables: &[],
    };
}

/// The monitor of one execution: [`MonitorParams`] over one grid, with what the grid alone
/// decides worked out once.
pub struct Monitor {
    p: MonitorParams,
    cell_size_m: f64,
    /// The samples' test.
    near: Clearance,
    /// Points this far from every blocked cell keep any roll-out of up to `far_m -
    /// CLEARANCE_M` of travel free without a sample.
    far: Clearance,
    far_m: f64,
}

impl Monitor {
    /// For the AMR on `grid` at up to `cruise_mps` (faster commands are sampled).
    pub fn new(p: &MonitorParams, grid: &Grid, cell_size_m: f64, cruise_mps: f64) -> Self {
        let far_m = 1.5 * cruise_mps * p.time_s + CLEARANCE_M;
        Monitor {
            p: p.clone(),
            cell_size_m,
            near: Clearance::new(grid, cell_size_m, CLEARANCE_M),
            far: Clearance::open_only(grid, cell_size_m, far_m),
            far_m,
        }
    }

    /// The wheel commands `(left, right)` for the AMR at `pose`, slowed if the command
    /// would take its centre off the free cells within `time_s`; `None`: unchanged.
    pub fn check(
        &self,
        drive: &DriveParams,
        pose: Pose,
        (left, right): (i16, i16),
    ) -> Option<(i16, i16)> {
        let time_s = self.p.time_s;
        if time_s <= 0.0 || (left == 0 && right == 0) {
            return None;
        }
        let (v, omega) =
            drive.body_velocity(drive.wheel_speed_mps(left), drive.wheel_speed_mps(right));
        // Every point of the roll-out lies within its travel of the start.
        if v.abs() * time_s + CLEARANCE_M + 1e-9 <= self.far_m
            && self.far.surely_clear((pose.x_m, pose.y_m))
        {
            return None;
        }
        let cs = self.cell_size_m;
        let arcs = Arcs::from(pose);
        let free = |v: f64| {
            // Four samples a cell of travel, at least six.
            let n = ((v.abs() * time_s) / (0.25 * cs)).ceil().max(6.0) as u32;
            (1..=n).all(|i| {
                let q = arcs.position(v, omega, time_s * f64::from(i) / f64::from(n));
                self.near.clear(q, cs)
            })
        };
        if free(v) {
            return None;
        }
        let v = [0.5, 0.25]
            .into_iter()
            .map(|f| f * v)
            .find(|&s| free(s))
            .unwrap_or(0.0);
        Some(wheel_commands(drive, v, omega))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Cell;

    #[test]
    fn a_command_into_a_wall_is_slowed_to_a_turn_and_a_clear_one_passes() {
        // A wall at x = 5 (0.25 m) across the whole grid; the AMR 1.5 cm before it, heading
        // at it: even a quarter of its speed reaches the wall within 0.3 s.
        let mut g = Grid::new(10, 10);
        for y in 0..10 {
            g.set_blocked(Cell::new(5, y), true);
        }
        let d = DriveParams::default();
        let at_wall = Pose {
            x_m: 0.235,
            y_m: 0.25,
            heading_rad: 0.0,
        };
        let m = Monitor::new(&MonitorParams::default(), &g, 0.05, 0.44);
        let (l, r) = m
            .check(&d, at_wall, (120, 80))
            .expect("slowed before the wall");
        // The turn is kept, the forward part gone (within a motor unit's rounding).
        let (v, w) = d.body_velocity(d.wheel_speed_mps(l), d.wheel_speed_mps(r));
        assert!(v.abs() < 0.01, "{v}");
        assert!(w > 0.0, "{w}");
        // Heading away from it: unchanged. Off: unchanged.
        let away = Pose {
            heading_rad: std::f64::consts::PI,
            ..at_wall
        };
        assert_eq!(m.check(&d, away, (120, 80)), None);
        let off = Monitor::new(&MonitorParams { time_s: 0.0 }, &g, 0.05, 0.44);
        assert_eq!(off.check(&d, at_wall, (120, 80)), None);
        // Far from the wall and the edges (the wall 0.1 m off, at most 0.2 m of travel
        // looked at): clear by its cell alone.
        let open = Grid::new(20, 20);
        let m = Monitor::new(&MonitorParams::default(), &open, 0.05, 0.44);
        let middle = Pose {
            x_m: 0.5,
            y_m: 0.5,
            heading_rad: 0.0,
        };
        assert!(m.far.surely_clear((middle.x_m, middle.y_m)));
        assert_eq!(m.check(&d, middle, (120, 80)), None);
        assert!(!m.far.surely_clear((0.1, 0.5)), "0.1 m from the map's edge");
    }
}
