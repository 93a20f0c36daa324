//! `--format csv` and `results.csv`: tidy data, one row per (run, planner): who and which
//! run, then per level its metrics (the descriptors' columns, in its order) and the level's
//! failure reason. A value that was not measured (no execution table, an execution that
//! never drove) is an empty field.

use crate::experiment::metrics::metric::Kind;
use crate::experiment::metrics::{Level, Metric};
use crate::experiment::results::{Results, RunRecord};
use serde::{Serialize, Serializer};

/// The columns before the metrics: who and which run.
const IDENTITY: [&str; 6] = [
    "experiment",
    "seed",
    "planner",
    "kind",
    "run",
    "learning_seed",
];

/// One field of a row.
enum Field<'a> {
    Text(&'a str),
    Owned(String),
    Whole(u64),
    Metric(Kind, Option<f64>),
}

impl Serialize for Field<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Field::Text(t) => s.serialize_str(t),
            Field::Owned(t) => s.serialize_str(t),
            Field::Whole(n) => s.serialize_u64(*n),
            Field::Metric(_, None) => s.serialize_none(),
            Field::Metric(Kind::Flag, Some(v)) => s.serialize_bool(*v != 0.0),
            // Counts are whole numbers well inside f64's exact integers.
            Field::Metric(Kind::Count, Some(v)) => s.serialize_u64(*v as u64),
            Field::Metric(Kind::Real, Some(v)) => s.serialize_f64(*v),
        }
    }
}

/// The failure column of a level.
fn failure_column(level: Level) -> String {
    format!("{}_failure", level.as_str())
}

fn failure<'a>(level: Level, r: &'a RunRecord) -> Field<'a> {
    match level {
        Level::Planning => Field::Text(r.planning.failure.as_deref().unwrap_or("")),
        Level::Execution => Field::Owned(
            r.execution
                .as_ref()
                .and_then(|e| e.failure.as_ref())
                .map_or_else(String::new, ToString::to_string),
        ),
    }
}

fn of_level(results: &Results, level: Level) -> impl Iterator<Item = &'static Metric> + '_ {
    results
        .metrics
        .iter()
        .copied()
        .filter(move |m| m.level == level)
}

fn header(results: &Results) -> Vec<String> {
    let mut cols: Vec<String> = IDENTITY.map(String::from).to_vec();
    for level in Level::ALL {
        cols.extend(of_level(results, level).map(|m| m.column.to_string()));
        cols.push(failure_column(level));
    }
    cols
}

fn row<'a>(results: &'a Results, r: &'a RunRecord) -> Vec<Field<'a>> {
    let p = &results.planners[r.planner];
    let mut fields = vec![
        Field::Text(&results.experiment),
        Field::Whole(r.seed),
        Field::Text(&p.name),
        Field::Text(&p.kind),
        Field::Whole(u64::from(r.run)),
        Field::Whole(r.learning_seed),
    ];
    for level in Level::ALL {
        fields.extend(of_level(results, level).map(|m| Field::Metric(m.kind, (m.read)(r))));
        fields.push(failure(level, r));
    }
    fields
}

/// The CSV text: a header, then the records planner by planner, runs in order.
pub fn to_string(results: &Results) -> String {
    with_columns(&[], &[(Vec::new(), results)])
}

/// One CSV of several results, each row led by columns of its own (`columns` their names,
/// each results' values beside it): a parameter sweep's `sweep.csv`. The results must
/// share their metrics (those of the first are written).
pub fn with_columns(columns: &[String], results: &[(Vec<String>, &Results)]) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let Some((_, first)) = results.first() else {
        return String::new();
    };
    let mut head = columns.to_vec();
    head.extend(header(first));
    w.write_record(head).expect("writing to a Vec cannot fail");
    for (lead, res) in results {
        for r in res.records() {
            let mut fields: Vec<Field> = lead.iter().map(|v| Field::Text(v)).collect();
            fields.extend(row(res, r));
            w.serialize(fields)
                .expect("rows of plain values always serialise");
        }
    }
    String::from_utf8(w.into_inner().expect("writing to a Vec cannot fail"))
        .expect("csv writes UTF-8")
}
