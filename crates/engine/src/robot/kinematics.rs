//! Differential-drive kinematics of the Tiny:bit car (seed sec. 4.1).
//!
//! SEED: wheel diameter 0.04 m, 10.3167 rev/s at full speed, "so at most 1.2966 m/s".
//! (0.04 pi x 10.3167 is 1.29643; the seed prints 1.2966, and that printed top speed is
//! the parameter here, `max_speed_mps`.) CHOICE (docs/algorithms.md): wheel base 0.08 m; a motor
//! command maps linearly to wheel speed above a dead band of 20 on |command|:
//! `v = sign(c) (|c| - 20) / (255 - 20) v_max`, 0 inside the dead band.
//!
//! Frame (see [`crate::robot`]): x right, y down, heading from +x toward +y, so a positive
//! turn rate is clockwise on the screen, i.e. a right turn. A faster left wheel turns the
//! robot right: `omega = (v_left - v_right) / wheel_base`.
//!
//! Integration is exact for constant wheel speeds (a circular arc), written with nalgebra.

use super::Pose;
use nalgebra::{Rotation2, Vector2};
use std::f64::consts::PI;

/// Largest motor command magnitude the Tiny:bit accepts.
pub const FULL_COMMAND: i16 = 255;

/// Drive-train parameters. Defaults are the Tiny:bit's (seed sec. 4.1) and docs/algorithms.md's.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveParams {
    /// Wheel rim speed at full command 255, m/s (seed sec. 4.1: 1.2966, from a 0.04 m
    /// wheel at 10.3167 rev/s).
    pub max_speed_mps: f64,
    /// Distance between the two driven wheels, m (CHOICE: 0.08).
    pub wheel_base_m: f64,
    /// Commands with |command| <= dead_band do not move the wheel (CHOICE: 20).
    pub dead_band: i16,
}

impl Default for DriveParams {
    fn default() -> Self {
        DriveParams {
            max_speed_mps: 1.2966,
            wheel_base_m: 0.08,
            dead_band: 20,
        }
    }
}

impl DriveParams {
    /// The valid range of every key of `[execution.drive]` (see [`crate::ranges`]).
    pub const RANGES: crate::ranges::RangeTable = crate::ranges::RangeTable {
        keys: &[
            crate::ranges::KeyRange::above("max_speed_mps", 0.0, 100.0, "m/s"),
            crate::ranges::KeyRange::above("wheel_base_m", 0.0, 10.0, "m"),
            crate::ranges::KeyRange::whole("dead_band", 0, 254, "motor units"),
        ],
        tables: &[],
    };

    /// Wheel rim speed at full command, m/s.
    pub fn max_wheel_speed_mps(&self) -> f64 {
        self.max_speed_mps
    }

    /// Wheel speed for a motor command (clamped to -255..=255), m/s.
    pub fn wheel_speed_mps(&self, command: i16) -> f64 {
        let c = command.clamp(-FULL_COMMAND, FULL_COMMAND);
        let mag = c.unsigned_abs() as i16;
        if mag <= self.dead_band {
            return 0.0;
        }
        let frac = f64::from(mag - self.dead_band) / f64::from(FULL_COMMAND - self.dead_band);
        f64::from(c.signum()) * frac * self.max_wheel_speed_mps()
    }

    /// The (real-valued) command magnitude that gives `speed_mps` forward; the inverse of
    /// [`Self::wheel_speed_mps`] above the dead band. 0 for a speed of 0 or less.
    pub fn command_for_speed(&self, speed_mps: f64) -> f64 {
        if speed_mps <= 0.0 {
            return 0.0;
        }
        let frac = (speed_mps / self.max_wheel_speed_mps()).min(1.0);
        f64::from(self.dead_band) + frac * f64::from(FULL_COMMAND - self.dead_band)
    }

    /// Forward speed (m/s) and turn rate (rad/s, positive = right turn) of the body.
    pub fn body_velocity(&self, v_left_mps: f64, v_right_mps: f64) -> (f64, f64) {
        let v = 0.5 * (v_left_mps + v_right_mps);
        let omega = (v_left_mps - v_right_mps) / self.wheel_base_m;
        (v, omega)
    }
}

/// One car's own drive train where it differs from the others' (`[[robot.car_drive]]`,
/// written by `amrlab rig identify`): each key given replaces `[robot.drive]`'s for car
/// `car` (0 is the AMR, then each dynamic obstacle).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct CarDrive {
    pub car: u8,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed_mps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_base_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dead_band: Option<i16>,
}

