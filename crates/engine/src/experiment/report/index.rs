//! What an out folder holds, for whoever reads it after us (`amrlab plot`, a script):
//! `index.json` lists every results folder in it with what it is the results of (a seed,
//! the seeds pooled, a variant of a parameter sweep), and `sweep.csv` pools every run of
//! every variant, a column per swept key in front of `results.csv`'s.

use crate::experiment::results::Results;
use crate::experiment::sweep_table::Sweep;
use serde_json::json;
use std::path::PathBuf;

/// The index of an out folder.
pub const INDEX: &str = "index.json";
/// Every run of every variant of a parameter sweep.
pub const SWEEP_CSV: &str = "sweep.csv";
/// The version of `index.json`'s layout, its `amrlab_index`.
pub const INDEX_FORMAT: u32 = 1;

/// The column of each swept key: its last name (`alpha` of `planner.QL.alpha`), or the
/// whole key when two keys share their last name.
pub fn columns(sweep: &Sweep) -> Vec<String> {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    sweep
        .grid
        .iter()
        .map(|k| {
            let shared = sweep
                .grid
                .iter()
                .filter(|o| last(&o.key) == last(&k.key))
                .count()
                > 1;
            if shared { k.key.clone() } else { last(&k.key) }
        })
        .collect()
}

/// A TOML value as a CSV field (strings without their quotes).
fn field(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Whether `r` is a variant's results over all its runs (pooled, or of its one seed).
fn whole(sweep: &Sweep, r: &Results) -> bool {
    !sweep.per_seed || r.seeds.is_some()
}

/// `sweep.csv`: the whole results of each variant, its values in front.
pub fn sweep_csv(sweep: &Sweep, outputs: &[(PathBuf, Results)]) -> String {
    let rows: Vec<(Vec<String>, &Results)> = outputs
        .iter()
        .filter(|(_, r)| whole(sweep, r))
        .map(|(_, r)| {
            let lead = r
                .variant
                .as_ref()
                .map(|v| v.values.iter().map(|(_, x)| field(x)).collect())
                .unwrap_or_default();
            (lead, r)
        })
        .collect();
    super::csv::with_columns(&columns(sweep), &rows)
}

/// `index.json`.
pub fn index_json(sweep: &Sweep, outputs: &[(PathBuf, Results)]) -> String {
    let entries: Vec<serde_json::Value> = outputs
        .iter()
        .map(|(dir, r)| {
            let folder = if dir.as_os_str().is_empty() {
                ".".to_string()
            } else {
                dir.display().to_string()
            };
            json!({
                "folder": folder,
                "pooled": r.seeds.is_some(),
                "seeds": r.seeds.clone().unwrap_or_else(|| vec![r.seed]),
                "variant": r.variant.as_ref().map(|v| v.index),
                "values": r.variant.as_ref().map(|v| {
                    v.values.iter().map(|(k, x)| (k.clone(), json!(x))).collect::<serde_json::Map<_, _>>()
                }),
                "runs": r.runs,
                "complete": r.complete,
            })
        })
        .collect();
    let keys: Vec<serde_json::Value> = sweep
        .grid
        .iter()
        .zip(columns(sweep))
        .map(|(k, c)| json!({ "key": k.key, "column": c, "values": k.values }))
        .collect();
    let first = outputs.first().map(|(_, r)| r);
    let mut s = serde_json::to_string_pretty(&json!({
        "amrlab_index": INDEX_FORMAT,
        "experiment": first.map(|r| r.experiment.clone()),
        "seeds": sweep.seeds,
        "per_seed": sweep.per_seed,
        "variants": sweep.variants(),
        "swept": keys,
        "combined": (sweep.variants() > 1).then_some(SWEEP_CSV),
        "results": entries,
    }))
    .expect("plain data");
    s.push('\n');
    s
}
