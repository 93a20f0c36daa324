//! `--format json` and `results.json`: the [`Results`] struct as one JSON object.
//! Timing values sit only in keys whose name contains `time`.

use crate::experiment::results::Results;

pub fn to_string(results: &Results) -> String {
    let mut s = serde_json::to_string_pretty(results).expect("results hold only plain data");
    s.push('\n');
    s
}
