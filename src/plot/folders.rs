//! What kind of folder `amrlab plot DIR` was given, from what it holds: an experiment's
//! results (`results.json`), a `--seeds` folder (`pooled/` and `seed-N/`), a folder of
//! parameter variants (subfolders that are each results or a `--seeds` folder: a sweep),
//! or `amrlab scen --format json` reports.
//!
//! An out folder's `index.json` (written by `amrlab run --out`) says which: every results
//! folder in it, with its seeds, whether it is pooled, and its sweep variant's values.
//! A folder without one (older, or put together by hand) is told by its layout, and a
//! sweep's swept values are read from the variants' own `results.json`: its `sweep.values`
//! when it has them, else the parameters that differ between the variants
//! (`planners[].params` as `planner.NAME.KEY`, and the `execution` and `robot` tables),
//! else `KEY=VALUE` parts of the folder names, else the folder names.

use super::PlotError;
use super::data::ScenIn;
use serde::Deserialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A `--seeds` folder: the pooled results and each seed's.
#[derive(Debug, Clone, PartialEq)]
pub struct Seeds {
    pub dir: PathBuf,
    pub pooled: PathBuf,
    pub seeds: Vec<(u64, PathBuf)>,
}

/// One variant of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// The subfolder's name.
    pub name: String,
    /// Its results folder (the variant itself, or its `pooled/`).
    pub results: PathBuf,
    /// Its seeds, when it is a `--seeds` folder.
    pub seeds: Option<Seeds>,
    /// The swept keys and this variant's values, in key order.
    pub values: Vec<(String, String)>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Layout {
    /// One experiment's results, in this folder.
    Results(PathBuf),
    Seeds(Seeds),
    Sweep(Vec<Variant>),
    Scen(Vec<PathBuf>),
}

fn subfolders(dir: &Path) -> Result<Vec<(String, PathBuf)>, PlotError> {
    let listing = std::fs::read_dir(dir).map_err(|e| {
        PlotError::BadInput(format!(
            "{}: {e}; give a folder written by `amrlab run EXP.toml --out DIR`",
            dir.display()
        ))
    })?;
    let mut out: Vec<(String, PathBuf)> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .filter_map(|p| Some((p.file_name()?.to_str()?.to_string(), p)))
        .collect();
    out.sort();
    Ok(out)
}

fn is_results(dir: &Path) -> bool {
    dir.join("results.json").is_file()
}

/// `dir` as a `--seeds` folder, if it is one.
fn seeds_of(dir: &Path) -> Result<Option<Seeds>, PlotError> {
    let pooled = dir.join("pooled");
    if !is_results(&pooled) {
        return Ok(None);
    }
    let mut seeds: Vec<(u64, PathBuf)> = subfolders(dir)?
        .into_iter()
        .filter_map(|(name, p)| {
            let s = name.strip_prefix("seed-")?.parse::<u64>().ok()?;
            is_results(&p).then_some((s, p))
        })
        .collect();
    seeds.sort();
    Ok(Some(Seeds {
        dir: dir.to_path_buf(),
        pooled,
        seeds,
    }))
}

