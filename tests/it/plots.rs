//! The figures: their SVG structure (elements and every text, coordinates left out) for a
//! fixed run of fig1, valid PNGs, and `amrlab plot` / `run --plots` end to end.

use crate::common;
use amrlab::plot::{PlotData, PlotOptions, svgs};
use amrlab_engine::experiment::runner::{self, Quiet, RunOptions};
use amrlab_engine::experiment::spec;
use common::amrlab;
use std::collections::BTreeMap;
use std::path::Path;

/// The tags of an SVG with their counts, then its texts in order: what a figure shows,
/// without the coordinates that move with every layout tweak.
fn structure(svg: &str) -> String {
    let mut tags: BTreeMap<String, usize> = BTreeMap::new();
    let mut texts = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        if name.is_empty() {
            continue;
        }
        *tags.entry(name.clone()).or_default() += 1;
        if name == "text"
            && let Some(close) = rest.find('>')
            && let Some(end) = rest.find("</text>")
        {
            texts.push(rest[close + 1..end].trim().to_string());
        }
    }
    let mut out = String::new();
    for (t, n) in tags {
        out.push_str(&format!("<{t}> x{n}\n"));
    }
    for t in texts {
        out.push_str(&format!("text: {t}\n"));
    }
    out
}

#[test]
fn svg_structure_of_the_deterministic_figures() {
    let mut exp = spec::load(Path::new("experiments/paper-static.toml")).expect("loads");
    exp.runs = 2;
    let opts = RunOptions {
        threads: 1,
        ..RunOptions::default()
    };
    let results = runner::run(&exp, &opts, &Quiet);
    let data = PlotData::from_results(&results).expect("the files read back");
    let figures = svgs(&data, PlotOptions { run: 2 }).expect("draws");
    let stems: Vec<&str> = figures.iter().map(|(s, _)| s.as_str()).collect();
    assert_eq!(
        stems,
        [
            "paths-run2",
            "curves",
            "bars-success_rate",
            "bars-path_length",
            "bars-planning_time_s",
            "bars-episodes",
            "bars-turns",
            "bars-execution_success_rate",
            "bars-time_taken_s",
            "bars-distance_m",
            "bars-mean_deviation_m"
        ]
    );
    // Timing figures differ between machines; the others are the same on every one.
    for (stem, svg) in figures.iter().filter(|(s, _)| !s.contains("time")) {
        assert!(svg.starts_with("<svg"), "{stem}");
        insta::assert_snapshot!(format!("svg_{stem}"), structure(svg));
    }
}

#[test]
fn plot_and_run_plots_write_the_same_figures() {
    let dir = tempfile::tempdir().unwrap();
    let (res, a, b) = (
        dir.path().join("res"),
        dir.path().join("a"),
        dir.path().join("b"),
    );
    let (code, _, stderr) = amrlab(&[
        "run",
        "experiments/paper-dynamic.toml",
        "--runs",
        "2",
        "--threads",
        "1",
        "--out",
        res.to_str().unwrap(),
        "--plots",
        a.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let (code, stdout, stderr) =
        amrlab(&["plot", res.to_str().unwrap(), "-o", b.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    for stem in [
        "paths-run1",
        "curves",
        "bars-path_length",
        "bars-decision_time_s",
    ] {
        for ext in ["svg", "png"] {
            let name = format!("{stem}.{ext}");
            assert!(stdout.contains(&name), "{name} listed: {stdout}");
            let (x, y) = (
                std::fs::read(a.join(&name)).unwrap(),
                std::fs::read(b.join(&name)).unwrap(),
            );
            if !stem.contains("time") {
                assert_eq!(x, y, "{name}: run --plots and plot agree");
            }
        }
    }
    // A real PNG of the figure's size.
    let png = std::fs::File::open(b.join("paths-run1.png")).unwrap();
    let reader = png::Decoder::new(std::io::BufReader::new(png))
        .read_info()
        .expect("a PNG");
    let info = reader.info();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert!(info.width > 2 * info.height, "two panels side by side");
}

#[test]
fn plot_refuses_what_is_not_results() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = amrlab(&["plot", dir.path().to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("amrlab run EXP.toml --out DIR"), "{stderr}");
    std::fs::write(dir.path().join("x.json"), "{\"a\": 1}").unwrap();
    let (code, _, stderr) = amrlab(&["plot", dir.path().to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("not an `amrlab scen --format json` report"),
        "{stderr}"
    );
}

#[test]
fn scen_reports_plot_cost_against_map_size() {
    let dir = tempfile::tempdir().unwrap();
    for scen in ["maps/fig1-20x20.map.scen", "maps/static-37x29.map.scen"] {
        let (code, json, stderr) = amrlab(&["scen", scen, "--limit", "5", "--format", "json"]);
        assert_eq!(code, 0, "{stderr}");
        let name = Path::new(scen).file_name().unwrap().to_string_lossy();
        std::fs::write(dir.path().join(format!("{name}.json")), json).unwrap();
    }
    let out = dir.path().join("p");
    let (code, stdout, stderr) = amrlab(&[
        "plot",
        dir.path().to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("scen-cost.svg") && stdout.contains("scen-cost.png"));
    let svg = std::fs::read_to_string(out.join("scen-cost.svg")).unwrap();
    assert!(svg.contains("fig1-20x20 (5/5 solved)"), "{svg}");
    assert!(svg.contains("static-37x29 (5/5 solved)"));
}
