//! Range checks of an experiment file: every numeric key against its [`RangeTable`], the
//! fault pointed at the value itself (`file:line:col`, the dotted key, the range).
//!
//! The tables live beside the parameter structs (`ExecutionParams::RANGES`, each planner
//! kind's `ranges()`); the file-level keys are here. `docs/ranges.md` lists them all
//! ([`reference`]).

use super::kinds::Kinds;
use crate::control::registry::Registry as Controllers;
use crate::exec::backend::BACKENDS;
use crate::exec::{ExecutionParams, TrackingSpec};
use crate::ranges::{KeyRange, RangeTable, excerpt};
use std::ops::Range;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Runs per planner, in the file and on the command line.
pub const MAX_RUNS: u32 = 100_000;

/// The keys at the top of an experiment file, and the tables below it.
pub const TOP: RangeTable = RangeTable {
    keys: &[
        KeyRange::whole("runs", 1, MAX_RUNS as u64, "runs per planner"),
        KeyRange::above("cell_size_m", 0.0, 100.0, "m"),
        KeyRange::whole("inflate_cells", 0, 1000, "cells"),
    ],
    tables: &[
        ("execution", &ExecutionParams::RANGES),
        ("tracking", &TrackingSpec::RANGES),
    ],
};

/// A `[[dynamic_obstacle]]` table (its `path` cells must lie on the map's free cells).
pub const OBSTACLE: RangeTable = RangeTable {
    keys: &[KeyRange::real("speed", 0.0, 10.0, "cells per grid step")],
    tables: &[],
};

/// A value outside its range.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct OutOfRange {
    /// The value's bytes in the file.
    pub span: Range<usize>,
    /// The dotted key (`execution.avoid.horizon_s`).
    pub field: String,
    pub message: String,
}

/// Check every numeric key of `text` that has a range. A file that does not parse as
/// TOML passes here (the typed reading reports it).
pub(crate) fn check(text: &str, kinds: &Kinds) -> Result<(), OutOfRange> {
    let Ok(doc) = DeTable::parse(text) else {
        return Ok(());
    };
    let doc = doc.get_ref();
    walk(text, doc, &TOP, "")?;
    for (name, item) in array_tables(doc, "planner") {
        let kind = match item.get("kind").map(Spanned::get_ref) {
            Some(DeValue::String(k)) => kinds.planners.get(k),
            _ => None,
        };
        if let Some(kind) = kind {
            walk(text, item, kind.ranges(), name)?;
        }
    }
    for (name, item) in array_tables(doc, "dynamic_obstacle") {
        walk(text, item, &OBSTACLE, name)?;
    }
    // Tables whose keys depend on a kind: `[robot]` by its backend, `[execution.controller]`
    // by its controller.
    if let Some(robot) = table(doc, "robot") {
        let backend = string(robot, "backend").unwrap_or("sim");
        if let Some((_, ranges)) = BACKENDS.iter().find(|(b, _)| *b == backend) {
            walk(text, robot, ranges, "robot")?;
        }
    }
    if let Some(c) = table(doc, "execution").and_then(|e| table(e, "controller")) {
        let kind = string(c, "kind").unwrap_or(Controllers::DEFAULT);
        if let Some(k) = kinds.controllers.get(kind) {
            walk(text, c, k.ranges(), "execution.controller")?;
        }
    }
    Ok(())
}

fn table<'a>(doc: &'a DeTable<'a>, key: &str) -> Option<&'a DeTable<'a>> {
    match doc.get(key).map(Spanned::get_ref) {
        Some(DeValue::Table(t)) => Some(t),
        _ => None,
    }
}

fn string<'a>(doc: &'a DeTable<'a>, key: &str) -> Option<&'a str> {
    match doc.get(key).map(Spanned::get_ref) {
        Some(DeValue::String(s)) => Some(s.as_ref()),
        _ => None,
    }
}

/// The tables of the array `key` (`[[planner]]`), each with its field prefix.
fn array_tables<'a>(
    doc: &'a DeTable<'a>,
    key: &'static str,
) -> Vec<(&'static str, &'a DeTable<'a>)> {
    match doc.get(key).map(Spanned::get_ref) {
        Some(DeValue::Array(items)) => items
            .iter()
            .filter_map(|v| match v.get_ref() {
                DeValue::Table(t) => Some((key, t)),
                _ => None,
            })
            .collect(),
        _ => Vec::new(),
    }
}

