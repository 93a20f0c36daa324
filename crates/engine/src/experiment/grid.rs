//! Parameter sweeps: a grid of values for dotted keys of the experiment file
//! (`--set planner.QL.alpha=0.1,0.5`, or the file's `[sweep]` table), each of whose
//! variants is the experiment with those values written in, checked as any experiment
//! file is.
//!
//! A key names a value of the file: `execution.max_speed_mps`,
//! `execution.controller.max_turn_rad` (tables are made as needed), `planner.NAME.key`
//! for the `[[planner]]` row of that name (or of that kind's default name), and
//! `dynamic_obstacle.K.key` for the K-th obstacle (from 1). The variants are the grid of
//! every key's values, the last key varying fastest.

use super::kinds::Kinds;
use super::spec::{Experiment, SpecError};
use super::store::runlog::Swept;
pub use super::sweep_table::{SweepTable, check_key, parse_set};

/// The grid's variants: for each, one value per key (in the keys' order).
pub fn variants(grid: &[Swept]) -> Vec<Vec<&toml::Value>> {
    let mut out: Vec<Vec<&toml::Value>> = vec![Vec::new()];
    for k in grid {
        out = out
            .into_iter()
            .flat_map(|pre| {
                k.values.iter().map(move |v| {
                    let mut p = pre.clone();
                    p.push(v);
                    p
                })
            })
            .collect();
    }
    out
}

/// Set `key` (dotted) to `value` in the experiment file's `table`.
pub fn set_key(
    kinds: &Kinds,
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let (mut at, rest): (&mut toml::Table, &[&str]) = match parts[0] {
        "planner" | "dynamic_obstacle" => {
            let rows = match table.get_mut(parts[0]) {
                Some(toml::Value::Array(a)) => a,
                _ => return Err(format!("`{key}`: the file has no [[{}]]", parts[0])),
            };
            let names: Vec<String> = rows.iter().map(|r| row_name(kinds, r)).collect();
            let i = if parts[0] == "planner" {
                names.iter().position(|n| n == parts[1]).ok_or_else(|| {
                    format!(
                        "`{key}`: no planner is named `{}`; the planners are {}",
                        parts[1],
                        names.join(", ")
                    )
                })?
            } else {
                parts[1]
                    .parse::<usize>()
                    .ok()
                    .filter(|k| (1..=rows.len()).contains(k))
                    .map(|k| k - 1)
                    .ok_or_else(|| {
                        format!("`{key}`: give the obstacle's number, 1..={}", rows.len())
                    })?
            };
            match &mut rows[i] {
                toml::Value::Table(t) => (t, &parts[2..]),
                _ => return Err(format!("`{key}`: not a table")),
            }
        }
        _ => (table, &parts[..]),
    };
    let Some((last, path)) = rest.split_last() else {
        return Err(format!("`{key}` names a table, not a value"));
    };
    for p in path {
        let next = at
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        at = match next {
            toml::Value::Table(t) => t,
            _ => return Err(format!("`{key}`: `{p}` is not a table")),
        };
    }
    at.insert(last.to_string(), value);
    Ok(())
}

/// A `[[planner]]` row's name: its `name`, else its kind's default name.
fn row_name(kinds: &Kinds, row: &toml::Value) -> String {
    if let Some(n) = row.get("name").and_then(toml::Value::as_str) {
        return n.to_string();
    }
    row.get("kind")
        .and_then(toml::Value::as_str)
        .and_then(|k| kinds.planners.get(k))
        .map_or_else(String::new, |k| k.default_name().to_string())
}

/// The experiment `base` (as its file reads, without its `[sweep]`) with `values` set at
/// the grid's keys, checked as any experiment file is.
pub fn variant(
    kinds: &Kinds,
    base: &Experiment,
    grid: &[Swept],
    values: &[&toml::Value],
) -> Result<Experiment, SpecError> {
    let fault = |message: String| SpecError {
        file: base.file.clone(),
        line: 0,
        column: 0,
        field: Some("sweep".into()),
        message,
    };
    let mut table: toml::Table =
        toml::from_str(&base.source).map_err(|e| fault(e.message().to_string()))?;
    table.remove("sweep");
    let mut what = Vec::new();
    for (k, v) in grid.iter().zip(values) {
        set_key(kinds, &mut table, &k.key, (*v).clone()).map_err(fault)?;
        what.push(format!("{} = {v}", k.key));
    }
    let text = toml::to_string(&table).map_err(|e| fault(e.to_string()))?;
    let mut exp = super::spec::parse_with(kinds, &base.file, &text).map_err(|e| {
        fault(format!(
            "the variant {}: {}{}",
            what.join(", "),
            e.field
                .map(|f| format!("field `{f}`: "))
                .unwrap_or_default(),
            e.message
        ))
    })?;
    (exp.runs, exp.seed) = (base.runs, base.seed);
    exp.robot = base.robot.clone();
    Ok(exp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_values_parse_as_toml_and_the_grid_varies_the_last_key_fastest() {
        let s = parse_set("planner.QL.alpha=0.1, 0.5").unwrap();
        assert_eq!(s.key, "planner.QL.alpha");
        assert_eq!(s.values, [toml::Value::Float(0.1), toml::Value::Float(0.5)]);
        let w = parse_set("execution.mode=fast,2").unwrap();
        assert_eq!(w.values[0], toml::Value::String("fast".into()));
        assert_eq!(w.values[1], toml::Value::Integer(2));
        let grid = [s.clone(), w];
        let v = variants(&grid);
        assert_eq!(v.len(), 4);
        assert_eq!(v[1], [&s.values[0], &toml::Value::Integer(2)]);
        for bad in [
            "runs=1,2",
            "planner.QL=1",
            "planner.QL.name=x",
            "alpha",
            "a..b=1",
        ] {
            assert!(parse_set(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_sweep_table_reads_dotted_and_nested_keys_and_seeds() {
        let t: toml::Table = toml::from_str(
            "seeds = \"1..3\"\n\"planner.QL.alpha\" = [0.1]\nexecution = { max_speed_mps = [0.1, 0.2] }",
        )
        .unwrap();
        let s = SweepTable::parse(t).unwrap();
        assert_eq!(s.seeds, Some(vec![1, 2, 3]));
        let keys: Vec<&str> = s.grid.iter().map(|k| k.key.as_str()).collect();
        assert_eq!(keys, ["execution.max_speed_mps", "planner.QL.alpha"]);
        let bad: toml::Table = toml::from_str("x = 3").unwrap();
        assert!(SweepTable::parse(bad).unwrap_err().1.contains("an array"));
    }
}
