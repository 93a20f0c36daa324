//! A planner's summaries of one level, folded from its run records by their descriptors: a
//! rate or a [`Stat`] per metric, and the improvement % against the reference.

use super::metric::{Better, Fold, Level, Metric, Metrics, Over};
use super::stat::{Stat, improvement_pct};
use crate::experiment::record::RunRecord;
use serde::ser::{Serialize, SerializeMap, Serializer};

/// A metric's summary over runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A share of runs, 0..=1 (NaN without runs).
    Rate(f64),
    Stat(Stat),
}

impl Value {
    /// The rate, or the mean.
    pub fn mean(&self) -> f64 {
        match self {
            Value::Rate(r) => *r,
            Value::Stat(s) => s.mean,
        }
    }
}

/// The summaries of one level, in the descriptor table's order; `results.json` writes them as
/// one object, a level's rates first.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelSummary {
    pub level: Level,
    pub values: Vec<(&'static Metric, Value)>,
}

/// Whether `r` is one of the level's runs: every run at planning level, the runs that
/// were executed at execution level.
fn of_level(level: Level, r: &RunRecord) -> bool {
    match level {
        Level::Planning => true,
        Level::Execution => r.execution.is_some(),
    }
}

/// Whether `r` is in the runs `over` names for a metric of `level`.
fn counted(over: Over, level: Level, r: &RunRecord) -> bool {
    match (over, level) {
        (Over::All, _) => true,
        (Over::Successful, Level::Planning) => r.planning.success,
        (Over::Successful, Level::Execution) => r.execution.as_ref().is_some_and(|e| e.success),
        (Over::Drove, _) => r.execution.as_ref().is_some_and(|e| e.drove()),
    }
}

/// The per-run values a metric's summary is over, of one planner's `records`: a rate's
/// runs as 1 (its value is not 0) or 0, a statistic's runs as their values; nothing for a
/// per-run metric.
pub fn sample(m: &Metric, records: &[RunRecord]) -> Vec<f64> {
    let runs = records.iter().filter(|r| of_level(m.level, r));
    match m.fold {
        Fold::Rate => runs
            .map(|r| f64::from(u8::from((m.read)(r).is_some_and(|v| v != 0.0))))
            .collect(),
        Fold::Stat(over) => runs
            .filter(|r| counted(over, m.level, r))
            .filter_map(|r| (m.read)(r))
            .collect(),
        Fold::PerRun => Vec::new(),
    }
}

impl LevelSummary {
    /// Fold `records` (one planner's) into the summaries of `level`'s metrics.
    pub fn of(metrics: Metrics, level: Level, records: &[&RunRecord]) -> Self {
        let runs: Vec<&RunRecord> = records
            .iter()
            .copied()
            .filter(|r| of_level(level, r))
            .collect();
        let values = metrics
            .iter()
            .filter(|m| m.level == level)
            .filter_map(|&m| {
                let value = match m.fold {
                    Fold::Rate => Value::Rate(if runs.is_empty() {
                        f64::NAN
                    } else {
                        let hits = runs
                            .iter()
                            .filter(|r| (m.read)(r).is_some_and(|v| v != 0.0));
                        hits.count() as f64 / runs.len() as f64
                    }),
                    Fold::Stat(over) => Value::Stat(Stat::of(
                        runs.iter()
                            .filter(|r| counted(over, level, r))
                            .filter_map(|r| (m.read)(r)),
                    )),
                    Fold::PerRun => return None,
                };
                Some((m, value))
            })
            .collect();
        LevelSummary { level, values }
    }

    pub fn get(&self, m: &Metric) -> Option<Value> {
        self.values.iter().find(|(k, _)| *k == m).map(|(_, v)| *v)
    }

    /// The metric's statistic (one with no value when it has none).
    pub fn stat(&self, m: &Metric) -> Stat {
        match self.get(m) {
            Some(Value::Stat(s)) => s,
            _ => Stat::of([]),
        }
    }

    /// The metric's rate, or its mean; NaN when it has none.
    pub fn mean(&self, m: &Metric) -> f64 {
        self.get(m).map_or(f64::NAN, |v| v.mean())
    }
}

impl Serialize for LevelSummary {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.values.len()))?;
        let rates = self
            .values
            .iter()
            .filter(|(_, v)| matches!(v, Value::Rate(_)));
        let stats = self
            .values
            .iter()
            .filter(|(_, v)| matches!(v, Value::Stat(_)));
        for (m, v) in rates.chain(stats) {
            match v {
                Value::Rate(r) => map.serialize_entry(m.key, r)?,
                Value::Stat(st) => map.serialize_entry(m.key, st)?,
            }
        }
        map.end()
    }
}

/// The improvement % of each metric that has one, against the reference planner's
/// summary (the paper's form: positive when the reference is better).
#[derive(Debug, Clone, PartialEq)]
pub struct Improvement(pub Vec<(&'static Metric, f64)>);

impl Improvement {
    pub fn of(baseline: &LevelSummary, reference: &LevelSummary) -> Self {
        let pct = |m: &Metric, b: f64, r: f64| match m.better {
            Better::Lower => improvement_pct(b, r),
            // The same share of the baseline, the other way round.
            Better::Higher => 0.0 - improvement_pct(b, r),
            Better::Neither => f64::NAN,
        };
        Improvement(
            baseline
                .values
                .iter()
                .filter(|(m, _)| m.improvement)
                .map(|&(m, v)| (m, pct(m, v.mean(), reference.mean(m))))
                .collect(),
        )
    }

    /// The metric's improvement %; NaN when it has none.
    pub fn get(&self, m: &Metric) -> f64 {
        self.0
            .iter()
            .find(|(k, _)| *k == m)
            .map_or(f64::NAN, |(_, v)| *v)
    }
}

impl Serialize for Improvement {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (m, v) in &self.0 {
            map.serialize_entry(m.key, v)?;
        }
        map.end()
    }
}