/// What `dir` holds.
pub fn classify(dir: &Path) -> Result<Layout, PlotError> {
    let index = dir.join(INDEX);
    if index.is_file() {
        return from_index(dir, &index);
    }
    if is_results(dir) {
        return Ok(Layout::Results(dir.to_path_buf()));
    }
    if let Some(s) = seeds_of(dir)? {
        return Ok(Layout::Seeds(s));
    }
    let subs = subfolders(dir)?;
    let mut variants = Vec::new();
    for (name, p) in &subs {
        if is_results(p) {
            variants.push(Variant {
                name: name.clone(),
                results: p.clone(),
                seeds: None,
                values: Vec::new(),
            });
        } else if let Some(s) = seeds_of(p)? {
            variants.push(Variant {
                name: name.clone(),
                results: s.pooled.clone(),
                seeds: Some(s),
                values: Vec::new(),
            });
        }
    }
    if !variants.is_empty() {
        swept_values(&mut variants)?;
        return Ok(Layout::Sweep(variants));
    }
    let mut reports: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| PlotError::BadInput(format!("{}: {e}", dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json") && p.is_file())
        .collect();
    reports.sort();
    if !reports.is_empty() {
        return Ok(Layout::Scen(reports));
    }
    let inside = if subs.is_empty() {
        "it has no subfolders".to_string()
    } else {
        let names: Vec<&str> = subs.iter().take(8).map(|(n, _)| n.as_str()).collect();
        format!(
            "its subfolders ({}) hold no results.json either",
            names.join(", ")
        )
    };
    Err(PlotError::BadInput(format!(
        "{} has neither results.json (`amrlab run EXP.toml --out DIR`), nor pooled/ and seed-N/ (`--seeds`), nor scenario reports (`amrlab scen FILE.scen --format json > DIR/NAME.json`); {inside}",
        dir.display()
    )))
}

/// The name of an out folder's index.
const INDEX: &str = "index.json";

#[derive(Deserialize)]
struct IndexIn {
    amrlab_index: u32,
    results: Vec<EntryIn>,
    #[serde(default)]
    swept: Vec<SweptIn>,
}

#[derive(Deserialize)]
struct EntryIn {
    folder: String,
    pooled: bool,
    seeds: Vec<u64>,
    #[serde(default)]
    variant: Option<u32>,
    #[serde(default)]
    values: Option<serde_json::Map<String, Value>>,
}

#[derive(Deserialize)]
struct SweptIn {
    key: String,
}

/// The layout an `index.json` lists; its folders must lie inside `dir`.
fn from_index(dir: &Path, index: &Path) -> Result<Layout, PlotError> {
    let bad = |what: String| PlotError::BadInput(format!("{}: {what}", index.display()));
    let text = std::fs::read_to_string(index).map_err(|e| bad(e.to_string()))?;
    let idx: IndexIn = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if idx.amrlab_index != 1 {
        return Err(bad(format!(
            "amrlab_index {} is newer than this amrlab reads (1)",
            idx.amrlab_index
        )));
    }
    let inside = |folder: &str| -> Result<PathBuf, PlotError> {
        let rel = Path::new(folder);
        let plain = rel.components().all(|c| {
            matches!(
                c,
                std::path::Component::Normal(_) | std::path::Component::CurDir
            )
        });
        if !plain {
            return Err(bad(format!(
                "folder `{folder}` is not inside the out folder"
            )));
        }
        let p = dir.join(rel);
        if !is_results(&p) {
            return Err(bad(format!(
                "folder `{folder}` has no results.json (an unfinished or moved folder?)"
            )));
        }
        Ok(p)
    };
    let mut groups: BTreeMap<u32, Vec<&EntryIn>> = BTreeMap::new();
    for e in &idx.results {
        groups.entry(e.variant.unwrap_or(0)).or_default().push(e);
    }
    let group = |entries: &[&EntryIn]| -> Result<(PathBuf, Option<Seeds>), PlotError> {
        match entries.iter().find(|e| e.pooled) {
            Some(p) => {
                let pooled = inside(&p.folder)?;
                let mut seeds = Vec::new();
                for e in entries.iter().filter(|e| !e.pooled) {
                    let seed = e.seeds.first().copied().unwrap_or(0);
                    seeds.push((seed, inside(&e.folder)?));
                }
                seeds.sort();
                let base = pooled.parent().unwrap_or(dir).to_path_buf();
                Ok((
                    pooled.clone(),
                    Some(Seeds {
                        dir: base,
                        pooled,
                        seeds,
                    }),
                ))
            }
            None => match entries {
                [one] => Ok((inside(&one.folder)?, None)),
                _ => Err(bad(
                    "a variant of several seeds without its pooled results".into()
                )),
            },
        }
    };
    let keys: Vec<String> = idx.swept.iter().map(|k| k.key.clone()).collect();
    if groups.len() <= 1 {
        let entries = groups.into_values().next().unwrap_or_default();
        return match group(&entries)? {
            (_, Some(seeds)) => Ok(Layout::Seeds(seeds)),
            (results, None) => Ok(Layout::Results(results)),
        };
    }
    let mut variants = Vec::new();
    for entries in groups.values() {
        let (results, seeds) = group(entries)?;
        let first = entries[0];
        let name = Path::new(&first.folder)
            .components()
            .next()
            .map(|c| c.as_os_str().to_string_lossy().to_string())
            .unwrap_or_else(|| first.folder.clone());
        let values = first.values.clone().unwrap_or_default();
        let mut ordered: Vec<(String, String)> = keys
            .iter()
            .filter_map(|k| values.get(k).map(|v| (k.clone(), label(v))))
            .collect();
        for (k, v) in &values {
            if !keys.contains(k) {
                ordered.push((k.clone(), label(v)));
            }
        }
        variants.push(Variant {
            name,
            results,
            seeds,
            values: ordered,
        });
    }
    Ok(Layout::Sweep(variants))
}

/// A JSON value as a label: strings without quotes.
fn label(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Every leaf under `v` as `prefix.path = value`.
fn leaves(prefix: &str, v: &Value, out: &mut BTreeMap<String, String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                leaves(&format!("{prefix}.{k}"), x, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), label(other));
        }
    }
}

