//! What a metric is: its level, names, unit, how it folds over runs and how it is read
//! from a run record. The metrics themselves are the descriptors of
//! [`descriptor`](super::descriptor).

use crate::experiment::record::RunRecord;

/// The level a metric belongs to, as in the results (`planning`, `execution`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    Planning,
    Execution,
}

impl Level {
    pub const ALL: [Level; 2] = [Level::Planning, Level::Execution];

    pub fn as_str(self) -> &'static str {
        match self {
            Level::Planning => "planning",
            Level::Execution => "execution",
        }
    }
}

/// How a per-run value is written in `results.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `true` / `false` (the value is 1 or 0).
    Flag,
    /// A whole number.
    Count,
    /// A real number, in full precision.
    Real,
}

/// The runs a statistic is taken over. A metric that is only measured on some runs says so
/// here, and every table and figure title says it too.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Over {
    /// Every run of the level that has a value.
    All,
    /// The runs that succeeded at the metric's own level (a failed walk has no path to
    /// the goal, a failed execution stopped early).
    Successful,
    /// The executions whose robots drove (at least one control tick).
    Drove,
}

/// How the runs' values fold into a planner's summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fold {
    /// The share of the level's runs whose value is not 0, over every run of the level
    /// (success, collision): one number in 0..=1.
    Rate,
    /// Count, mean, sample std, min and max over the runs [`Over`] names.
    Stat(Over),
    /// No summary: a per-run value of `results.csv` only (a diagnostic).
    PerRun,
}

/// Which way a metric is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    Lower,
    Higher,
    /// Neither: a description, not a score (how far the robot strayed from its route).
    Neither,
}

/// One metric: what it is called in every output, how it is read from a run record, and
/// how its runs fold into a summary.
#[derive(Debug, Clone, Copy)]
pub struct Metric {
    pub level: Level,
    /// The `results.csv` column, unique over both levels.
    pub column: &'static str,
    /// The summary's key in `results.json` and the `[paper]` key, unique within the level.
    pub key: &'static str,
    /// The table and figure title.
    pub label: &'static str,
    /// The unit, or what the value counts.
    pub unit: &'static str,
    /// What the value means, for docs/metrics.md.
    pub doc: &'static str,
    pub kind: Kind,
    pub fold: Fold,
    pub better: Better,
    /// Whether the tables and `results.json` give its improvement % against the reference.
    pub improvement: bool,
    /// Decimals in the tables.
    pub decimals: usize,
    /// The tables' unit and its factor, when it is not the files' (µs for a decision
    /// time, mm for a deviation): the files keep SI units.
    pub shown_in: Option<(&'static str, f64)>,
    /// Shown in the tables and figures only for maps with dynamic obstacles (the files
    /// always carry it).
    pub dynamic_only: bool,
    /// Whether `amrlab plot` draws it as a bar figure.
    pub figure: bool,
    /// The paper's table of the same form, on a static and on a dynamic map.
    pub paper_tables: Option<(u32, u32)>,
    /// The run's value; `None` when the run did not measure it.
    pub read: fn(&RunRecord) -> Option<f64>,
}

/// Two descriptors are the same metric when they name the same column.
impl PartialEq for Metric {
    fn eq(&self, other: &Self) -> bool {
        self.column == other.column
    }
}

impl Metric {
    /// A metric with the defaults: its key is its column, no better side, no improvement,
    /// 4 decimals, on every map, no figure, no paper table, no doc line.
    pub const fn new(
        level: Level,
        column: &'static str,
        kind: Kind,
        fold: Fold,
        read: fn(&RunRecord) -> Option<f64>,
    ) -> Metric {
        Metric {
            level,
            column,
            key: column,
            label: column,
            unit: "",
            doc: "",
            kind,
            fold,
            better: Better::Neither,
            improvement: false,
            decimals: 4,
            shown_in: None,
            dynamic_only: false,
            figure: false,
            paper_tables: None,
            read,
        }
    }

