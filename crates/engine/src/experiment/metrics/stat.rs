//! A metric's statistics over runs, and the paper's improvement %.

use serde::Serialize;

/// Count, mean, sample standard deviation, min and max of a metric over runs. A value no
/// run measured is NaN here and `null` in JSON (serde_json writes non-finite floats as
/// `null`): all four with no value, `std` with one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Runs that contributed a value.
    pub n: u32,
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

impl Stat {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Stat {
        let v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return Stat {
                n: 0,
                mean: f64::NAN,
                std: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
            };
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        // Sample std (n - 1): the runs are a sample of the seeds one could have drawn; one
        // run says nothing about the spread.
        let std = if v.len() > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            f64::NAN
        };
        Stat {
            n: v.len() as u32,
            mean,
            std,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// Half-width of the 95 % confidence interval of the mean (Student's t with n - 1
    /// degrees of freedom); NaN below two values.
    pub fn ci95(&self) -> f64 {
        if self.n < 2 {
            return f64::NAN;
        }
        t975(self.n - 1) * self.std / f64::from(self.n).sqrt()
    }
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom: the printed table up to
/// 30, then the Cornish-Fisher expansion around the normal quantile (error below 1e-3).
pub fn t975(df: u32) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df as usize - 1],
        _ => {
            let z = 1.959_964f64;
            let d = f64::from(df);
            z + (z.powi(3) + z) / (4.0 * d)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * d * d)
        }
    }
}

/// Improvement % of a baseline against the reference, as in the paper's Tables 6-16:
/// (baseline - reference) / baseline * 100, shown in the baseline's row (0 for the
/// reference itself), for a metric where lower is better.
pub fn improvement_pct(baseline: f64, reference: f64) -> f64 {
    if baseline == 0.0 || !baseline.is_finite() || !reference.is_finite() {
        return f64::NAN;
    }
    (baseline - reference) / baseline * 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_uses_sample_std() {
        let s = Stat::of([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(s.mean, 5.0);
        assert!((s.std - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!((s.min, s.max), (2.0, 9.0));
        assert_eq!(s.n, 8);
        let one = Stat::of([3.0]);
        assert_eq!((one.n, one.mean), (1, 3.0));
        assert!(one.std.is_nan(), "one run has no spread");
        assert!(one.ci95().is_nan());
        assert!(Stat::of([]).mean.is_nan());
    }

    #[test]
    fn ci95_uses_student_t() {
        // Two values 1 and 3: mean 2, s = sqrt 2, half-width 12.706 * sqrt 2 / sqrt 2.
        assert!((Stat::of([1.0, 3.0]).ci95() - 12.706).abs() < 1e-9);
        // The expansion past the table meets the printed values (df 40: 2.021, 120: 1.980).
        assert!((t975(40) - 2.021).abs() < 1e-3);
        assert!((t975(120) - 1.980).abs() < 1e-3);
        assert!(t975(31) < t975(30) && t975(31) > t975(40));
    }

    #[test]
    fn improvement_matches_paper_table_7() {
        // Paper Table 7: QL 0.9295 s, DMMTQL 0.0785 s -> 91.55 %.
        assert!((improvement_pct(0.9295, 0.0785) - 91.55).abs() < 0.01);
        // Paper Table 16: QL 39.75, DOQL 40.32 -> -1.43 (the paper prints -1.00; its own
        // arithmetic). The formula is the paper's caption; we keep it.
        assert!(improvement_pct(39.75, 40.32) < 0.0);
        assert_eq!(improvement_pct(5.0, 5.0), 0.0);
    }
}
