//! Sweeps: one experiment over several seeds (`--seeds`) and a grid of parameter values
//! (`--set`, `[sweep]`; see [`super::grid`]), split into shards (`--shard i/n`) for a
//! cluster and merged back (`amrlab merge`), and the results files of a sweep, computed
//! from its records alone.
//!
//! A run's record is a pure function of (experiment variant, seed, planner, run) (see
//! [`super::seeds`]), so a record made in a shard, or before a kill, is the one a single
//! uninterrupted run makes; only its CPU and wall timings (the keys containing `time`)
//! differ, as they do between any two runs. The unit of a shard is a (variant, seed, run)
//! triple with all its planners: unit k of the sweep's units in (variant, seed, run) order
//! belongs to shard `k mod n + 1`.
//!
//! The layout of an out folder ([`outputs`], listed in its `index.json`): the results of
//! one seed at the top, or `seed-S/` per seed and `pooled/` over them; with a grid of more
//! than one variant, each variant's in `variant-K/` (from 1) and every run of every variant
//! in `sweep.csv`, a column per swept key in front.

use super::report;
use super::results::{Results, aggregate};
use super::spec::Experiment;
use super::store::runlog::{Contents, FORMAT, Header, Logged};
pub use super::sweep_table::{MAX_SEEDS, Sweep, parse_seeds};
use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

pub use super::store::runlog::Shard;

impl Sweep {
    /// The header of this sweep's run log.
    pub fn header(&self, exp: &Experiment) -> io::Result<Header> {
        Ok(Header {
            amrlab_run_log: FORMAT,
            experiment: exp.name.clone(),
            fingerprint: super::asrun::fingerprint(exp, self)?,
            seeds: self.seeds.clone(),
            per_seed: self.per_seed,
            runs: exp.runs,
            planners: exp.planners.iter().map(|p| p.name.clone()).collect(),
            shard: self.shard,
            grid: self.grid.clone(),
        })
    }
}

/// The number of records a complete run log with `h` holds.
pub fn expected_records(h: &Header) -> usize {
    Sweep::of_header(h).units(h.runs).len() * h.planners.len()
}

/// `exp` with `seed` as its experiment seed.
pub fn with_seed(exp: &Experiment, seed: u64) -> Experiment {
    let mut e = exp.clone();
    e.seed = seed;
    e
}

/// The results of a sweep from its records, each with the folder (inside the out folder)
/// its files go to: per variant (`variant-K/` when the grid has more than one), the one
/// seed's results, or `seed-S/` per seed and `pooled/` over all seeds, whose records keep
/// their seed and their run within it. `variants[k]` is variant k + 1's experiment.
pub fn outputs(
    variants: &[Experiment],
    sweep: &Sweep,
    records: &[Logged],
    complete: bool,
) -> Vec<(PathBuf, Results)> {
    let mut by_unit: BTreeMap<(u32, u64), Vec<_>> = BTreeMap::new();
    for l in records {
        by_unit
            .entry((l.variant, l.record.seed))
            .or_default()
            .push(l.record.clone());
    }
    let values = super::grid::variants(&sweep.grid);
    let mut out = Vec::new();
    for (k, exp) in variants.iter().enumerate() {
        let v = k as u32 + 1;
        let of_seed = |s: u64| by_unit.get(&(v, s)).cloned().unwrap_or_default();
        let top = if variants.len() > 1 {
            PathBuf::from(format!("variant-{v}"))
        } else {
            PathBuf::new()
        };
        let swept: Vec<(String, toml::Value)> = sweep
            .grid
            .iter()
            .zip(values.get(k).into_iter().flatten())
            .map(|(key, value)| (key.key.clone(), (*value).clone()))
            .collect();
        let mut add = |dir: PathBuf, mut r: Results| {
            r.variant = (!swept.is_empty()).then(|| super::results::Variant {
                index: v,
                values: swept.clone(),
            });
            out.push((dir, r));
        };
        if !sweep.per_seed {
            let seed = sweep.seeds.first().copied().unwrap_or(exp.seed);
            add(
                top,
                aggregate(&with_seed(exp, seed), of_seed(seed), complete),
            );
            continue;
        }
        for &s in &sweep.seeds {
            add(
                top.join(format!("seed-{s}")),
                aggregate(&with_seed(exp, s), of_seed(s), complete),
            );
        }
        let mut pooled_exp = with_seed(exp, sweep.seeds[0]);
        pooled_exp.runs = exp.runs * sweep.seeds.len() as u32;
        let pooled_records = sweep.seeds.iter().flat_map(|&s| of_seed(s)).collect();
        let mut pooled = aggregate(&pooled_exp, pooled_records, complete);
        pooled.seeds = Some(sweep.seeds.clone());
        add(top.join("pooled"), pooled);
    }
    out
}

