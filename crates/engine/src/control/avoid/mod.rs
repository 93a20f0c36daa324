//! Dynamic-obstacle avoidance by the collision cone (seed sec. 4.5, Eq. 15-21, after the
//! seed's ref. [55]), judged by prediction along the patrols' known lines.
//!
//! R is the AMR, O an obstacle. The obstacle's radius is enlarged by the AMR's
//! (rho = r_O + r_R, plus `safety_margin_m`, CHOICE). theta is the direction of the line of
//! sight R->O, d its length; mu = asin(rho / d) (CHOICE: the half-angle of the cone of
//! tangents; pi/2 once d <= rho). The relative velocity is dv = v_R - v_O (Eq. 15 gives
//! its components along and across the line of sight) and gamma = |angle(dv) - theta|
//! (Eq. 16). A collision is ahead when gamma < mu while closing; the AMR is safe while
//! gamma > mu.
//!
//! Eq. 21: a change of speed dv_a and heading d_alpha changes the relative-velocity angle
//! by `d_gamma = (-dv_a sin phi - v_a d_alpha cos phi) / |dv|`, phi as in Eq. 20.
//!
//! CHOICE, response (docs/algorithms.md, "Execution"). The cone's test assumes constant
//! velocities; the patrols follow known lines and turn at their ends, and the AMR follows
//! a bending route, so every candidate motion is judged by predicting both over
//! `horizon_s` ([`predict`]): the first time they come within rho is its conflict.
//! - Follow the route at cruise speed when that is predicted clear.
//! - Else slow down along the route: the speed Eq. 21 gives at constant heading (d_alpha
//!   = 0) for gamma = mu + `gamma_margin_rad` against the first patrol in conflict, then
//!   `slow_steps` evenly lower speeds down to a stop (below `min_speed_mps` is a stop):
//!   the fastest clear one. Waiting outside a crossing patrol's band is how the AMR lets
//!   it pass; stopping where a patrol will run into it is never clear.
//! - Else turn: the heading changes Eq. 21 gives (speed kept, dv_a = 0) for gamma = mu +
//!   margin on either side, refined by `newton_steps` more applications at the new
//!   heading; the side kept for the same patrol last tick first, then the smaller; at
//!   most `max_turn_rad`, never into static obstacles (the caller's `heading_free`).
//! - Else escape: `escape_headings` evenly spaced headings, the one nearest the wanted
//!   heading first.
//! - With nothing clear: the candidate whose discs touch a patrol last, then the one
//!   whose conflict comes last (`touch_fallback`): inside rho the margin is lost anyway,
//!   and a robot a passing patrol would only graze standing still must not drive into it.
//!
//! Angles follow the world frame (from +x toward +y, clockwise on the screen): the
//! equations hold in any consistently oriented frame, so a positive heading change is a
//! right turn here.

mod cone;
mod decide;
mod predict;

pub use cone::{Cone, Encounter, Motion, eq20_phi, eq21_delta_gamma};
pub use decide::{Avoidance, Scene, arc_gap_m, decide, heading_conflict_s, route_conflict_s};
pub use predict::PatrolTrack;

/// Avoidance parameters (`[execution.avoid]`; the defaults are our CHOICE).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AvoidParams {
    /// Avoid at all (default true).
    pub enabled: bool,
    /// Added to rho = r_O + r_R, m (default 0.03).
    pub safety_margin_m: f64,
    /// Aim for gamma = mu + this, rad (default 0.1).
    pub gamma_margin_rad: f64,
    /// Largest Eq. 21 turn, rad (default 0.785, 45 degrees).
    pub max_turn_rad: f64,
    /// How far ahead candidates are predicted, s (default 2).
    pub horizon_s: f64,
    /// Time step of the prediction, s (default 0.1).
    pub predict_step_s: f64,
    /// Predict patrols along their known lines, turning at the ends (default true); false
    /// = at constant velocity, the cone's own assumption.
    pub predict_along_lines: bool,
    /// Floor of the AMR speed in Eq. 21 (a stopped robot still turns), and the slowest
    /// speed that is not a stop (the motors' dead band), m/s (default 0.1).
    pub min_speed_mps: f64,
    /// A turn is refused when the straight run of this length along the new heading
    /// leaves the free cells, m (default 0.1).
    pub turn_check_m: f64,
    /// ... or passes closer than this to a blocked cell or the map edge, m (default 0.02).
    pub turn_clearance_m: f64,
    /// Extra Eq. 21 refinements of a turn at the new heading (default 2).
    pub newton_steps: u32,
    /// Lower speeds tried after Eq. 21's slow-down, evenly spaced down to 0 (default 4).
    pub slow_steps: u32,
    /// Headings tried by the escape, evenly spaced around the robot (default 24, the
    /// ring's 15 degrees).
    pub escape_headings: u32,
    /// With no candidate clear, rank them by when the discs would first touch a patrol,
    /// then by when they come within rho (default true); false = by rho only.
    pub touch_fallback: bool,
}

impl AvoidParams {
    /// The valid range of every key of `[execution.avoid]` (see [`crate::ranges`]).
    pub const RANGES: crate::ranges::RangeTable = {
        use crate::ranges::KeyRange as K;
        use std::f64::consts::PI;
        crate::ranges::RangeTable {
            keys: &[
                K::real("safety_margin_m", 0.0, 10.0, "m"),
                K::real("gamma_margin_rad", 0.0, PI, "rad"),
                K::real("max_turn_rad", 0.0, PI, "rad"),
                K::above("horizon_s", 0.0, 60.0, "s"),
                K::real("predict_step_s", 0.001, 10.0, "s"),
                K::real("min_speed_mps", 0.0, 100.0, "m/s"),
                K::real("turn_check_m", 0.0, 100.0, "m"),
                K::real("turn_clearance_m", 0.0, 10.0, "m"),
                K::whole("newton_steps", 0, 100, ""),
                K::whole("slow_steps", 0, 1000, ""),
                K::whole("escape_headings", 0, 3600, ""),
            ],
            tables: &[],
        }
    };
}

impl Default for AvoidParams {
    fn default() -> Self {
        AvoidParams {
            enabled: true,
            safety_margin_m: 0.03,
            gamma_margin_rad: 0.1,
            max_turn_rad: std::f64::consts::FRAC_PI_4,
            horizon_s: 2.0,
            predict_step_s: 0.1,
            predict_along_lines: true,
            min_speed_mps: 0.1,
            turn_check_m: 0.1,
            turn_clearance_m: 0.02,
            newton_steps: 2,
            slow_steps: 4,
            escape_headings: 24,
            touch_fallback: true,
        }
    }
}
