//! The paper's metrics (seed sec. 4, Eq. 5-6) per run, and their aggregates over runs.

use serde::Serialize;

/// Mean, sample standard deviation, min and max of a metric over runs.
/// All four are `null` in JSON (NaN here) when no run contributes a value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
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
                mean: f64::NAN,
                std: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
            };
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        // Sample std (n - 1): the runs are a sample of the seeds one could have drawn.
        let std = if v.len() > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        Stat {
            mean,
            std,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// Improvement % of a baseline against the reference, as in the seed's Tables 6-16:
/// (baseline - reference) / baseline * 100, shown in the baseline's row (0 for the
/// reference itself). Lower is better for every metric it is applied to.
pub fn improvement_pct(baseline: f64, reference: f64) -> f64 {
    if baseline == 0.0 || !baseline.is_finite() || !reference.is_finite() {
        return f64::NAN;
    }
    (baseline - reference) / baseline * 100.0
}

/// The planning-level outcome of one run (seed's "simulated environment").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanningRecord {
    pub success: bool,
    /// Eq. 5 over the cells, in cells.
    pub path_length: f64,
    /// CPU seconds of the planning thread.
    pub planning_time_s: f64,
    pub episodes: u32,
    pub turns: u32,
    /// Collisions with dynamic obstacles (0 or 1: a collision ends the run).
    pub collisions: u32,
    pub failure: Option<String>,
}

/// Aggregates of the planning level over runs. Path length and turns average the
/// successful runs only: a failed run has no path to measure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanningSummary {
    /// Eq. 6: successful runs / runs.
    pub success_rate: f64,
    /// Runs with a collision / runs (0 on static maps).
    pub collision_rate: f64,
    pub path_length: Stat,
    pub planning_time_s: Stat,
    pub episodes: Stat,
    pub turns: Stat,
}

impl PlanningSummary {
    pub fn of(records: &[&PlanningRecord]) -> Self {
        let ok: Vec<&&PlanningRecord> = records.iter().filter(|r| r.success).collect();
        PlanningSummary {
            success_rate: if records.is_empty() {
                f64::NAN
            } else {
                ok.len() as f64 / records.len() as f64
            },
            collision_rate: if records.is_empty() {
                f64::NAN
            } else {
                records.iter().filter(|r| r.collisions > 0).count() as f64 / records.len() as f64
            },
            path_length: Stat::of(ok.iter().map(|r| r.path_length)),
            planning_time_s: Stat::of(records.iter().map(|r| r.planning_time_s)),
            episodes: Stat::of(records.iter().map(|r| f64::from(r.episodes))),
            turns: Stat::of(ok.iter().map(|r| f64::from(r.turns))),
        }
    }
}

/// Improvement % of each lower-is-better planning metric against the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanningImprovement {
    pub path_length: f64,
    pub planning_time_s: f64,
    pub episodes: f64,
    pub turns: f64,
}

impl PlanningImprovement {
    pub fn of(baseline: &PlanningSummary, reference: &PlanningSummary) -> Self {
        PlanningImprovement {
            path_length: improvement_pct(baseline.path_length.mean, reference.path_length.mean),
            planning_time_s: improvement_pct(
                baseline.planning_time_s.mean,
                reference.planning_time_s.mean,
            ),
            episodes: improvement_pct(baseline.episodes.mean, reference.episodes.mean),
            turns: improvement_pct(baseline.turns.mean, reference.turns.mean),
        }
    }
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
        assert_eq!(Stat::of([3.0]).std, 0.0);
        assert!(Stat::of([]).mean.is_nan());
    }

    #[test]
    fn improvement_matches_seed_table_7() {
        // Seed Table 7: QL 0.9295 s, DMMTQL 0.0785 s -> 91.55 %.
        assert!((improvement_pct(0.9295, 0.0785) - 91.55).abs() < 0.01);
        // Seed Table 16: QL 39.75, DOQL 40.32 -> -1.43 (the seed prints -1.00; its own
        // arithmetic). The formula is the seed's caption; we keep it.
        assert!(improvement_pct(39.75, 40.32) < 0.0);
        assert_eq!(improvement_pct(5.0, 5.0), 0.0);
    }
}
