//! What a sweep is made of, as read: the `[sweep]` table of an experiment file, `--set
//! KEY=V1,V2,...` and `--seeds A..B`. Nothing here knows an experiment: the variants
//! themselves are made in [`super::grid`], their runs in [`super::sweep`].

use super::store::runlog::{Header, Shard, Swept};

/// Seeds of one sweep.
pub const MAX_SEEDS: usize = 1000;

/// `A..B` (inclusive) or a comma list `A,B,C`: at most [`MAX_SEEDS`] distinct seeds.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let form = || {
        format!(
            "expected a range A..B (inclusive, like 1..8) or a list A,B,C of at most {MAX_SEEDS} distinct whole numbers, found `{}`",
            crate::ranges::excerpt(s, 40)
        )
    };
    let seeds: Vec<u64> = if let Some((a, b)) = s.split_once("..") {
        let a: u64 = a.trim().parse().map_err(|_| form())?;
        let b: u64 = b
            .trim()
            .trim_start_matches('=')
            .parse()
            .map_err(|_| form())?;
        if b < a || b - a >= MAX_SEEDS as u64 {
            return Err(form());
        }
        (a..=b).collect()
    } else {
        s.split(',')
            .map(|v| v.trim().parse::<u64>().map_err(|_| form()))
            .collect::<Result<_, _>>()?
    };
    let mut distinct = seeds.clone();
    distinct.sort_unstable();
    distinct.dedup();
    if seeds.is_empty() || seeds.len() > MAX_SEEDS || distinct.len() != seeds.len() {
        return Err(form());
    }
    Ok(seeds)
}

/// Keys that make a different sweep, not a variant of one.
const FIXED: [&str; 6] = ["runs", "seed", "sweep", "name", "map", "reference"];

/// The `[sweep]` table: `seeds` (a range `"A..B"` or a list) and the parameter grid (every
/// other key, dotted or nested, each an array of values).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SweepTable {
    pub seeds: Option<Vec<u64>>,
    pub grid: Vec<Swept>,
}

impl SweepTable {
    /// Read a `[sweep]` table; a fault is (field, message).
    pub fn parse(table: toml::Table) -> Result<SweepTable, (String, String)> {
        let mut out = SweepTable::default();
        for (key, value) in table {
            if key == "seeds" {
                let seeds = match &value {
                    toml::Value::String(s) => parse_seeds(s),
                    toml::Value::Array(a) => a
                        .iter()
                        .map(|v| v.as_integer().and_then(|i| u64::try_from(i).ok()))
                        .collect::<Option<Vec<u64>>>()
                        .map(|v| v.iter().map(u64::to_string).collect::<Vec<_>>().join(","))
                        .ok_or_else(|| "expected whole numbers".to_string())
                        .and_then(|s| parse_seeds(&s)),
                    _ => Err("expected a range \"A..B\" or a list [A, B, C]".into()),
                };
                out.seeds = Some(seeds.map_err(|e| ("sweep.seeds".to_string(), e))?);
                continue;
            }
            flatten(&key, value, &mut out.grid)?;
        }
        for k in &out.grid {
            check_key(&k.key).map_err(|e| (format!("sweep.{}", k.key), e))?;
        }
        Ok(out)
    }
}

/// `a = { b = [1, 2] }` and `"a.b" = [1, 2]` alike: the key `a.b` with values 1, 2.
fn flatten(key: &str, value: toml::Value, out: &mut Vec<Swept>) -> Result<(), (String, String)> {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&format!("{key}.{k}"), v, out)?;
            }
            Ok(())
        }
        toml::Value::Array(values) if !values.is_empty() => {
            out.push(Swept {
                key: key.to_string(),
                values,
            });
            Ok(())
        }
        _ => Err((
            format!("sweep.{key}"),
            "expected an array of the values to sweep, like [0.1, 0.5]".into(),
        )),
    }
}

