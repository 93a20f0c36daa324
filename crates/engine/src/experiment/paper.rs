//! The paper's reported values, carried by an experiment's `[paper]` table so that every
//! report shows them beside amrlab's (Low, Ong & Low, sec. 5: Tables 6-11 for the static
//! map, 13-18 for the dynamic one).
//!
//! ```toml
//! [paper]
//! source = "Low, Ong & Low (2024), sec. 5.1"
//!
//! [paper.planning.path_length]          # the results key the values compare with
//! table = 9                             # the paper's table number
//! values = { QL = 48.80, DMMTQL = 34.94 }
//! improvement_pct = { QL = 28.39, DMMTQL = 0.00 }   # as printed; optional
//! ```
//! The printed improvement is kept as printed, not recomputed: the paper's own arithmetic
//! sometimes differs from its formula (Table 16 prints -1.00 where its values give -1.43),
//! and a reader compares with what the paper says.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::Range;
use toml::Spanned;

pub use super::metrics::Level;
use super::metrics::METRICS;

/// The keys a paper value can be given for at `level`: its metrics with a summary.
fn keys(level: Level) -> Vec<&'static str> {
    METRICS
        .iter()
        .filter(|m| m.level == level && m.summarised())
        .map(|m| m.key)
        .collect()
}

/// One reported value: the paper's table, the value, and the improvement % printed beside
/// it (`None` when the table prints none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperValue {
    pub table: u32,
    pub value: f64,
    pub improvement_pct: Option<f64>,
}

/// One planner's reported values, by metric key (sorted, so outputs are stable).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PaperPlanner {
    pub planning: BTreeMap<String, PaperValue>,
    pub execution: BTreeMap<String, PaperValue>,
}

impl PaperPlanner {
    fn level_mut(&mut self, level: Level) -> &mut BTreeMap<String, PaperValue> {
        match level {
            Level::Planning => &mut self.planning,
            Level::Execution => &mut self.execution,
        }
    }

    pub fn get(&self, level: Level, metric: &str) -> Option<PaperValue> {
        match level {
            Level::Planning => self.planning.get(metric),
            Level::Execution => self.execution.get(metric),
        }
        .copied()
    }
}

/// An experiment's `[paper]` table, checked.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Paper {
    /// Where the values are from (shown above the tables).
    pub source: String,
    /// By planner name (the experiment's names).
    pub planners: BTreeMap<String, PaperPlanner>,
}

impl Paper {
    /// The value the paper reports for `planner`'s `metric`, if any.
    pub fn value(&self, planner: &str, level: Level, metric: &str) -> Option<PaperValue> {
        self.planners.get(planner)?.get(level, metric)
    }

    /// The table number the paper prints `metric` in (any planner).
    pub fn table(&self, level: Level, metric: &str) -> Option<u32> {
        self.planners
            .values()
            .find_map(|p| p.get(level, metric))
            .map(|v| v.table)
    }
}

/// The `[paper]` table as written. Unknown keys are refused.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PaperFile {
    source: Option<String>,
    #[serde(default)]
    planning: BTreeMap<String, Spanned<MetricFile>>,
    #[serde(default)]
    execution: BTreeMap<String, Spanned<MetricFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MetricFile {
    table: u32,
    values: Spanned<BTreeMap<String, f64>>,
    improvement_pct: Option<Spanned<BTreeMap<String, f64>>>,
}

/// A fault in `[paper]`: where (byte span of the file), the field, what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PaperFault {
    pub span: Range<usize>,
    pub field: String,
    pub message: String,
}

/// The paper's source when `[paper]` names none.
pub const DEFAULT_SOURCE: &str = "Low, Ong & Low, An empirical evaluation of Q-learning in autonomous mobile robots in static and dynamic environments using simulation, Decision Analytics Journal";