/// The parameters of one variant's results, flattened.
fn parameters(json: &Value) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    if let Some(planners) = json.get("planners").and_then(Value::as_array) {
        for p in planners {
            if let (Some(name), Some(params)) =
                (p.get("name").and_then(Value::as_str), p.get("params"))
            {
                leaves(&format!("planner.{name}"), params, &mut out);
            }
        }
    }
    // The resolved tables: under `parameters` (results.json of an out folder), or at the
    // top (older folders).
    let tables = json.get("parameters").unwrap_or(json);
    for table in ["execution", "robot"] {
        if let Some(t) = tables.get(table).filter(|t| t.is_object()) {
            leaves(table, t, &mut out);
        }
    }
    out
}

/// `KEY=VALUE` parts of a folder name (parts split by `,` or `+`).
fn from_name(name: &str) -> Option<Vec<(String, String)>> {
    name.split([',', '+'])
        .map(|part| {
            let (k, v) = part.split_once('=')?;
            (!k.is_empty()).then(|| (k.to_string(), v.to_string()))
        })
        .collect()
}

fn swept_values(variants: &mut [Variant]) -> Result<(), PlotError> {
    let mut jsons = Vec::new();
    for v in variants.iter() {
        let path = v.results.join("results.json");
        let t = std::fs::read_to_string(&path)
            .map_err(|e| PlotError::BadInput(format!("{}: {e}", path.display())))?;
        let json: Value = serde_json::from_str(&t)
            .map_err(|e| PlotError::BadInput(format!("{}: {e}", path.display())))?;
        jsons.push(json);
    }
    // An index the results carry wins.
    if jsons
        .iter()
        .all(|j| j.get("sweep").is_some_and(Value::is_object))
    {
        for (v, j) in variants.iter_mut().zip(&jsons) {
            let mut m = BTreeMap::new();
            leaves("", &j["sweep"], &mut m);
            v.values = m
                .into_iter()
                .map(|(k, x)| (k.trim_start_matches('.').to_string(), x))
                .collect();
        }
        return Ok(());
    }
    let params: Vec<BTreeMap<String, String>> = jsons.iter().map(parameters).collect();
    let keys: Vec<String> = params
        .iter()
        .flat_map(|p| p.keys().cloned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .filter(|k| {
            let first = params[0].get(k);
            params.iter().any(|p| p.get(k) != first)
        })
        .collect();
    if !keys.is_empty() && variants.len() > 1 {
        for (v, p) in variants.iter_mut().zip(&params) {
            v.values = keys
                .iter()
                .map(|k| (k.clone(), p.get(k).cloned().unwrap_or_else(|| "-".into())))
                .collect();
        }
        return Ok(());
    }
    let named: Option<Vec<Vec<(String, String)>>> =
        variants.iter().map(|v| from_name(&v.name)).collect();
    match named {
        Some(n) => {
            for (v, vals) in variants.iter_mut().zip(n) {
                v.values = vals;
            }
        }
        None => {
            for v in variants.iter_mut() {
                v.values = vec![("variant".into(), v.name.clone())];
            }
        }
    }
    Ok(())
}

/// Read a folder's `amrlab scen --format json` reports.
pub fn read_scen(files: &[PathBuf]) -> Result<Vec<ScenIn>, PlotError> {
    files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f)
                .map_err(|e| PlotError::BadInput(format!("{}: {e}", f.display())))?;
            serde_json::from_str(&text).map_err(|e| {
                PlotError::BadInput(format!(
                    "{}: not an `amrlab scen --format json` report: {e}",
                    f.display()
                ))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_parameters() {
        assert_eq!(
            from_name("alpha=0.1,gamma=0.9"),
            Some(vec![
                ("alpha".into(), "0.1".into()),
                ("gamma".into(), "0.9".into())
            ])
        );
        assert_eq!(from_name("fast"), None);
        let j: Value = serde_json::json!({
            "planners": [{"name": "QL", "params": {"alpha": 0.1}}],
            "execution": {"controller": {"max_turn_rad": 0.5}}
        });
        let p = parameters(&j);
        assert_eq!(p["planner.QL.alpha"], "0.1");
        assert_eq!(p["execution.controller.max_turn_rad"], "0.5");
    }
}
