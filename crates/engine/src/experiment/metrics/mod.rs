//! The paper's metrics (sec. 4, Eq. 5-6): what a [`metric`] is, each described once in the
//! [`descriptor`] table, folded over runs into [`summary`]s with the statistics of [`stat`].
//!
//! # Adding a metric
//! A metric is one descriptor in [`descriptor::METRICS`]: its column, key, label, unit, how
//! it folds over runs and how to read it from a
//! [`RunRecord`](crate::experiment::record::RunRecord). The CSV writer, the tables,
//! `results.json`, the `[paper]` keys, the bar figures and docs/metrics.md take it from
//! there. A value the record already holds (or can be computed from it) needs nothing
//! else; a new measurement is a field where it is measured (the planning level in
//! `experiment/record.rs`, the execution level in `exec/meter.rs` and its outcome).
//! Then `AMRLAB_BLESS=1 cargo test --lib metrics_doc` regenerates docs/metrics.md.
//!
//! ```
//! use amrlab_engine::exec::{ExecutionOutcome, FailureReason};
//! use amrlab_engine::experiment::metrics::descriptor::METRICS;
//! use amrlab_engine::experiment::metrics::metric::{Fold, Kind, Level, Metric, Over};
//! use amrlab_engine::experiment::metrics::summary::LevelSummary;
//! use amrlab_engine::experiment::results::RunRecord;
//!
//! // The descriptor: the robot's mean speed over a successful execution, from the record.
//! static SPEED: Metric = Metric::new(
//!     Level::Execution, "mean_speed_mps", Kind::Real, Fold::Stat(Over::Successful),
//!     |r| { let e = r.execution.as_ref()?; Some(e.distance_m? / e.time_taken_s?) },
//! )
//! .label("Mean speed", "m/s")
//! .figure();
//!
//! // A descriptor table with it (in the crate: one line in METRICS).
//! let with_speed: Vec<&'static Metric> = METRICS.iter().copied().chain([&SPEED]).collect();
//! let metrics: &'static [&'static Metric] = Box::leak(with_speed.into_boxed_slice());
//!
//! let mut e = ExecutionOutcome::not_run(FailureReason::TimeLimit);
//! (e.success, e.ticks, e.time_taken_s, e.distance_m) = (true, 50, Some(4.0), Some(2.0));
//! let record = RunRecord {
//!     planner: 0, seed: 1, run: 1, learning_seed: 1,
//!     planning: Default::default(),
//!     execution: Some(e),
//!     path: Vec::new(), learned: Vec::new(), episode_steps: Vec::new(),
//! };
//! let summary = LevelSummary::of(metrics, Level::Execution, &[&record]);
//! assert_eq!(summary.stat(&SPEED).mean, 0.5);
//! assert_eq!(SPEED.figure_stem(), "bars-mean_speed_mps");
//! ```

pub mod compare;
pub mod descriptor;
pub mod metric;
pub mod reference;
pub mod stat;
pub mod summary;

pub use descriptor::METRICS;
pub use metric::{Level, Metric, Metrics};
pub use stat::{Stat, improvement_pct, t975};
pub use summary::{Improvement, LevelSummary, Value};