/// Whether `key` may be swept.
pub fn check_key(key: &str) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("`{key}` is not a dotted key like planner.QL.alpha"));
    }
    if FIXED.contains(&parts[0]) && parts.len() == 1 {
        return Err(format!(
            "`{key}` cannot be swept (every variant runs the same {})",
            if parts[0] == "runs" || parts[0] == "seed" {
                "runs and seeds: use --runs, --seeds"
            } else {
                "experiment"
            }
        ));
    }
    if parts[0] == "planner" && (parts.len() < 3 || matches!(parts[2], "name" | "kind")) {
        return Err(format!(
            "`{key}`: give planner.NAME.KEY (a planner's name and kind stay as they are)"
        ));
    }
    Ok(())
}

/// `--set KEY=V1,V2,...`: the key and its values, each read as a TOML value (a word that
/// is not one is a string).
pub fn parse_set(arg: &str) -> Result<Swept, String> {
    let (key, values) = arg.split_once('=').ok_or_else(|| {
        format!(
            "expected KEY=V1,V2,... (like planner.QL.alpha=0.1,0.5), found `{}`",
            crate::ranges::excerpt(arg, 60)
        )
    })?;
    let key = key.trim();
    check_key(key)?;
    let values: Vec<toml::Value> = values.split(',').map(|v| value_of(v.trim())).collect();
    if values.iter().any(|v| v.as_str() == Some("")) {
        return Err(format!("`{key}`: an empty value in `{values:?}`"));
    }
    Ok(Swept {
        key: key.to_string(),
        values,
    })
}

fn value_of(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

/// What one invocation runs: the experiment's variants over `seeds`, or one shard of that.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub seeds: Vec<u64>,
    /// Results per seed (`seed-S/`) and pooled (`pooled/`); else the one seed's results.
    pub per_seed: bool,
    pub shard: Option<Shard>,
    /// The parameter grid; empty: the experiment as written.
    pub grid: Vec<Swept>,
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// `I/N` with 1 <= I <= N <= 100000.
    fn from_str(s: &str) -> Result<Self, String> {
        let form = || {
            format!(
                "expected I/N with 1 <= I <= N <= 100000 (like 2/8), found `{}`",
                crate::ranges::excerpt(s, 40)
            )
        };
        let (i, n) = s.split_once('/').ok_or_else(form)?;
        let (index, count) = (
            i.trim().parse::<u32>().map_err(|_| form())?,
            n.trim().parse::<u32>().map_err(|_| form())?,
        );
        if index == 0 || index > count || count > 100_000 {
            return Err(form());
        }
        Ok(Shard { index, count })
    }
}

impl Sweep {
    /// The experiment's own seed, unsharded.
    pub fn one(seed: u64) -> Sweep {
        Sweep {
            seeds: vec![seed],
            per_seed: false,
            shard: None,
            grid: Vec::new(),
        }
    }

    /// The sweep a run log's header describes.
    pub fn of_header(h: &Header) -> Sweep {
        Sweep {
            seeds: h.seeds.clone(),
            per_seed: h.per_seed,
            shard: h.shard,
            grid: h.grid.clone(),
        }
    }

    /// The variants of the parameter grid (1 without one).
    pub fn variants(&self) -> u32 {
        self.grid
            .iter()
            .map(|k| k.values.len() as u32)
            .product::<u32>()
            .max(1)
    }

    /// The (variant, seed, run) units this invocation runs, in (variant, seed, run) order,
    /// variants and runs from 1.
    pub fn units(&self, runs: u32) -> Vec<(u32, u64, u32)> {
        let seeds = &self.seeds;
        (1..=self.variants())
            .flat_map(|v| {
                seeds
                    .iter()
                    .flat_map(move |&s| (1..=runs).map(move |r| (v, s, r)))
            })
            .enumerate()
            .filter(|(k, _)| {
                self.shard
                    .is_none_or(|sh| *k as u64 % u64::from(sh.count) == u64::from(sh.index - 1))
            })
            .map(|(_, u)| u)
            .collect()
    }
}
