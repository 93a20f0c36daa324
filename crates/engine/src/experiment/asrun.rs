//! The experiment as run: the experiment file's table with what the command line changed
//! written in (`--runs`, `--seed`, `--seeds`, `--set`, `--port`), which an out folder keeps
//! as `experiment.toml` beside a copy of its map (`maps/NAME`, the map's own file name), so that
//! `amrlab run DIR/experiment.toml` runs it again; and its fingerprint, which tells one
//! experiment as run from another whatever the file's layout, comments or place.

use super::spec::Experiment;
use super::sweep_table::Sweep;
use std::io;
use std::path::PathBuf;

/// The copy of the experiment file in an out folder.
pub const EXPERIMENT_COPY: &str = "experiment.toml";
/// The folder of the map's copy, which the copy's `map` names (`maps/NAME`).
pub const MAP_FOLDER: &str = "maps";

/// Where the copy of `exp`'s map goes in an out folder: `maps/` and its file name.
pub fn map_copy(exp: &Experiment) -> PathBuf {
    let name = exp
        .map_path
        .file_name()
        .map_or_else(|| "map.map".into(), |n| n.to_os_string());
    PathBuf::from(MAP_FOLDER).join(name)
}

fn bad(e: impl std::fmt::Display) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, e.to_string())
}

/// The experiment file's table as run by `sweep`, its `map` key `map`.
fn table(exp: &Experiment, sweep: &Sweep, map: String) -> io::Result<toml::Table> {
    let mut t: toml::Table = toml::from_str(&exp.source).map_err(bad)?;
    t.insert("map".into(), toml::Value::String(map));
    t.insert("runs".into(), toml::Value::Integer(i64::from(exp.runs)));
    let seed = sweep.seeds.first().copied().unwrap_or(exp.seed);
    let seed = i64::try_from(seed).map_err(|_| bad("a seed above 2^63 cannot be written"))?;
    t.insert("seed".into(), toml::Value::Integer(seed));
    let mut sw = toml::Table::new();
    if sweep.per_seed {
        let seeds = sweep
            .seeds
            .iter()
            .map(|&s| i64::try_from(s).map(toml::Value::Integer))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| bad("a seed above 2^63 cannot be written"))?;
        sw.insert("seeds".into(), toml::Value::Array(seeds));
    }
    for k in &sweep.grid {
        sw.insert(k.key.clone(), toml::Value::Array(k.values.clone()));
    }
    if sw.is_empty() {
        t.remove("sweep");
    } else {
        t.insert("sweep".into(), toml::Value::Table(sw));
    }
    // The robots as resolved (`--port`, `--lockstep`), and tracking paths made absolute:
    // the copy lives elsewhere.
    let robot = toml::Value::try_from(&exp.robot).map_err(bad)?;
    t.insert("robot".into(), robot);
    if t.contains_key("tracking") {
        let mut tracking = exp.tracking.clone();
        if let Some(dir) = tracking
            .frames
            .as_ref()
            .and_then(|f| f.strip_prefix("dir:"))
        {
            tracking.frames = Some(format!("dir:{}", absolute(dir.into()).display()));
        }
        tracking.calibration = tracking.calibration.map(absolute);
        t.insert(
            "tracking".into(),
            toml::Value::try_from(&tracking).map_err(bad)?,
        );
    }
    Ok(t)
}

fn absolute(p: PathBuf) -> PathBuf {
    std::path::absolute(&p).unwrap_or(p)
}

/// JSON with every table's keys sorted: the same for any layout of the same values.
fn canonical(v: &toml::Value, out: &mut String) {
    match v {
        toml::Value::Table(t) => {
            let mut keys: Vec<&String> = t.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&serde_json::Value::String((*k).clone()).to_string());
                out.push(':');
                canonical(&t[k.as_str()], out);
            }
            out.push('}');
        }
        toml::Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                canonical(x, out);
            }
            out.push(']');
        }
        other => out.push_str(&serde_json::to_string(other).unwrap_or_default()),
    }
}

/// The fingerprint of `exp` as run by `sweep`: SHA-256 (its first 16 bytes, as hex) of the
/// table as run, with the map's SHA-256 in place of its path. The same experiment run from
/// its copy in an out folder has the same fingerprint.
pub fn fingerprint(exp: &Experiment, sweep: &Sweep) -> io::Result<String> {
    let t = table(exp, sweep, format!("sha256:{}", exp.map_sha256))?;
    let mut text = String::new();
    canonical(&toml::Value::Table(t), &mut text);
    Ok(super::spec::sha256_hex(text.as_bytes())[..32].to_string())
}

/// The files of the copy: `experiment.toml` (the table as run, its map [`map_copy`])
/// and the map's bytes as read when the experiment was loaded.
pub fn copy_files(exp: &Experiment, sweep: &Sweep) -> io::Result<Vec<(PathBuf, Vec<u8>)>> {
    let copy = map_copy(exp);
    let t = table(exp, sweep, copy.to_string_lossy().into_owned())?;
    let map = std::fs::read(&exp.map_path)?;
    if super::spec::sha256_hex(&map) != exp.map_sha256 {
        return Err(bad(format!(
            "{} changed while the experiment ran",
            exp.map_path.display()
        )));
    }
    let mut text = format!(
        "# The experiment `{}` as amrlab {} ran it: `amrlab run` on this file runs it again.\n\
         # From {}, with the command line's options written in; its map is {}.\n\n",
        exp.name,
        env!("CARGO_PKG_VERSION"),
        exp.file.display(),
        copy.display()
    );
    text.push_str(&toml::to_string(&t).map_err(bad)?);
    Ok(vec![
        (PathBuf::from(EXPERIMENT_COPY), text.into_bytes()),
        (copy, map),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::spec;

    #[test]
    fn the_copy_has_the_fingerprint_of_the_run_it_copies() {
        let exp = spec::load(std::path::Path::new("../../experiments/fig1.toml")).unwrap();
        let mut e = exp.clone();
        e.runs = 3;
        let sweep = Sweep {
            seeds: vec![4, 5],
            per_seed: true,
            shard: None,
            grid: vec![crate::experiment::grid::parse_set("planner.QL.alpha=0.1,0.5").unwrap()],
        };
        let want = fingerprint(&e, &sweep).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let files = copy_files(&e, &sweep).unwrap();
        crate::experiment::store::commit::write_together(dir.path(), &files).unwrap();
        let copy = spec::load(&dir.path().join(EXPERIMENT_COPY)).unwrap();
        assert_eq!(copy.runs, 3);
        assert_eq!(copy.sweep.seeds, Some(vec![4, 5]));
        assert_eq!(copy.sweep.grid, sweep.grid);
        assert_eq!(fingerprint(&copy, &sweep).unwrap(), want);
        // Another sweep, seed or run count is another experiment as run.
        assert_ne!(fingerprint(&exp, &sweep).unwrap(), want);
        let one = Sweep::one(4);
        assert_ne!(fingerprint(&e, &one).unwrap(), want);
    }
}
