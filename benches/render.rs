//! One frame of the console's run view for a 512 x 512 Moving AI map (random512-10-0,
//! A* path drawn, a few overlay robots) into a 200 x 60 `TestBackend`. The budget is a
//! 30 fps frame, 33 ms.

use amrlab::tui::app::App;
use amrlab::tui::input::Key;
use amrlab::tui::overlay::RobotView;
use amrlab::tui::scripted_options;
use amrlab_engine::experiment::spec;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use std::path::Path;

fn main() {
    divan::main();
}

fn app() -> App {
    let exp = spec::load(Path::new("tests/data/random512.toml")).expect("bench experiment");
    // Scripted options: the runner plans A* and finishes once let run (it opens paused).
    let mut app = App::run_view(exp, scripted_options());
    app.on_key(Key::Char(' '));
    app.on_ticks(1_000_000);
    app.pump();
    let v = app.run_mut().expect("run view");
    assert!(v.model.finished, "A* planned");
    let r = |x, y| RobotView {
        x,
        y,
        heading_rad: 0.7,
    };
    v.model.overlay.robots = vec![r(250.5, 250.5)];
    // The selected planner (0) drew this trail.
    v.model.planners[0].trail = (0..250).map(|i| (i as f64 + 0.5, i as f64 + 0.5)).collect();
    v.model.overlay.obstacles = vec![r(300.5, 200.5)];
    app
}

#[divan::bench]
fn run_view_512_at_200x60(bencher: divan::Bencher) {
    let app = app();
    let mut terminal = Terminal::new(TestBackend::new(200, 60)).expect("test backend");
    bencher.bench_local(|| {
        terminal.draw(|f| app.draw(f)).map(|_| ()).expect("draws");
    });
}
