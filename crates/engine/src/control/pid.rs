//! The PID speed controller of seed sec. 4.4, Eq. 10-12.
//!
//! P = error, I = I + error, D = error - previous error (Eq. 10; the previous error of
//! the first tick is 0); PID = Kp P + Ki I + Kd D (Eq. 11); left = motor_initial + PID,
//! right = motor_initial - PID (Eq. 12), rounded and clamped to the Tiny:bit's -255..=255.

use crate::robot::kinematics::FULL_COMMAND;

/// PID gains and base speed. Defaults: the AMR's, seed Table 3.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// Base motor command of Eq. 12 (Tiny:bit units, 0..=255).
    pub motor_initial: f64,
}

impl PidGains {
    /// Seed Table 3: the AMR (Kp 20, Ki 0, Kd 3, motor initial 100).
    pub const AMR: PidGains = PidGains {
        kp: 20.0,
        ki: 0.0,
        kd: 3.0,
        motor_initial: 100.0,
    };
    /// Seed Table 4: a dynamic obstacle (Kp 20, Ki 0, Kd 3, motor initial 70).
    pub const OBSTACLE: PidGains = PidGains {
        kp: 20.0,
        ki: 0.0,
        kd: 3.0,
        motor_initial: 70.0,
    };
}

impl Default for PidGains {
    fn default() -> Self {
        PidGains::AMR
    }
}

/// PID state (Eq. 10).
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    pub gains: PidGains,
    integral: f64,
    previous_error: f64,
}

impl Pid {
    pub fn new(gains: PidGains) -> Self {
        Pid {
            gains,
            integral: 0.0,
            previous_error: 0.0,
        }
    }

    /// Eq. 10-11: the PID value for this tick's error.
    pub fn update(&mut self, error: f64) -> f64 {
        let p = error;
        self.integral += error;
        let d = error - self.previous_error;
        self.previous_error = error;
        self.gains.kp * p + self.gains.ki * self.integral + self.gains.kd * d
    }

    /// Forget the integral and make the next D term zero for `error` (a mode switch).
    pub fn reset_to(&mut self, error: f64) {
        self.integral = 0.0;
        self.previous_error = error;
    }

    pub fn previous_error(&self) -> f64 {
        self.previous_error
    }
}

/// Eq. 12: (left, right) motor commands from a base command and the PID value.
pub fn motor_commands(motor_initial: f64, pid_value: f64) -> (i16, i16) {
    let clamp = |v: f64| {
        v.round()
            .clamp(-f64::from(FULL_COMMAND), f64::from(FULL_COMMAND)) as i16
    };
    (
        clamp(motor_initial + pid_value),
        clamp(motor_initial - pid_value),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_10_to_12_exact() {
        let mut pid = Pid::new(PidGains {
            kp: 20.0,
            ki: 0.5,
            kd: 3.0,
            motor_initial: 100.0,
        });
        // error 2: P 2, I 2, D 2 -> 40 + 1 + 6 = 47
        assert_eq!(pid.update(2.0), 47.0);
        // error -1: P -1, I 1, D -3 -> -20 + 0.5 - 9 = -28.5
        assert_eq!(pid.update(-1.0), -28.5);
        assert_eq!(motor_commands(100.0, 47.0), (147, 53));
        assert_eq!(motor_commands(100.0, -28.5), (72, 129));
        assert_eq!(motor_commands(100.0, 400.0), (255, -255));
    }

    #[test]
    fn table_gains() {
        let mut amr = Pid::new(PidGains::AMR);
        assert_eq!(amr.update(1.0), 23.0);
        assert_eq!(amr.update(1.0), 20.0);
        assert_eq!(PidGains::OBSTACLE.motor_initial, 70.0);
    }
}