    /// The summary's key, when it is not the column (`success_rate` of
    /// `planning_success`).
    pub const fn key(self, key: &'static str) -> Metric {
        Metric { key, ..self }
    }

    pub const fn label(self, label: &'static str, unit: &'static str) -> Metric {
        Metric {
            label,
            unit,
            ..self
        }
    }

    pub const fn doc(self, doc: &'static str) -> Metric {
        Metric { doc, ..self }
    }

    pub const fn decimals(self, decimals: usize) -> Metric {
        Metric { decimals, ..self }
    }

    /// Shown in the tables in `unit`, the value times `factor`.
    pub const fn shown_in(self, unit: &'static str, factor: f64) -> Metric {
        Metric {
            shown_in: Some((unit, factor)),
            ..self
        }
    }

    /// The factor from the files' unit to the tables'.
    pub fn table_factor(&self) -> f64 {
        self.shown_in.map_or(1.0, |(_, f)| f)
    }

    pub const fn lower_better(self) -> Metric {
        Metric {
            better: Better::Lower,
            ..self
        }
    }

    pub const fn higher_better(self) -> Metric {
        Metric {
            better: Better::Higher,
            ..self
        }
    }

    /// With its improvement % against the reference (the paper's form).
    pub const fn improvement(self) -> Metric {
        Metric {
            improvement: true,
            ..self
        }
    }

    pub const fn dynamic_only(self) -> Metric {
        Metric {
            dynamic_only: true,
            ..self
        }
    }

    pub const fn figure(self) -> Metric {
        Metric {
            figure: true,
            ..self
        }
    }

    pub const fn paper_tables(self, static_map: u32, dynamic_map: u32) -> Metric {
        Metric {
            paper_tables: Some((static_map, dynamic_map)),
            ..self
        }
    }

    /// Whether it has a summary (in the tables, `results.json` and the figures).
    pub fn summarised(&self) -> bool {
        self.fold != Fold::PerRun
    }

    /// Whether an experiment shows it (a dynamic-only metric needs patrols).
    pub fn shown(&self, dynamic: bool) -> bool {
        self.summarised() && (dynamic || !self.dynamic_only)
    }

    /// The runs its statistic is over, in words (`successful runs`); `None` for all runs.
    pub fn over_text(&self) -> Option<&'static str> {
        match (self.fold, self.level) {
            (Fold::Stat(Over::Successful), Level::Planning) => Some("successful runs"),
            (Fold::Stat(Over::Successful), Level::Execution) => Some("successful executions"),
            (Fold::Stat(Over::Drove), _) => Some("executions that drove"),
            _ => None,
        }
    }

    /// The unit and the runs it is over: `cells, successful runs`.
    pub fn unit_text(&self) -> String {
        self.with_over(self.unit)
    }

    /// [`Self::unit_text`] in the tables' unit.
    pub fn table_unit_text(&self) -> String {
        self.with_over(self.shown_in.map_or(self.unit, |(u, _)| u))
    }

    fn with_over(&self, unit: &str) -> String {
        match self.over_text() {
            Some(over) if unit.is_empty() => over.to_string(),
            Some(over) => format!("{unit}, {over}"),
            None => unit.to_string(),
        }
    }

    /// The paper's table of the same form, for a static or a dynamic map.
    pub fn paper_table(&self, dynamic: bool) -> Option<u32> {
        self.paper_tables.map(|(s, d)| if dynamic { d } else { s })
    }
}

/// A set of metrics every report of one [`Results`](crate::experiment::results::Results)
/// reads: amrlab's own (`descriptor::METRICS`), or a caller's own (the descriptor table with a metric of theirs added).
pub type Metrics = &'static [&'static Metric];

/// The metric of `key` at `level` with a summary, in `metrics`.
pub fn find(metrics: Metrics, level: Level, key: &str) -> Option<&'static Metric> {
    metrics
        .iter()
        .copied()
        .find(|m| m.level == level && m.key == key && m.summarised())
}
