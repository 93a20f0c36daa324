//! Experiments: the TOML schema, the runner, the metrics and the reporters.

pub mod backend;
pub mod execute;
pub mod metrics;
pub mod report;
pub mod runner;
pub mod scen;
pub mod spec;