impl PaperFile {
    /// Check the values against the experiment's planner names.
    pub(crate) fn check(self, planners: &[&str]) -> Result<Paper, PaperFault> {
        let mut paper = Paper {
            source: self.source.unwrap_or_else(|| DEFAULT_SOURCE.to_string()),
            planners: BTreeMap::new(),
        };
        for (level, metrics) in [
            (Level::Planning, self.planning),
            (Level::Execution, self.execution),
        ] {
            for (metric, m) in metrics {
                let field = format!("paper.{}.{metric}", level.as_str());
                let fault = |span: Range<usize>, message: String| PaperFault {
                    span,
                    field: field.clone(),
                    message,
                };
                let known = keys(level);
                if !known.contains(&metric.as_str()) {
                    return Err(fault(
                        m.span(),
                        format!(
                            "no {} metric is named `{metric}`; expected one of {}",
                            level.as_str(),
                            known.join(", ")
                        ),
                    ));
                }
                let span = m.span();
                let m = m.into_inner();
                if !(1..=99).contains(&m.table) {
                    return Err(fault(
                        span,
                        format!(
                            "`table` is the paper's table number, 1..=99; found {}",
                            m.table
                        ),
                    ));
                }
                let (values_span, values) = (m.values.span(), m.values.into_inner());
                if values.is_empty() {
                    return Err(fault(
                        values_span,
                        "`values` is empty; give at least one planner's value".into(),
                    ));
                }
                let improvements = m.improvement_pct.map(|i| (i.span(), i.into_inner()));
                let named = values
                    .keys()
                    .chain(improvements.iter().flat_map(|(_, i)| i.keys()));
                for name in named {
                    if !planners.contains(&name.as_str()) {
                        return Err(fault(
                            values_span.clone(),
                            format!(
                                "no planner is named `{name}`; expected one of {}",
                                planners.join(", ")
                            ),
                        ));
                    }
                }
                if let Some((span, i)) = &improvements
                    && let Some(name) = i.keys().find(|k| !values.contains_key(*k))
                {
                    return Err(fault(
                        span.clone(),
                        format!("`improvement_pct` names `{name}`, which has no value in `values`"),
                    ));
                }
                for (name, value) in values {
                    let improvement_pct = improvements.as_ref().and_then(|(_, i)| i.get(&name));
                    if !value.is_finite() || improvement_pct.is_some_and(|v| !v.is_finite()) {
                        return Err(fault(
                            values_span.clone(),
                            format!("`{name}`: values must be finite numbers"),
                        ));
                    }
                    paper
                        .planners
                        .entry(name)
                        .or_default()
                        .level_mut(level)
                        .insert(
                            metric.clone(),
                            PaperValue {
                                table: m.table,
                                value,
                                improvement_pct: improvement_pct.copied(),
                            },
                        );
                }
            }
        }
        Ok(paper)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(text: &str) -> Result<Paper, PaperFault> {
        #[derive(Deserialize)]
        struct Doc {
            paper: PaperFile,
        }
        let doc: Doc = toml::from_str(text).expect("parses");
        doc.paper.check(&["QL", "DMMTQL"])
    }

    #[test]
    fn values_land_under_their_planner_level_and_metric() {
        let p = check(
            "[paper.planning.path_length]\ntable = 9\nvalues = { QL = 48.80, DMMTQL = 34.94 }\nimprovement_pct = { QL = 28.39 }\n\
             [paper.execution.time_taken_s]\ntable = 6\nvalues = { QL = 146.02 }\n",
        )
        .expect("valid");
        assert_eq!(p.source, DEFAULT_SOURCE);
        let ql = p.value("QL", Level::Planning, "path_length").expect("QL");
        assert_eq!(
            (ql.table, ql.value, ql.improvement_pct),
            (9, 48.80, Some(28.39))
        );
        let dm = p
            .value("DMMTQL", Level::Planning, "path_length")
            .expect("DMMTQL");
        assert_eq!(dm.improvement_pct, None);
        assert_eq!(p.table(Level::Execution, "time_taken_s"), Some(6));
        assert_eq!(p.value("DMMTQL", Level::Execution, "time_taken_s"), None);
    }

    #[test]
    fn faults_name_the_metric_and_what_is_allowed() {
        let e = check("[paper.planning.speed]\ntable = 9\nvalues = { QL = 1.0 }\n").unwrap_err();
        assert_eq!(e.field, "paper.planning.speed");
        assert!(
            e.message
                .contains("expected one of success_rate, path_length, planning_time_s"),
            "{}",
            e.message
        );
        let e = check("[paper.planning.path_length]\ntable = 9\nvalues = { DOQL = 1.0 }\n")
            .unwrap_err();
        assert!(
            e.message.contains("no planner is named `DOQL`"),
            "{}",
            e.message
        );
        let e = check(
            "[paper.planning.turns]\ntable = 9\nvalues = { QL = 1.0 }\nimprovement_pct = { DMMTQL = 0.0 }\n",
        )
        .unwrap_err();
        assert!(e.message.contains("has no value"), "{}", e.message);
        let e = check("[paper.planning.turns]\ntable = 0\nvalues = { QL = 1.0 }\n").unwrap_err();
        assert!(e.message.contains("1..=99"), "{}", e.message);
    }
}
