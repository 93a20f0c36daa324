//! Least-squares fits of the drive model (`robot::kinematics`): a wheel's speed is linear
//! in the motor command above a dead band, `v = g (|c| - d)` for `|c| > d`, else 0; the
//! top speed is `g (255 - d)`; a spin on the spot turns at `2 v / b` (wheel base `b`).

use crate::robot::kinematics::FULL_COMMAND;

/// A wheel speed measured at a motor command.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SpeedSample {
    /// |command|, motor units.
    pub command: f64,
    /// |speed|, m/s.
    pub speed_mps: f64,
}

/// The fitted dead-band model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DeadBandFit {
    /// Commands up to this do not move the wheel, motor units.
    pub dead_band: f64,
    /// m/s per motor unit above the dead band.
    pub gain: f64,
    /// The speed at full command, m/s.
    pub top_speed_mps: f64,
    /// Root-mean-square residual of the speeds, m/s.
    pub rms_mps: f64,
}

/// Resolution of the dead band search, motor units.
const DEAD_BAND_STEP: f64 = 0.01;

/// Fit `v = g max(0, c - d)` to `samples` by least squares: for each dead band `d` on a
/// [`DEAD_BAND_STEP`] grid below the largest command, the best `g` is closed-form; the
/// `d` with the least squared error wins (the error is piecewise smooth in `d`, so a grid
/// finds its minimum where a gradient method would stop at a kink). `None` with fewer
/// than two commands that moved the car.
pub fn dead_band(samples: &[SpeedSample]) -> Option<DeadBandFit> {
    // In one order, so the sums (and the fit, to the last bit) do not depend on the
    // order the drives were made in.
    let mut samples = samples.to_vec();
    samples.sort_by(|a, b| {
        (a.command.total_cmp(&b.command)).then(a.speed_mps.total_cmp(&b.speed_mps))
    });
    let samples = &samples[..];
    let moving = samples.iter().filter(|s| s.speed_mps > 0.0).count();
    let top = samples.iter().map(|s| s.command).fold(0.0, f64::max);
    if moving < 2 || top <= 0.0 {
        return None;
    }
    let sse_at = |d: f64| {
        let (mut xv, mut xx) = (0.0, 0.0);
        for s in samples {
            let x = (s.command - d).max(0.0);
            xv += x * s.speed_mps;
            xx += x * x;
        }
        let g = if xx > 0.0 { (xv / xx).max(0.0) } else { 0.0 };
        let sse: f64 = samples
            .iter()
            .map(|s| (s.speed_mps - g * (s.command - d).max(0.0)).powi(2))
            .sum();
        (sse, g)
    };
    let steps = (top / DEAD_BAND_STEP).floor() as usize;
    let (mut best_d, (mut best_sse, mut best_g)) = (0.0, sse_at(0.0));
    for i in 1..steps {
        let d = i as f64 * DEAD_BAND_STEP;
        let (sse, g) = sse_at(d);
        if sse < best_sse {
            (best_d, best_sse, best_g) = (d, sse, g);
        }
    }
    Some(DeadBandFit {
        dead_band: best_d,
        gain: best_g,
        top_speed_mps: best_g * (f64::from(FULL_COMMAND) - best_d),
        rms_mps: (best_sse / samples.len() as f64).sqrt(),
    })
}

impl DeadBandFit {
    /// The model's wheel speed at `command` (its magnitude), m/s.
    pub fn speed_mps(&self, command: f64) -> f64 {
        self.gain * (command.abs() - self.dead_band).max(0.0)
    }
}

/// A spin on the spot: the wheel speed the fit predicts and the turn rate measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TurnSample {
    pub command: f64,
    pub wheel_speed_mps: f64,
    pub turn_rad_s: f64,
}

/// The wheel base that fits `omega = 2 v / b` best (least squares in `1 / b`), m; `None`
/// without a turn.
pub fn wheel_base(samples: &[TurnSample]) -> Option<f64> {
    let (mut num, mut den) = (0.0, 0.0);
    for s in samples {
        let x = 2.0 * s.wheel_speed_mps;
        num += x * s.turn_rad_s.abs();
        den += x * x;
    }
    (num > 0.0 && den > 0.0).then(|| den / num)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(d: f64, top: f64, commands: &[f64]) -> Vec<SpeedSample> {
        let g = top / (255.0 - d);
        commands
            .iter()
            .map(|&c| SpeedSample {
                command: c,
                speed_mps: g * (c - d).max(0.0),
            })
            .collect()
    }

    #[test]
    fn an_exact_model_is_recovered_with_or_without_still_points() {
        for (d, top) in [(20.0, 1.2966), (35.0, 0.9), (7.5, 1.6)] {
            let f = dead_band(&samples(d, top, &[10.0, 40.0, 80.0, 160.0, 255.0])).unwrap();
            assert!((f.dead_band - d).abs() <= DEAD_BAND_STEP, "{d}: {f:?}");
            assert!((f.top_speed_mps - top).abs() < 1e-3 * top, "{top}: {f:?}");
            assert!(f.rms_mps < 1e-6);
        }
        // A single moving point cannot fix both.
        assert!(dead_band(&samples(20.0, 1.0, &[10.0, 100.0])).is_none());
    }

    #[test]
    fn a_noisy_model_is_recovered_within_its_noise_and_the_order_does_not_matter() {
        let mut s = samples(30.0, 1.1, &[40.0, 60.0, 90.0, 130.0, 190.0, 255.0]);
        for (i, x) in s.iter_mut().enumerate() {
            x.speed_mps += if i % 2 == 0 { 0.004 } else { -0.004 };
        }
        let f = dead_band(&s).unwrap();
        assert!((f.dead_band - 30.0).abs() < 1.5, "{f:?}");
        assert!((f.top_speed_mps - 1.1).abs() < 0.02, "{f:?}");
        s.reverse();
        assert_eq!(dead_band(&s), Some(f));
    }

    #[test]
    fn the_wheel_base_of_exact_spins() {
        let turns: Vec<TurnSample> = [0.1, 0.3]
            .iter()
            .map(|&v| TurnSample {
                command: 0.0,
                wheel_speed_mps: v,
                turn_rad_s: -2.0 * v / 0.085,
            })
            .collect();
        assert!((wheel_base(&turns).unwrap() - 0.085).abs() < 1e-12);
        assert_eq!(wheel_base(&[]), None);
    }
}