impl CarDrive {
    /// The valid range of every key of a `[[robot.car_drive]]` table.
    pub const RANGES: crate::ranges::RangeTable = crate::ranges::RangeTable {
        keys: &[
            crate::ranges::KeyRange::whole("car", 0, 254, "robot index, 0 = the AMR"),
            crate::ranges::KeyRange::above("max_speed_mps", 0.0, 100.0, "m/s"),
            crate::ranges::KeyRange::above("wheel_base_m", 0.0, 10.0, "m"),
            crate::ranges::KeyRange::whole("dead_band", 0, 254, "motor units"),
        ],
        tables: &[],
    };
}

/// Car `k`'s drive train: `base` with the keys of `k`'s [`CarDrive`] (the last one for
/// `k`, when several name it).
pub fn drive_of(base: &DriveParams, cars: &[CarDrive], k: usize) -> DriveParams {
    let mut d = base.clone();
    for c in cars.iter().filter(|c| usize::from(c.car) == k) {
        d.max_speed_mps = c.max_speed_mps.unwrap_or(d.max_speed_mps);
        d.wheel_base_m = c.wheel_base_m.unwrap_or(d.wheel_base_m);
        d.dead_band = c.dead_band.unwrap_or(d.dead_band);
    }
    d
}

/// `a.rem_euclid(2 pi)` to the bit, without the library's `fmod` (a routine of some thirty
/// instructions on this target) for |a| < 4 pi, every angle the executor wraps: there the
/// remainder is `a` or `a` -+ 2 pi, both exact (Sterbenz), and a zero remainder keeps the
/// sign of `a`, as `fmod`'s does.
pub fn rem_two_pi(a: f64) -> f64 {
    const TAU: f64 = 2.0 * PI;
    let r = if a.abs() < TAU {
        a
    } else if a.abs() < 2.0 * TAU {
        let r = a - TAU.copysign(a);
        if r == 0.0 { 0.0f64.copysign(a) } else { r }
    } else {
        return a.rem_euclid(TAU);
    };
    if r < 0.0 { r + TAU } else { r }
}

/// Wrap an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = rem_two_pi(a);
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// Move a pose for `dt_s` seconds at forward speed `v_mps` and turn rate `omega_rad_s`,
/// exactly (a circular arc; a straight line when the turn rate is ~0).
pub fn integrate(pose: Pose, v_mps: f64, omega_rad_s: f64, dt_s: f64) -> Pose {
    BodyArc::new(v_mps, omega_rad_s, dt_s).end_from(pose)
}

/// One arc of [`integrate`] in the body frame, worked out once: the simulator drives each
/// robot along the same arc in every sub-step of an advance.
#[derive(Debug, Clone, Copy)]
pub struct BodyArc {
    /// Displacement in the body frame (x forward, y to the robot's right).
    body: Vector2<f64>,
    dtheta: f64,
}

impl BodyArc {
    pub fn new(v_mps: f64, omega_rad_s: f64, dt_s: f64) -> Self {
        let dtheta = omega_rad_s * dt_s;
        let body = if dtheta.abs() < 1e-9 {
            Vector2::new(v_mps * dt_s, 0.5 * v_mps * dt_s * dtheta)
        } else {
            let r = v_mps / omega_rad_s;
            Vector2::new(r * dtheta.sin(), r * (1.0 - dtheta.cos()))
        };
        BodyArc { body, dtheta }
    }

    /// The pose at the arc's end, started at `pose`.
    pub fn end_from(&self, pose: Pose) -> Pose {
        let (x_m, y_m) = Arcs::from(pose).end_of(self);
        Pose {
            x_m,
            y_m,
            heading_rad: wrap_angle(pose.heading_rad + self.dtheta),
        }
    }
}

/// [`integrate`]'s positions from one pose, its heading's rotation worked out once: a
/// roll-out samples many instants of the same arcs.
pub struct Arcs {
    pose: Pose,
    rotation: Rotation2<f64>,
}

impl From<Pose> for Arcs {
    fn from(pose: Pose) -> Self {
        Arcs {
            pose,
            rotation: Rotation2::new(pose.heading_rad),
        }
    }
}

impl Arcs {
    /// Where [`integrate`] puts the centre after `dt_s` (m).
    pub fn position(&self, v_mps: f64, omega_rad_s: f64, dt_s: f64) -> (f64, f64) {
        self.end_of(&BodyArc::new(v_mps, omega_rad_s, dt_s))
    }