fn walk(text: &str, table: &DeTable, ranges: &RangeTable, prefix: &str) -> Result<(), OutOfRange> {
    for (key, value) in table.iter() {
        let key = key.get_ref().as_ref();
        let field = if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        };
        let number = match value.get_ref() {
            DeValue::Integer(i) => i128::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|v| v as f64),
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            DeValue::Table(t) => {
                if let Some(sub) = ranges.table(key) {
                    walk(text, t, sub, &field)?;
                }
                continue;
            }
            DeValue::Array(items) => {
                // An array of tables (`[[robot.car_drive]]`): each against the table's ranges.
                if let Some(sub) = ranges.table(key) {
                    for (i, item) in items.iter().enumerate() {
                        if let DeValue::Table(t) = item.get_ref() {
                            walk(text, t, sub, &format!("{field}[{i}]"))?;
                        }
                    }
                }
                continue;
            }
            _ => continue,
        };
        let (Some(v), Some(range)) = (number, ranges.key(key)) else {
            continue;
        };
        if !range.accepts(v) {
            let span = value.span();
            let found = text.get(span.clone()).unwrap_or_default();
            return Err(OutOfRange {
                span,
                field,
                message: format!(
                    "{} is out of range; allowed: {}. Use a value in that range (docs/ranges.md lists every key)",
                    excerpt(found.trim(), 40),
                    range.describe()
                ),
            });
        }
    }
    Ok(())
}