/// The results files of each output ([`report::results_files`]), as (path inside the out
/// folder, bytes): the same reporters as `--format csv|json`; with a grid of variants,
/// `sweep.csv`; and the folder's `index.json`.
pub fn files(sweep: &Sweep, outputs: &[(PathBuf, Results)]) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<(PathBuf, Vec<u8>)> = outputs
        .iter()
        .flat_map(|(dir, r)| {
            report::results_files(r)
                .into_iter()
                .map(|(name, text)| (dir.join(name), text.into_bytes()))
        })
        .collect();
    if sweep.variants() > 1 {
        files.push((
            PathBuf::from(report::index::SWEEP_CSV),
            report::index::sweep_csv(sweep, outputs).into_bytes(),
        ));
    }
    files.push((
        PathBuf::from(report::index::INDEX),
        report::index::index_json(sweep, outputs).into_bytes(),
    ));
    files
}

/// Why run logs cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("{} is not of the same sweep as {}: {what}", other.display(), first.display())]
    Different {
        first: PathBuf,
        other: PathBuf,
        what: String,
    },
    #[error("run {run} of {planner} (seed {seed}) is in both {} and {}", a.display(), b.display())]
    Duplicate {
        run: u32,
        planner: String,
        seed: u64,
        a: PathBuf,
        b: PathBuf,
    },
    #[error(
        "{missing} of {expected} runs are missing (the first: run {run} of {planner}, seed {seed}{}); merge the folders of every shard",
        if *variant > 0 { format!(", variant {variant}") } else { String::new() }
    )]
    Missing {
        missing: usize,
        expected: usize,
        run: u32,
        planner: String,
        seed: u64,
        /// 0 without a grid.
        variant: u32,
    },
    #[error("no run log to merge")]
    Empty,
}

/// What differs between two headers of the same sweep (`file` and `shard` aside), or
/// None.
pub fn header_difference(a: &Header, b: &Header) -> Option<String> {
    let mut d = Vec::new();
    if a.experiment != b.experiment {
        d.push(format!(
            "experiment `{}` vs `{}`",
            a.experiment, b.experiment
        ));
    }
    if a.fingerprint != b.fingerprint {
        d.push("the experiment file, its map or the options it ran with differ".into());
    }
    if a.seeds != b.seeds || a.per_seed != b.per_seed {
        d.push(format!(
            "seeds {} vs {}",
            seeds_label(&a.seeds, a.per_seed),
            seeds_label(&b.seeds, b.per_seed)
        ));
    }
    if a.runs != b.runs {
        d.push(format!("{} vs {} runs", a.runs, b.runs));
    }
    if a.grid != b.grid {
        let show = |h: &Header| {
            h.grid
                .iter()
                .map(|k| k.key.as_str())
                .collect::<Vec<_>>()
                .join(",")
        };
        d.push(format!("swept keys [{}] vs [{}]", show(a), show(b)));
    }
    if a.planners != b.planners {
        d.push(format!(
            "planners {} vs {}",
            a.planners.join(","),
            b.planners.join(",")
        ));
    }
    (!d.is_empty()).then(|| d.join("; "))
}

/// `--seed 3` or `--seeds 1,2,3`, as the command line says it.
pub fn seeds_label(seeds: &[u64], per_seed: bool) -> String {
    let list: Vec<String> = seeds.iter().map(u64::to_string).collect();
    if per_seed {
        format!("--seeds {}", list.join(","))
    } else {
        format!("--seed {}", list.join(","))
    }
}

