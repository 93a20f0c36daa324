//! The console's screens as text, through the same loop the terminal uses (`run_loop`
//! over a `TestBackend`, keys from a script). The panels are drawn over fixture models
//! (`tui_fixtures`: no planner runs, so a planner change breaks no screen here); two
//! screens are end to end (the paused start and the skip to execution of paper-dynamic,
//! with the real runner). CI runs with INSTA_UPDATE=no: a changed screen fails.

use super::tui_fixtures::{self, experiment};
use amrlab::tui::app::App;
use amrlab::tui::catalog::Catalog;
use amrlab::tui::script::{self, Script};
use amrlab::tui::view::numbers::{mean, pm};
use amrlab::tui::{play_app, scripted_options};
use amrlab_engine::experiment::metrics::descriptor;
use std::path::Path;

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

/// Files by their names, subfolders to go into, paths without `..`.
#[test]
fn browser_lists_files_and_subfolders_with_clean_paths() {
    let cat = Catalog::scan(Path::new("experiments"));
    let mut app = App::browser(cat, scripted_options());
    let text = screen(&mut app, "size 120x36\nj\n");
    let n = std::fs::read_dir("experiments/generalisation")
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "toml")
        })
        .count();
    assert!(
        text.contains(&format!("▸ generalisation/  {n} experiments")),
        "{text}"
    );
    assert!(text.contains("fig1.toml"), "{text}");
    assert!(text.contains("map      maps/fig1-20x20.map"), "{text}");
    assert!(!text.contains(".."), "{text}");
    insta::assert_snapshot!("browser_experiments", text);
    let text = screen(&mut app, "k\nenter\n");
    assert!(
        text.contains("experiments in experiments/generalisation"),
        "{text}"
    );
    assert!(text.contains("dyn-along.toml"), "{text}");
    assert!(text.contains("map      maps/generalisation/"), "{text}");
    let text = screen(&mut app, "esc\n");
    assert!(text.contains("▸ generalisation/"), "back up: {text}");
    assert!(!app.quit);
}

#[test]
fn browser_opens_the_run_view_paused() {
    let cat = Catalog::scan(Path::new("tests/data/browser"));
    let mut app = App::browser(cat, scripted_options());
    let text = screen(&mut app, "size 160x50\nj\nenter\nwait 10\n");
    assert!(text.contains("fig1 20x20"), "{text}");
    assert!(text.contains("‖ paused  run 1/20 QL run 1 ep 1 "), "{text}");
    let text = screen(&mut app, "space\nwait 10\n");
    assert!(text.contains("run 1/20 QL run 1 ep 11"), "{text}");
}

/// Opening an experiment starts it paused, at its first episode; the patrols are drawn
/// while the planners learn.
#[test]
fn paused_start() {
    let mut app = App::run_view(
        experiment("experiments/paper-dynamic.toml", 2),
        scripted_options(),
    );
    let text = screen(&mut app, "size 160x50\nwait 500\n");
    assert!(text.contains("‖ paused  run 1/4 QL run 1 ep 1 "), "{text}");
    assert!(text.contains("░░"), "the patrol lines: {text}");
    assert_eq!(app.run().expect("run").model.episodes_seen, 1);
    insta::assert_snapshot!("paused_start", text);
}

/// `e` learns at full speed and stops at the first control tick of the plan.
#[test]
fn skip_to_execution() {
    let mut app = App::run_view(
        experiment("experiments/paper-dynamic.toml", 2),
        scripted_options(),
    );
    let text = screen(&mut app, "size 160x50\ne\n");
    let v = app.run().expect("run");
    assert_eq!(v.model.tick, Some(0), "stopped in the first control tick");
    assert!(v.model.planners[0].plan.is_some(), "QL's plan is drawn");
    assert!(text.contains("QL run 1 tick 0"), "{text}");
    insta::assert_snapshot!("skip_to_execution", text);
    let text = screen(&mut app, "e\n");
    assert!(text.contains("QL run 2 tick 0"), "the next plan's: {text}");
}