/// The reference of every range, as the Markdown of `docs/ranges.md`.
pub fn reference(kinds: &Kinds) -> String {
    let mut out = String::from(
        "# Valid ranges of the experiment keys\n\n\
         Generated from the range tables in the code (`cargo test --lib ranges_doc` checks\n\
         this file; `AMRLAB_BLESS=1 cargo test --lib ranges_doc` rewrites it). A value outside\n\
         its range is refused by `amrlab check` and `amrlab run` with exit code 2, naming the\n\
         file, line and column of the value, the key and the range. `seed` takes any whole\n\
         number from 0 (TOML integers end at 2^63 - 1); `start`, `goal` and the cells of a\n\
         patrol's `path` must be free cells of the map.\n\n",
    );
    let mut section = |title: &str, rows: Vec<(String, KeyRange)>| {
        out.push_str(&format!(
            "## {title}\n\n| key | valid values |\n| --- | --- |\n"
        ));
        for (k, r) in rows {
            out.push_str(&format!("| `{k}` | {} |\n", r.describe()));
        }
        out.push('\n');
    };
    section("Experiment file", TOP.flatten(""));
    section(
        "`[[dynamic_obstacle]]`",
        OBSTACLE.flatten("dynamic_obstacle"),
    );
    for (backend, ranges) in BACKENDS {
        section(
            &format!("`[robot] backend = \"{backend}\"`"),
            ranges.flatten("robot"),
        );
    }
    for kind in kinds.controllers.kinds() {
        let rows = kind.ranges().flatten("execution.controller");
        if !rows.is_empty() {
            section(
                &format!("`[execution.controller] kind = \"{}\"`", kind.kind()),
                rows,
            );
        }
    }
    for kind in kinds.planners.kinds() {
        let rows = kind.ranges().flatten("planner");
        if !rows.is_empty() {
            section(&format!("`[[planner]] kind = \"{}\"`", kind.kind()), rows);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> OutOfRange {
        check(text, &Kinds::builtin()).expect_err("out of range")
    }

    #[test]
    fn faults_point_at_the_value_and_name_the_dotted_key() {
        let text = "name = \"x\"\n[execution.follow]\npx_per_cell = 4294967296.0\n";
        let e = err(text);
        assert_eq!(e.field, "execution.follow.px_per_cell");
        assert_eq!(&text[e.span.clone()], "4294967296.0");
        assert!(e.message.contains("1 <= value <= 100"), "{}", e.message);
        let e = err("[execution.prediction]\nhorizon_s = 1e300\n");
        assert_eq!(e.field, "execution.prediction.horizon_s");
        let e = err("[execution.controller]\nmax_turn_rad = 9\n");
        assert_eq!(e.field, "execution.controller.max_turn_rad");
        let e = err("[execution.controller]\nkind = \"dwa\"\nrollout_s = 99\n");
        assert_eq!(e.field, "execution.controller.rollout_s");
        let e = err("[robot]\nwheel_noise_rel = 2\n");
        assert_eq!(e.field, "robot.wheel_noise_rel");
        let e = err("[robot]\nbackend = \"microbit\"\nradio_band = 99\n");
        assert_eq!(e.field, "robot.radio_band");
        let e = err("[robot.drive]\ndead_band = 300\n");
        assert_eq!(e.field, "robot.drive.dead_band");
        let e = err(
            "[robot]\n[[robot.car_drive]]\ncar = 1\n[[robot.car_drive]]\ncar = 2\nmax_speed_mps = -1\n",
        );
        assert_eq!(e.field, "robot.car_drive[1].max_speed_mps");
        let e = err("[[planner]]\nkind = \"doql\"\n[planner.ql]\nalpha = 1.5\n");
        assert_eq!(e.field, "planner.ql.alpha");
        let e = err("[[planner]]\nkind = \"ql\"\ngamma = -1\n");
        assert_eq!(e.field, "planner.gamma");
        let e = err("[[dynamic_obstacle]]\npath = [[1, 1]]\nspeed = 1e18\n");
        assert_eq!(e.field, "dynamic_obstacle.speed");
        assert_eq!(err("inflate_cells = 4294967297\n").field, "inflate_cells");
        assert_eq!(err("runs = 4294967295\n").field, "runs");
    }

    /// The range tables are the one check of these keys: nothing behind them checks again.
    #[test]
    fn the_tables_refuse_what_no_later_check_sees() {
        for (text, field) in [
            ("runs = 0\n", "runs"),
            ("cell_size_m = nan\n", "cell_size_m"),
            ("cell_size_m = -0.05\n", "cell_size_m"),
            ("[robot]\nbackend = \"microbit\"\nbaud = 0\n", "robot.baud"),
            (
                "[robot]\nbackend = \"microbit\"\nradio_band = 84\n",
                "robot.radio_band",
            ),
            (
                "[[dynamic_obstacle]]\npath = [[1, 1]]\nspeed = -1\n",
                "dynamic_obstacle.speed",
            ),
            (
                "[[dynamic_obstacle]]\npath = [[1, 1]]\nspeed = inf\n",
                "dynamic_obstacle.speed",
            ),
        ] {
            assert_eq!(err(text).field, field, "{text}");
        }
    }

    #[test]
    fn values_in_range_and_unknown_kinds_pass() {
        let ok = "runs = 3\n[robot]\npacing = 0\n[[planner]]\nkind = \"nope\"\nalpha = 9\n";
        assert_eq!(check(ok, &Kinds::builtin()), Ok(()));
        assert_eq!(check("not = [toml", &Kinds::builtin()), Ok(()));
    }

    /// Every numeric key of every parameter struct has a range, and every default is in it.
    #[test]
    fn every_numeric_key_has_a_range_that_holds_its_default() {
        fn leaves(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, f64)>) {
            match v {
                serde_json::Value::Number(n) => out.push((prefix.to_string(), n.as_f64().unwrap())),
                serde_json::Value::Object(m) => {
                    for (k, v) in m {
                        leaves(&format!("{prefix}.{k}"), v, out);
                    }
                }
                _ => {}
            }
        }
        let check_struct = |value: serde_json::Value, table: &RangeTable, name: &str| {
            let mut found = Vec::new();
            leaves(name, &value, &mut found);
            let known = table.flatten(name);
            let missing: Vec<&String> = found
                .iter()
                .filter(|(key, _)| !known.iter().any(|(k, _)| k == key))
                .map(|(key, _)| key)
                .collect();
            assert!(missing.is_empty(), "keys without a range: {missing:?}");
            for (key, default) in found {
                let (_, r) = known.iter().find(|(k, _)| *k == key).unwrap();
                assert!(
                    r.accepts(default),
                    "{key}: default {default} outside {}",
                    r.describe()
                );
            }
        };
        fn json<T: serde::Serialize>(v: &T) -> serde_json::Value {
            serde_json::to_value(v).unwrap()
        }
        check_struct(
            json(&ExecutionParams::default()),
            &ExecutionParams::RANGES,
            "execution",
        );
        check_struct(
            json(&crate::exec::MicrobitSpec::default()),
            &crate::exec::MicrobitSpec::RANGES,
            "robot",
        );
        check_struct(
            json(&crate::exec::SimSpec::default()),
            &crate::exec::SimSpec::RANGES,
            "robot",
        );
        check_struct(
            json(&TrackingSpec::default()),
            &TrackingSpec::RANGES,
            "tracking",
        );
        let kinds = Kinds::builtin();
        for kind in kinds.planners.kinds() {
            let config = kind.configure(toml::Table::new()).unwrap();
            check_struct(config.params(), kind.ranges(), "planner");
        }
        for kind in kinds.controllers.kinds() {
            let config = kind.configure(toml::Table::new()).unwrap();
            check_struct(config.params(), kind.ranges(), "execution.controller");
        }
    }

    #[test]
    fn ranges_doc_is_up_to_date() {
        let want = reference(&Kinds::builtin());
        crate::assert_generated_doc("docs/ranges.md", &want, "ranges_doc");
    }
}