/// Combine the run logs of the shards of one sweep (or of whole runs of it) into the
/// complete sweep: its header (unsharded) and every record, each once.
pub fn merge(logs: Vec<(PathBuf, Contents)>) -> Result<(Header, Vec<Logged>), MergeError> {
    let mut logs = logs.into_iter();
    let (first_dir, first) = logs.next().ok_or(MergeError::Empty)?;
    let mut header = first.header;
    header.shard = None;
    let mut from: BTreeMap<(u32, u64, usize, u32), (PathBuf, Logged)> = BTreeMap::new();
    let names = header.planners.clone();
    let mut add = |dir: &Path, records: Vec<Logged>| {
        for l in records {
            if let Some((a, _)) = from.get(&l.key()) {
                return Err(MergeError::Duplicate {
                    run: l.record.run,
                    planner: names[l.record.planner].clone(),
                    seed: l.record.seed,
                    a: a.clone(),
                    b: dir.to_path_buf(),
                });
            }
            from.insert(l.key(), (dir.to_path_buf(), l));
        }
        Ok(())
    };
    add(&first_dir, first.records)?;
    for (dir, c) in logs {
        if let Some(what) = header_difference(&header, &c.header) {
            return Err(MergeError::Different {
                first: first_dir,
                other: dir,
                what,
            });
        }
        add(&dir, c.records)?;
    }
    let expected = expected_records(&header);
    let sweep = Sweep::of_header(&header);
    let planners = header.planners.len();
    let missing: Vec<(u32, u64, usize, u32)> = sweep
        .units(header.runs)
        .into_iter()
        .flat_map(|(v, s, r)| (0..planners).map(move |p| (v, s, p, r)))
        .filter(|k| !from.contains_key(k))
        .collect();
    if let Some(&(v, seed, p, run)) = missing.first() {
        return Err(MergeError::Missing {
            missing: missing.len(),
            expected,
            run,
            planner: header.planners[p].clone(),
            seed,
            variant: if header.grid.is_empty() { 0 } else { v },
        });
    }
    Ok((header, from.into_values().map(|(_, l)| l).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_units() {
        let sweep = |shard| Sweep {
            seeds: vec![1, 2, 3],
            per_seed: true,
            shard,
            grid: vec![super::super::grid::parse_set("planner.QL.alpha=0.1,0.2").unwrap()],
        };
        let all = sweep(None).units(5);
        assert_eq!(all.len(), 30);
        let mut joined: Vec<(u32, u64, u32)> = (1..=3)
            .flat_map(|i| sweep(Some(Shard { index: i, count: 3 })).units(5))
            .collect();
        assert_eq!(joined.len(), 30);
        joined.sort();
        assert_eq!(joined, all);
        assert_eq!(
            sweep(Some(Shard { index: 2, count: 3 })).units(5)[0],
            (1, 1, 2),
            "runs count from 1: the second unit is seed 1's run 2"
        );
        // The run log's check of a record's shard agrees with the units.
        let exp =
            crate::experiment::spec::load(std::path::Path::new("../../experiments/fig1.toml"))
                .unwrap();
        for i in 1..=3 {
            let mut e = exp.clone();
            e.runs = 5;
            let sw = sweep(Some(Shard { index: i, count: 3 }));
            let h = sw.header(&e).unwrap();
            for (v, s, r) in sw.units(5) {
                assert!(h.in_shard(h.unit_index(v, s, r).unwrap()), "{v} {s} {r}");
            }
            assert_eq!(expected_records(&h), 10 * 2);
        }
    }

    #[test]
    fn seeds_and_shards_parse_and_refuse() {
        assert_eq!(parse_seeds("1..3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_seeds("1..=3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_seeds("7, 2,9").unwrap(), [7, 2, 9]);
        for bad in ["", "3..1", "1..5000", "1,1", "a", "1..x"] {
            assert!(parse_seeds(bad).is_err(), "{bad}");
        }
        assert_eq!(
            "2/3".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 3 }
        );
        for bad in ["0/3", "4/3", "1", "1/0", "x/2", "1/200000"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
