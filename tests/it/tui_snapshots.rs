//! Every screen of the console, as text, through the same loop the terminal uses
//! (`run_loop` over a `TestBackend`, keys from a script). Fixed seeds, lock-step runner,
//! frozen clock: a changed screen fails the test (CI runs with INSTA_UPDATE=no).

use amrlab::tui::app::App;
use amrlab::tui::catalog::Catalog;
use amrlab::tui::script::{self, Script};
use amrlab::tui::view::metrics::pm;
use amrlab::tui::{play_app, scripted_options};
use amrlab_engine::experiment::metrics::descriptor;
use amrlab_engine::experiment::spec::{self, Experiment};
use std::path::Path;

fn experiment(file: &str, runs: u32) -> Experiment {
    let mut e = spec::load(Path::new(file)).expect("experiment loads");
    e.runs = runs;
    e
}

fn screen(app: &mut App, script_text: &str) -> String {
    let s: Script = script::parse(script_text).expect("script parses");
    play_app(app, &s).expect("script plays")
}

#[test]
fn browser() {
    let cat = Catalog::scan(Path::new("tests/data/browser"));
    let mut app = App::browser(cat, scripted_options());
    insta::assert_snapshot!("browser", screen(&mut app, "size 120x36\nj\n"));
}

#[test]
fn browser_bad_file() {
    let cat = Catalog::scan(Path::new("tests/data/browser"));
    let mut app = App::browser(cat, scripted_options());
    insta::assert_snapshot!("browser_bad_file", screen(&mut app, "size 120x36\n"));
}

#[test]
fn browser_opens_the_run_view() {
    let cat = Catalog::scan(Path::new("tests/data/browser"));
    let mut app = App::browser(cat, scripted_options());
    let text = screen(&mut app, "size 160x50\nj\nenter\nwait 10\n");
    assert!(text.contains("fig1 20x20"), "{text}");
    assert!(text.contains("run 1/20 QL run 1 ep 11"), "{text}");
}

#[test]
fn static_run_mid_run() {
    let mut app = App::run_view(
        experiment("experiments/paper-static.toml", 2),
        scripted_options(),
    );
    insta::assert_snapshot!("static_mid_run", screen(&mut app, "wait 1500\n"));
}

#[test]
fn finished_run_metrics() {
    let mut app = App::run_view(
        experiment("experiments/paper-static.toml", 2),
        scripted_options(),
    );
    let text = screen(&mut app, "wait 100000\n");
    assert!(text.contains("■ finished"), "{text}");
    insta::assert_snapshot!("finished_metrics", text);
}

#[test]
fn help_overlay() {
    let mut app = App::run_view(experiment("experiments/fig1.toml", 2), scripted_options());
    insta::assert_snapshot!("help", screen(&mut app, "wait 20\n?\n"));
}

#[test]
fn small_terminal() {
    let mut app = App::run_view(experiment("experiments/fig1.toml", 2), scripted_options());
    insta::assert_snapshot!("small_terminal", screen(&mut app, "size 60x20\n"));
}

/// DOQL's distortion on screen, from a real run of paper-dynamic: the grid trace's
/// strongest distortion (distorted cells, the patrols where they were), then the executed
/// run with the robots' final poses and the travelled trajectory.
#[test]
fn dynamic_run_with_distortion() {
    let mut app = App::run_view(
        experiment("experiments/paper-dynamic.toml", 1),
        scripted_options(),
    );
    let text = screen(&mut app, "size 160x50\nwait 100000\n");
    assert!(text.contains("■ finished"), "{text}");
    let view = app.run_mut().expect("run view");
    assert!(
        !view.model.overlay.distorted.is_empty(),
        "DOQL distorted no cell in run 1"
    );
    insta::assert_snapshot!("dynamic_doql_distortion", text);
}

/// Every number the metrics panel shows is whole: the path and time columns (the last
/// to go) carry each planner's full mean±std, and a column that does not fit is left out
/// whole and counted in the title.
fn assert_no_clipped_numbers(app: &App, text: &str) {
    let v = app.run().expect("run view");
    let results = v.model.results.as_ref().expect("finished runs");
    for p in &results.planners {
        let path = pm(&p.stat(&descriptor::PATH_LENGTH), 2);
        assert!(
            text.contains(&path),
            "{}'s path {path} whole:\n{text}",
            p.name
        );
        let time = pm(&p.stat(&descriptor::TIME_TAKEN), 2);
        assert!(
            text.contains(&time),
            "{}'s time {time} whole:\n{text}",
            p.name
        );
    }
}

#[test]
fn finished_run_at_80x24_and_120x35() {
    for (size, name) in [("80x24", "finished_80x24"), ("120x35", "finished_120x35")] {
        let mut app = App::run_view(
            experiment("experiments/paper-static.toml", 2),
            scripted_options(),
        );
        let text = screen(&mut app, &format!("size {size}\nwait 100000\n"));
        assert!(text.contains("■ finished"), "{text}");
        assert_no_clipped_numbers(&app, &text);
        insta::assert_snapshot!(name, text);
    }
}

#[test]
fn paper_view_beside_ours() {
    let mut app = App::run_view(
        experiment("experiments/paper-dynamic.toml", 2),
        scripted_options(),
    );
    let text = screen(&mut app, "size 120x35\nwait 100000\np\n");
    assert!(text.contains("paper vs amrlab"), "{text}");
    assert!(text.contains("path cells T16"), "{text}");
    assert!(
        text.contains("39.75") && text.contains("-1.0"),
        "the paper's Table 16: {text}"
    );
    insta::assert_snapshot!("paper_view_120x35", text);
}
