//! The execution metrics (paper sec. 4, Eq. 5), accumulated tick by tick: distance
//! travelled over the AMR's observed positions, deviation from the planned path, the
//! clearance to the dynamic obstacles, and the thinned trajectory.

use super::outcome::{ExecutionOutcome, TRAJECTORY_STEP_RADII};
use crate::control::route::distance_to_polyline_near;
use crate::robot::Pose;

pub(crate) struct Meter {
    planned: Vec<(f64, f64)>,
    amr_radius_m: f64,
    obstacle_radius_m: f64,
    last: Option<(f64, f64)>,
    distance_m: f64,
    deviation_sum: f64,
    max_deviation_m: f64,
    /// The planned segment nearest the last position.
    nearest: usize,
}

impl Meter {
    /// Deviation is measured from `planned` (the plan's cell centres, m).
    pub fn new(planned: Vec<(f64, f64)>, amr_radius_m: f64, obstacle_radius_m: f64) -> Self {
        Meter {
            planned,
            amr_radius_m,
            obstacle_radius_m,
            last: None,
            distance_m: 0.0,
            deviation_sum: 0.0,
            max_deviation_m: 0.0,
            nearest: 0,
        }
    }

    /// Take one observation into `out`; returns the AMR's deviation from the plan, m.
    pub fn observe(&mut self, out: &mut ExecutionOutcome, poses: &[Pose]) -> f64 {
        let amr = poses[0];
        let here = (amr.x_m, amr.y_m);
        if let Some(p) = self.last {
            self.distance_m += (here.0 - p.0).hypot(here.1 - p.1);
        }
        self.last = Some(here);
        let step = TRAJECTORY_STEP_RADII * self.amr_radius_m;
        let far = out
            .trajectory_m
            .last()
            .is_none_or(|&[x, y]| (here.0 - x).hypot(here.1 - y) >= step);
        if far {
            out.trajectory_m.push([here.0, here.1]);
        }
        let (deviation, nearest) = distance_to_polyline_near(here, &self.planned, self.nearest);
        self.nearest = nearest;
        self.deviation_sum += deviation;
        self.max_deviation_m = self.max_deviation_m.max(deviation);
        for o in &poses[1..] {
            let gap = (o.x_m - amr.x_m).hypot(o.y_m - amr.y_m)
                - self.amr_radius_m
                - self.obstacle_radius_m;
            out.min_clearance_m = Some(out.min_clearance_m.map_or(gap, |m: f64| m.min(gap)));
        }
        out.ticks += 1;
        deviation
    }

    /// Fill in the measured values once the execution ended; nothing when it never
    /// observed the robots (the values stay unmeasured).
    pub fn finish(&self, out: &mut ExecutionOutcome, px_per_m: f64) {
        let Some(last) = self.last else {
            return;
        };
        if out.trajectory_m.last() != Some(&[last.0, last.1]) {
            out.trajectory_m.push([last.0, last.1]);
        }
        out.distance_m = Some(self.distance_m);
        out.distance_px = Some(self.distance_m * px_per_m);
        out.max_deviation_m = Some(self.max_deviation_m);
        out.mean_deviation_m = Some(self.deviation_sum / out.ticks.max(1) as f64);
    }
}
