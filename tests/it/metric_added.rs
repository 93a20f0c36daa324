//! A metric added as one descriptor reaches every output: the CSV column, the table,
//! results.json's summary and the bar figure, with nothing else written for it, and
//! nothing else in those outputs moving.

use amrlab::plot::{PlotData, svgs};
use amrlab_engine::experiment::metrics::descriptor::METRICS;
use amrlab_engine::experiment::metrics::metric::{Fold, Kind, Level, Metric, Over};
use amrlab_engine::experiment::report::{csv, json, table};
use amrlab_engine::experiment::results::{Results, aggregate_with};
use amrlab_engine::experiment::runner::{Quiet, RunOptions, run};
use amrlab_engine::experiment::spec;
use std::path::Path;

/// The new metric: the robot's mean speed over a successful execution, read from what
/// the record already holds.
static SPEED: Metric = Metric::new(
    Level::Execution,
    "mean_speed_mps",
    Kind::Real,
    Fold::Stat(Over::Successful),
    |r| {
        let e = r.execution.as_ref()?;
        Some(e.distance_m? / e.time_taken_s?)
    },
)
.label("Mean speed", "m/s")
.doc("distance travelled / time taken")
.higher_better()
.figure();

fn results() -> (Results, Results) {
    let mut exp = spec::load(Path::new("experiments/paper-static.toml")).expect("loads");
    exp.runs = 3;
    let opts = RunOptions {
        threads: 1,
        ..RunOptions::default()
    };
    let plain = run(&exp, &opts, &Quiet);
    let with_speed: Vec<&'static Metric> = METRICS.iter().copied().chain([&SPEED]).collect();
    let metrics: &'static [&'static Metric] = Box::leak(with_speed.into_boxed_slice());
    let records = plain.records().cloned().collect();
    let added = aggregate_with(metrics, &exp, records, plain.complete);
    (plain, added)
}

#[test]
fn one_descriptor_reaches_the_csv_the_tables_the_json_and_the_figures() {
    let (plain, added) = results();

    // results.csv: the column, last of the execution metrics, each row's own value.
    let text = csv::to_string(&added);
    let mut rows = ::csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = rows.headers().unwrap().iter().map(String::from).collect();
    let at = header
        .iter()
        .position(|h| h == "mean_speed_mps")
        .expect("the column");
    assert_eq!(header[at - 1], "execution_wall_time_s");
    assert_eq!(header[at + 1], "execution_failure");
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for row in rows.records() {
        let row = row.unwrap();
        let (d, t): (f64, f64) = (
            row[col("distance_m")].parse().unwrap(),
            row[col("time_taken_s")].parse().unwrap(),
        );
        assert_eq!(row[at].parse::<f64>().unwrap(), d / t);
    }
    // Nothing else moved: without the column, the CSV is the plain one.
    let mut without = ::csv::Writer::from_writer(Vec::new());
    let mut all = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    for row in all.records() {
        let row = row.unwrap();
        let kept = row
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != at)
            .map(|(_, f)| f);
        without.write_record(kept).unwrap();
    }
    let without = String::from_utf8(without.into_inner().unwrap()).unwrap();
    assert_eq!(without, csv::to_string(&plain));

    // The tables: its own, titled with its unit and the runs it is over.
    let tables = table::to_string(&added);
    assert!(
        tables.contains("Mean speed (m/s, successful executions)"),
        "{tables}"
    );
    let title = tables.find("Mean speed").unwrap();
    let end = title + tables[title..].find("\n\n").unwrap() + 2;
    let rest = format!("{}{}", &tables[..title], &tables[end..]);
    // ... and its rows of the comparisons against the reference.
    let compared = rest
        .lines()
        .filter(|l| l.trim_start().starts_with("mean_speed_mps"));
    assert_eq!(compared.count(), 2, "{rest}");
    let rest: String = rest
        .lines()
        .filter(|l| !l.trim_start().starts_with("mean_speed_mps"))
        .map(|l| format!("{l}\n"))
        .collect();
    // (The comparisons' Metric column is as wide as its widest key, which may be ours.)
    let squeeze = |t: &str| t.split_whitespace().collect::<Vec<_>>().join(" ");
    assert_eq!(
        squeeze(&rest),
        squeeze(&table::to_string(&plain)),
        "only its table is new"
    );

    // results.json: the summary beside the others, its mean over the successful runs.
    let v: serde_json::Value = serde_json::from_str(&json::to_string(&added)).unwrap();
    for (i, p) in added.planners.iter().enumerate() {
        let speeds: Vec<f64> = p
            .runs
            .iter()
            .filter_map(|r| r.execution.as_ref().filter(|e| e.success))
            .map(|e| e.distance_m.unwrap() / e.time_taken_s.unwrap())
            .collect();
        let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
        let got = &v["planners"][i]["execution"]["mean_speed_mps"];
        assert_eq!(got["n"], speeds.len());
        assert!(
            (got["mean"].as_f64().unwrap() - mean).abs() < 1e-12,
            "{got}"
        );
    }

    // The figures: a bar chart of its own, the others as they were.
    let figures = |r: &Results| svgs(&PlotData::from_results(r).unwrap(), 1);
    let (plain_figs, added_figs) = (figures(&plain).unwrap(), figures(&added).unwrap());
    let bars = added_figs
        .iter()
        .find(|(stem, _)| stem == "bars-mean_speed_mps")
        .expect("a bar figure");
    assert!(
        bars.1
            .contains("Execution: mean speed, successful executions")
    );
    let others: Vec<_> = added_figs
        .iter()
        .filter(|(stem, _)| stem != "bars-mean_speed_mps")
        .map(|(stem, _)| stem)
        .collect();
    assert_eq!(
        others,
        plain_figs.iter().map(|(s, _)| s).collect::<Vec<_>>()
    );
}