/// Every number the metrics panel keeps is whole: the planner names, success, time and
/// distance of each planner (means only when ± does not fit), and a column that does
/// not fit is left out whole and counted in the title.
fn assert_whole(app: &App, text: &str) {
    let v = app.run().expect("run view");
    let results = v.model.results.as_ref().expect("finished runs");
    let means_only = text.contains("means only");
    for p in &results.planners {
        assert!(
            text.contains(&format!("• {}", p.name)) || text.contains(&format!(" {} ", p.name)),
            "{}'s name whole:\n{text}",
            p.name
        );
        let s = |st, d| if means_only { mean(&st, d) } else { pm(&st, d) };
        let path = s(p.stat(&descriptor::PATH_LENGTH), 2);
        assert!(
            text.contains(&path),
            "{}'s path {path} whole:\n{text}",
            p.name
        );
        for (what, value) in [
            ("time", s(p.stat(&descriptor::TIME_TAKEN), 2)),
            ("distance", s(p.stat(&descriptor::DISTANCE), 3)),
            (
                "success",
                format!("{:.2}", p.mean(&descriptor::EXECUTION_SUCCESS)),
            ),
        ] {
            assert!(
                text.contains(&value),
                "{}'s {what} {value} whole:\n{text}",
                p.name
            );
        }
    }
}

#[test]
fn metrics_80x24() {
    let mut app = App::run_of(tui_fixtures::paper_static(), scripted_options());
    let text = screen(&mut app, "size 80x24\n");
    assert!(text.contains("DMMTQL"), "{text}");
    assert_whole(&app, &text);
    insta::assert_snapshot!("metrics_80x24", text);
}

#[test]
fn finished_120x35() {
    let mut app = App::run_of(tui_fixtures::paper_static(), scripted_options());
    let text = screen(&mut app, "size 120x35\ntab\n");
    assert_whole(&app, &text);
    insta::assert_snapshot!("finished_120x35", text);
}

/// DOQL's distortion, the patrols where they are, the trail beside the plan.
#[test]
fn dynamic_overlay() {
    let mut app = App::run_of(tui_fixtures::paper_dynamic(), scripted_options());
    let text = screen(&mut app, "size 160x50\n");
    assert!(text.contains("▒"), "distorted cells: {text}");
    assert!(text.contains("●"), "patrols: {text}");
    insta::assert_snapshot!("dynamic_overlay", text);
}

/// The paper view beside ours: over the whole screen at 80 columns, names whole.
#[test]
fn paper_view() {
    for (size, name) in [
        ("80x24", "paper_view_80x24"),
        ("120x35", "paper_view_120x35"),
    ] {
        let mut app = App::run_of(tui_fixtures::paper_dynamic(), scripted_options());
        let text = screen(&mut app, &format!("size {size}\np\n"));
        assert!(text.contains("paper vs amrlab"), "{text}");
        for title in ["planning time T14", "path cells T16", "exec success T17"] {
            assert!(text.contains(title), "{title} whole: {text}");
        }
        assert!(
            text.contains("39.75") && text.contains("-1.0"),
            "the paper's Table 16: {text}"
        );
        insta::assert_snapshot!(name, text);
    }
}

#[test]
fn help_overlay() {
    let mut app = App::run_of(tui_fixtures::paper_static(), scripted_options());
    let text = screen(&mut app, "size 80x24\n?\n");
    for key in ["space", "e ", "pgup", "z ", " p ", "esc"] {
        assert!(text.contains(key), "{key} in the help: {text}");
    }
    insta::assert_snapshot!("help", text);
}

#[test]
fn small_terminal() {
    let mut app = App::run_of(tui_fixtures::paper_static(), scripted_options());
    insta::assert_snapshot!("small_terminal", screen(&mut app, "size 60x20\n"));
}

/// A replay at tick K: the robots where the recording has them, the trail so far.
#[test]
fn replay_at_tick() {
    let mut app = App::replay(tui_fixtures::replay_view(), scripted_options());
    let text = screen(&mut app, "size 120x35\n]\n]\nn\nn\n");
    assert!(text.contains("tick 42/"), "{text}");
    assert!(text.contains("QL run 1 · seed 1 · t 2.10 s"), "{text}");
    insta::assert_snapshot!("replay_at_tick", text);
}

/// Two planners' runs of the same world side by side, at the same tick.
#[test]
fn replay_compare() {
    let mut app = App::replay(tui_fixtures::replay_view(), scripted_options());
    let text = screen(&mut app, "size 120x35\nc\n]\n]\n]\n");
    assert!(text.contains("QL run 1 · seed 1 · t 3.00 s"), "{text}");
    assert!(text.contains("DOQL run 1 · seed 1 · t 3.00 s"), "{text}");
    insta::assert_snapshot!("replay_compare", text);
}
