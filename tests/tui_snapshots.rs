//! Every screen of the console, as text, through the same loop the terminal uses
//! (`run_loop` over a `TestBackend`, keys from a script). Fixed seeds, lock-step runner,
//! frozen clock: a changed screen fails the test (CI runs with INSTA_UPDATE=no).

use amrlab::experiment::spec::{self, Experiment};
use amrlab::grid::Cell;
use amrlab::tui::app::App;
use amrlab::tui::catalog::Catalog;
use amrlab::tui::overlay::{GridOverlay, ObstacleView, RobotView};
use amrlab::tui::script::{self, Script};
use amrlab::tui::{play_app, scripted_options};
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
    assert!(text.contains("fig1: 20x20 map"), "{text}");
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

/// DOQL's distortion on screen: hand-made overlay data through the real grid layers
/// (the AMR on A*'s path, heading up; obstacle 1 patrolling row 8 across it with the
/// cells around it distorted; obstacle 2 patrolling column 18). The lead replaces this
/// with a real DOQL run once `dyn` is merged.
fn doql_overlay(exp: &Experiment) -> GridOverlay {
    let at = |x: f64, y: f64, h: f64| RobotView {
        x,
        y,
        heading_rad: h,
    };
    use std::f64::consts::{FRAC_PI_2, PI};
    GridOverlay {
        robots: vec![at(9.5, 11.5, -FRAC_PI_2)],
        trajectory: vec![
            (1.5, 18.5),
            (5.5, 14.5),
            (8.5, 14.5),
            (9.5, 13.5),
            (9.5, 11.5),
        ],
        obstacles: vec![
            ObstacleView {
                at: at(10.5, 8.5, PI),
                patrol: vec![(16.5, 8.5), (6.5, 8.5)],
            },
            ObstacleView {
                at: at(18.5, 6.0, FRAC_PI_2),
                patrol: vec![(18.5, 3.5), (18.5, 10.5)],
            },
        ],
        distorted: (9..=11)
            .flat_map(|x| (7..=9).map(move |y| Cell::new(x, y)))
            .filter(|&c| exp.world.grid.is_free(c))
            .collect(),
        virtual_target: Some(Cell::new(12, 6)),
        mode: Some("distorted (obstacle 1 in range)".into()),
    }
}

#[test]
fn dynamic_run_with_distortion() {
    let mut app = App::run_view(experiment("experiments/fig1.toml", 2), scripted_options());
    // Let A* and QL plan first, so the paths are on screen too.
    screen(&mut app, "wait 100000\n");
    let view = app.run_mut().expect("run view");
    view.model.overlay = doql_overlay(&view.exp);
    insta::assert_snapshot!("dynamic_doql_overlay", screen(&mut app, "tab\n"));
}
