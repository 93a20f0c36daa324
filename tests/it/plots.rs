//! The figures: their SVG structure (elements and every text, coordinates left out) for a
//! fixed run of paper-static, PNG and PDF at 300 DPI, the animated GIF, planner colours
//! across experiments, `--seeds` and sweep folders, and `amrlab plot` / `run --plots` end
//! to end.

use crate::common;
use amrlab::plot::{PlotData, palette, svgs};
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

/// The figures' data of paper-static run `runs` times in this process, as read back from
/// the files `--out` writes.
fn paper_static(runs: u32) -> PlotData {
    let mut exp = spec::load(Path::new("experiments/paper-static.toml")).expect("loads");
    exp.runs = runs;
    let opts = RunOptions {
        threads: 1,
        ..RunOptions::default()
    };
    let results = runner::run(&exp, &opts, &Quiet);
    PlotData::from_results(&results).expect("the files read back")
}

#[test]
fn svg_structure_of_the_deterministic_figures() {
    let data = paper_static(2);
    let figures = svgs(&data, 2).expect("draws");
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
    // A real PNG: two panels side by side over the key, at 100 DPI.
    let png = std::fs::File::open(b.join("paths-run1.png")).unwrap();
    let reader = png::Decoder::new(std::io::BufReader::new(png))
        .read_info()
        .expect("a PNG");
    let info = reader.info();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert!(info.width > 3 * info.height / 2, "two panels side by side");
    assert!(
        stdout.contains("paths-run1.pdf"),
        "PDF by default: {stdout}"
    );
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

/// `amrlab plot DIR -o OUT ARGS...`, which must succeed: its stdout and stderr.
fn plot_ok(dir: &Path, out: &Path, args: &[&str]) -> (String, String) {
    let mut all = vec!["plot", dir.to_str().unwrap(), "-o", out.to_str().unwrap()];
    all.extend(args);
    let (code, stdout, stderr) = amrlab(&all);
    assert_eq!(code, 0, "{stderr}");
    (stdout, stderr)
}

/// `amrlab plot DIR -o OUT --format svg`.
fn plot_svgs(dir: &Path, out: &Path) -> (String, String) {
    plot_ok(dir, out, &["--format", "svg"])
}

/// Run `exp` with `runs` runs into `dir` (and its trace into `dir/trace.csv`).
fn run_into(exp: &str, runs: &str, dir: &Path, extra: &[&str]) {
    let trace = dir.join("trace.csv");
    let mut args = vec![
        "run",
        exp,
        "--runs",
        runs,
        "--threads",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ];
    if extra.is_empty() {
        args.extend(["--trace", trace.to_str().unwrap()]);
    }
    args.extend(extra);
    let (code, _, stderr) = amrlab(&args);
    assert_eq!(code, 0, "{stderr}");
}

/// The pages of a PDF file as its page tree counts them, after checking that it is one:
/// the header, a cross-reference table whose offsets point at their objects, a trailer.
fn pdf_pages(pdf: &[u8]) -> (usize, String) {
    assert!(pdf.starts_with(b"%PDF-1."), "a PDF header");
    let text = String::from_utf8_lossy(pdf).to_string();
    let tail = String::from_utf8_lossy(&pdf[pdf.len().saturating_sub(64)..]).to_string();
    let start: usize = tail
        .split("startxref")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .expect("startxref");
    assert!(
        pdf[start..].starts_with(b"xref"),
        "startxref points at the xref"
    );
    let table = String::from_utf8_lossy(&pdf[start..]).to_string();
    let mut lines = table.lines().skip(1);
    let count: usize = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|n| n.parse().ok())
        .expect("xref count");
    lines.next(); // object 0, free
    for k in 1..count {
        let off: usize = lines.next().unwrap()[..10].parse().unwrap();
        assert!(
            pdf[off..].starts_with(format!("{k} 0 obj").as_bytes()),
            "xref entry {k} points at its object"
        );
    }
    assert!(table.contains("trailer") && table.contains("/Root"));
    let pages = text.split("/Type /Page ").count() - 1;
    let declared = text
        .split("/Count ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.trim_end_matches(">>").parse().ok())
        .unwrap_or(0);
    assert_eq!(pages, declared, "the page tree counts its pages");
    let media = text
        .split("/MediaBox [")
        .nth(1)
        .and_then(|t| t.split(']').next())
        .unwrap_or_default()
        .to_string();
    (pages, media)
}

#[test]
fn png_and_pdf_at_300_dpi() {
    let dir = tempfile::tempdir().unwrap();
    let (res, out) = (dir.path().join("res"), dir.path().join("p"));
    run_into("experiments/paper-dynamic.toml", "2", &res, &[]);
    let (stdout, _) = plot_ok(
        &res,
        &out,
        &["--dpi", "300", "--size", "6.4x4.8", "--format", "png,pdf"],
    );
    assert!(
        !stdout.contains(".svg"),
        "only the formats asked for: {stdout}"
    );
    for stem in ["paths-run1", "curves", "bars-success_rate"] {
        let png = std::fs::File::open(out.join(format!("{stem}.png"))).unwrap();
        let reader = png::Decoder::new(std::io::BufReader::new(png))
            .read_info()
            .expect("a PNG");
        let info = reader.info();
        assert_eq!(
            (info.width, info.height),
            (1920, 1440),
            "{stem}: 6.4 x 4.8 in at 300 DPI"
        );
        let dims = info.pixel_dims.expect("the DPI is recorded");
        assert_eq!(dims.xppu, 11811, "300 DPI in pixels per metre");
        let pdf = std::fs::read(out.join(format!("{stem}.pdf"))).unwrap();
        let (pages, media) = pdf_pages(&pdf);
        assert_eq!(pages, 1, "{stem}");
        assert_eq!(media, "0 0 460.8 345.6", "{stem}: 6.4 x 4.8 in in points");
    }
    // Out of range: exit 2 with the bounds.
    let (code, _, stderr) = amrlab(&["plot", res.to_str().unwrap(), "--dpi", "5000"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("50..=1200"), "{stderr}");
    let (code, _, stderr) = amrlab(&["plot", res.to_str().unwrap(), "--size", "6.4"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("WIDTHxHEIGHT"), "{stderr}");
}

#[test]
fn the_animation_has_a_frame_per_n_ticks() {
    let dir = tempfile::tempdir().unwrap();
    let (res, out) = (dir.path().join("res"), dir.path().join("p"));
    run_into("experiments/paper-dynamic.toml", "1", &res, &[]);
    let trace = std::fs::read_to_string(res.join("trace.csv")).unwrap();
    let ticks = trace.lines().filter(|l| l.starts_with("DOQL,1,")).count();
    assert!(ticks > 20, "{ticks} ticks");
    let every = 7;
    let (stdout, _) = plot_ok(
        &res,
        &out,
        &["--animate", "1", "--planner", "DOQL", "--every", "7"],
    );
    let gif = out.join("animate-DOQL-run1.gif");
    assert!(stdout.contains("animate-DOQL-run1.gif"), "{stdout}");
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut decoder = opts
        .read_info(std::fs::File::open(&gif).unwrap())
        .expect("a GIF");
    let mut frames = 0;
    let mut first: Option<Vec<u8>> = None;
    let mut changed = false;
    while let Some(f) = decoder.read_next_frame().expect("a frame") {
        frames += 1;
        assert!(f.delay >= 2, "a frame lasts at least 20 ms");
        match &first {
            None => first = Some(f.buffer.to_vec()),
            Some(b) => changed |= b.as_slice() != &*f.buffer,
        }
    }
    assert_eq!(
        frames,
        ticks.div_ceil(every),
        "{ticks} ticks, one frame per {every}"
    );
    assert!(changed, "the robot moves between frames");
    // Without ticks: said plainly, exit 2.
    std::fs::remove_file(res.join("trace.csv")).unwrap();
    let (code, _, stderr) = amrlab(&["plot", res.to_str().unwrap(), "--animate", "1"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--trace") && stderr.contains("--ticks"),
        "{stderr}"
    );
}

/// The fill colours of a bar figure's bars, in the order drawn.
fn bar_fills(svg: &str) -> Vec<String> {
    svg.lines()
        .filter(|l| l.starts_with("<rect") && !l.contains("fill=\"#ffffff\""))
        .filter_map(|l| {
            l.split("fill=\"")
                .nth(1)?
                .split('"')
                .next()
                .map(String::from)
        })
        .filter(|c| {
            palette::COLOURS
                .iter()
                .any(|p| format!("#{:02x}{:02x}{:02x}", p.0, p.1, p.2) == *c)
        })
        .collect()
}

#[test]
fn a_planner_has_one_colour_in_every_experiment_and_row_order() {
    let run = |file: &str, reverse: bool| {
        let mut exp = spec::load(Path::new(file)).expect("loads");
        exp.runs = 1;
        exp.execution = None;
        if reverse {
            exp.planners.reverse();
        }
        let results = runner::run(
            &exp,
            &RunOptions {
                threads: 1,
                ..RunOptions::default()
            },
            &Quiet,
        );
        let data = PlotData::from_results(&results).unwrap();
        let svg = svgs(&data, 1)
            .unwrap()
            .into_iter()
            .find(|(s, _)| s == "bars-path_length")
            .unwrap()
            .1;
        let names: Vec<String> = data
            .results
            .planners
            .iter()
            .map(|p| p.name.clone())
            .collect();
        names
            .into_iter()
            .zip(bar_fills(&svg))
            .collect::<BTreeMap<String, String>>()
    };
    let (s, d, r) = (
        run("experiments/paper-static.toml", false),
        run("experiments/paper-dynamic.toml", false),
        run("experiments/paper-static.toml", true),
    );
    assert_eq!(s.len(), 3, "{s:?}");
    assert_eq!(s["QL"], d["QL"], "QL in a static and a dynamic experiment");
    assert_eq!(s, r, "planner rows reversed: every name keeps its colour");
    assert_ne!(s["DMMTQL"], d["DOQL"]);
    let all: std::collections::BTreeSet<&String> = s.values().chain(d.values()).collect();
    assert_eq!(all.len(), 4, "four planners, four colours: {s:?} {d:?}");
}

#[test]
fn plot_draws_a_seeds_folder_pooled_and_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    let (res, out) = (dir.path().join("s"), dir.path().join("p"));
    run_into(
        "experiments/paper-static.toml",
        "2",
        &res,
        &["--seeds", "1..2"],
    );
    let (stdout, stderr) = plot_svgs(&res, &out);
    for f in [
        "pooled/paths-seed1-run1.svg",
        "pooled/bars-path_length.svg",
        "seed-1/curves.svg",
        "seed-2/bars-success_rate.svg",
        "seeds-path_length.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}: {stdout}");
    }
    assert!(stderr.contains("pooled over seeds 1, 2"), "{stderr}");
    let svg = std::fs::read_to_string(out.join("seeds-path_length.svg")).unwrap();
    assert!(svg.contains("against seed"), "{svg}");
    // A folder of nothing it knows names what it holds.
    std::fs::create_dir_all(dir.path().join("empty/a")).unwrap();
    let (code, _, stderr) = amrlab(&["plot", dir.path().join("empty").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("pooled/ and seed-N/") && stderr.contains("(a)"),
        "{stderr}"
    );
}

#[test]
fn plot_draws_a_sweep_against_the_swept_value() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = dir.path().join("sweep");
    let text = std::fs::read_to_string("experiments/paper-static.toml").unwrap();
    for alpha in ["0.5", "0.1"] {
        let edited = text.replacen(
            "kind = \"ql\"",
            &format!("kind = \"ql\"\nalpha = {alpha}"),
            1,
        );
        assert_ne!(edited, text);
        let file = dir.path().join(format!("a{alpha}.toml"));
        // Maps are found beside the experiment file.
        std::fs::write(
            &file,
            edited.replace("../maps/", &format!("{}/maps/", env!("CARGO_MANIFEST_DIR"))),
        )
        .unwrap();
        run_into(
            file.to_str().unwrap(),
            "2",
            &sweep.join(format!("v{alpha}")),
            &[],
        );
    }
    let out = dir.path().join("p");
    let (stdout, _) = plot_svgs(&sweep, &out);
    assert!(out.join("v0.1/paths-run1.svg").is_file(), "{stdout}");
    let svg = std::fs::read_to_string(out.join("sweep-path_length.svg")).unwrap();
    assert!(svg.contains("against planner.QL.alpha"), "{svg}");
    let (a, b) = (svg.find(">0.1<").unwrap(), svg.find(">0.5<").unwrap());
    assert!(a < b, "the swept values in numeric order");
}

#[test]
fn plot_reads_the_index_of_a_set_sweep_over_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let (res, out) = (dir.path().join("s"), dir.path().join("p"));
    run_into(
        "experiments/paper-static.toml",
        "2",
        &res,
        &["--set", "planner.QL.alpha=0.5,0.1", "--seeds", "1..2"],
    );
    assert!(res.join("index.json").is_file());
    let (stdout, _) = plot_svgs(&res, &out);
    for f in [
        "variant-1/pooled/bars-path_length.svg",
        "variant-2/seed-2/paths-run1.svg",
        "variant-1/seeds-turns.svg",
        "sweep-path_length.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}: {stdout}");
    }
    let svg = std::fs::read_to_string(out.join("sweep-episodes.svg")).unwrap();
    assert!(svg.contains("against planner.QL.alpha"), "{svg}");
    let (a, b) = (svg.find(">0.1<").unwrap(), svg.find(">0.5<").unwrap());
    assert!(
        a < b,
        "the swept values in numeric order, not the variants'"
    );
    // One execution is one seed's: the message names the folders to give.
    let (code, _, stderr) = amrlab(&["plot", res.to_str().unwrap(), "--animate", "1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("variant-1/seed-1"), "{stderr}");
}

/// The bar figures mark each planner's test against the reference with the values
/// results.json carries; results without comparisons (older folders) mark none.
#[test]
fn bar_figures_mark_the_tests_of_results_json() {
    let data = paper_static(3);
    let c = data
        .results
        .comparisons
        .get("planning")
        .and_then(|m| m.get("path_length"))
        .and_then(|l| l.iter().find(|c| c.planner == "QL"))
        .expect("QL against DMMTQL on path length")
        .clone();
    let (p, d) = (c.welch_p.expect("a p"), c.cohens_d.expect("a d"));
    let want = if p < 1e-3 {
        format!("p &lt; 0.001, d = {d:.2}")
    } else {
        format!("p = {p:.3}, d = {d:.2}")
    };
    let bars = |data: &PlotData| {
        svgs(data, 1)
            .expect("draws")
            .into_iter()
            .find(|(s, _)| s == "bars-path_length")
            .expect("the path length bars")
            .1
    };
    let svg = bars(&data);
    assert!(svg.contains(&want), "{want} in the figure");
    assert!(svg.contains(">reference<"), "the reference is named");

    let mut old = data.clone();
    old.results.comparisons.clear();
    let svg = bars(&old);
    assert!(!svg.contains("Welch") && !svg.contains(">reference<"));
}