    /// Where the centre is at the end of `arc` (m).
    fn end_of(&self, arc: &BodyArc) -> (f64, f64) {
        let world = self.rotation * arc.body;
        (self.pose.x_m + world.x, self.pose.y_m + world.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rem_two_pi_is_rem_euclid_to_the_bit() {
        let tau = 2.0 * PI;
        let near = |v: f64| {
            [
                v,
                v.next_up(),
                v.next_down(),
                -v,
                (-v).next_up(),
                (-v).next_down(),
            ]
        };
        let mut values: Vec<f64> = [0.0, PI, tau, 2.0 * tau, 3.0 * tau, 1e-300, 1e300]
            .into_iter()
            .flat_map(near)
            .chain([-0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN])
            .collect();
        values.extend((0..200_000).map(|i| (f64::from(i) - 1e5) * 1.37e-4));
        for a in values {
            let (fast, slow) = (rem_two_pi(a), a.rem_euclid(tau));
            assert!(
                fast.to_bits() == slow.to_bits() || fast.is_nan() && slow.is_nan(),
                "{a:e}"
            );
        }
    }

    #[test]
    fn full_command_is_1_2966_mps() {
        let d = DriveParams::default();
        assert!((d.max_wheel_speed_mps() - 1.2966).abs() < 1e-4);
        // The seed's perimeter x rps, to its printed precision.
        assert!((0.04 * PI * 10.3167 - d.max_speed_mps).abs() < 2e-4);
        let v = d.wheel_speed_mps(255);
        let (fwd, omega) = d.body_velocity(v, v);
        assert!((fwd - 1.2966).abs() < 1e-4, "{fwd}");
        assert_eq!(omega, 0.0);
        // One second straight ahead along +x.
        let p = integrate(Pose::default(), fwd, omega, 1.0);
        assert!((p.x_m - 1.2966).abs() < 1e-4 && p.y_m == 0.0);
    }

    #[test]
    fn dead_band_and_linear_map() {
        let d = DriveParams::default();
        assert_eq!(d.wheel_speed_mps(20), 0.0);
        assert_eq!(d.wheel_speed_mps(-20), 0.0);
        assert_eq!(d.wheel_speed_mps(1000), d.wheel_speed_mps(255));
        let half = d.wheel_speed_mps(20 + 235 / 2);
        assert!((half / d.max_wheel_speed_mps() - 117.0 / 235.0).abs() < 1e-12);
        assert_eq!(d.wheel_speed_mps(-100), -d.wheel_speed_mps(100));
        assert!((d.command_for_speed(d.wheel_speed_mps(100)) - 100.0).abs() < 1e-9);
    }

    #[test]
    fn a_car_drive_replaces_only_its_own_keys_of_its_own_car() {
        let base = DriveParams::default();
        let cars = [CarDrive {
            car: 1,
            max_speed_mps: Some(1.0),
            wheel_base_m: None,
            dead_band: Some(31),
        }];
        assert_eq!(drive_of(&base, &cars, 0), base);
        let d = drive_of(&base, &cars, 1);
        assert_eq!(
            (d.max_speed_mps, d.wheel_base_m, d.dead_band),
            (1.0, 0.08, 31)
        );
    }

    #[test]
    fn opposite_commands_turn_on_the_spot() {
        let d = DriveParams::default();
        let (v, omega) = d.body_velocity(d.wheel_speed_mps(150), d.wheel_speed_mps(-150));
        assert_eq!(v, 0.0);
        assert!(
            omega > 0.0,
            "left faster turns right (clockwise, toward +y)"
        );
        let start = Pose {
            x_m: 0.3,
            y_m: 0.2,
            heading_rad: 0.1,
        };
        let p = integrate(start, v, omega, 0.05);
        assert_eq!((p.x_m, p.y_m), (start.x_m, start.y_m));
        assert!((p.heading_rad - (0.1 + omega * 0.05)).abs() < 1e-12);
    }

    #[test]
    fn arc_is_exact() {
        // A quarter circle of radius 0.5 m turning right from +x ends at (0.5, 0.5), facing +y.
        let p = integrate(Pose::default(), 0.5 * PI / 2.0, PI / 2.0, 1.0);
        assert!((p.x_m - 0.5).abs() < 1e-12 && (p.y_m - 0.5).abs() < 1e-12);
        assert!((p.heading_rad - PI / 2.0).abs() < 1e-12);
        // Many small steps give the same as one.
        let mut q = Pose::default();
        for _ in 0..100 {
            q = integrate(q, 0.5 * PI / 2.0, PI / 2.0, 0.01);
        }
        assert!((q.x_m - p.x_m).abs() < 1e-12 && (q.y_m - p.y_m).abs() < 1e-12);
    }

    #[test]
    fn wrap() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
    }
}
