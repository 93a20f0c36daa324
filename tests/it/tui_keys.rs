//! Keys against the real loop and the gated runner: pause, step, skip, speed, planner,
//! restart, backend, save, zoom, help, quit; and the `tui --script --screen-dump` command.

use amrlab::tui::app::App;
use amrlab::tui::{play_app, script, scripted_options};
use amrlab_engine::exec::RobotSpec;
use amrlab_engine::experiment::spec;
use std::path::Path;

fn fig1_app(opts: amrlab::tui::app::Options) -> App {
    let mut e = spec::load(Path::new("experiments/fig1.toml")).expect("fig1");
    e.runs = 2;
    App::run_view(e, opts)
}

fn play(app: &mut App, text: &str) -> String {
    play_app(app, &script::parse(text).expect("script")).expect("plays")
}

fn episodes(app: &App) -> u64 {
    app.run().expect("run view").model.episodes_seen
}

#[test]
fn pause_step_and_waits_are_exact() {
    let mut app = fig1_app(scripted_options());
    play(&mut app, "wait 10\n");
    assert_eq!(episodes(&app), 1, "opened paused: waits pass no steps");
    play(&mut app, "space\nwait 10\n");
    assert_eq!(episodes(&app), 11, "the runner stops inside episode 1 + 10");
    play(&mut app, "space\nwait 50\n");
    assert_eq!(episodes(&app), 11, "paused: waits pass no steps");
    play(&mut app, "n\nn\n");
    assert_eq!(episodes(&app), 13, "n releases one episode each");
    let text = play(&mut app, "space\nwait 5\n");
    assert_eq!(episodes(&app), 18);
    assert!(text.contains("▶ running"), "{text}");
}

/// `e` on an experiment without `[execution]` stops at the next run's first episode: one
/// key instead of hundreds of `n`.
#[test]
fn skip_without_execution_stops_after_the_plan() {
    let mut app = fig1_app(scripted_options());
    let text = play(&mut app, "e\n");
    let v = app.run().expect("run view");
    assert!(
        v.model.planners[0].plan.is_some(),
        "QL run 1's plan arrived"
    );
    assert!(text.contains("run 2/4 QL run 2 ep 1 "), "{text}");
    assert!(v.paused);
    let episodes = v.model.records[0].planning.episodes;
    assert_eq!(v.model.episodes_seen, u64::from(episodes) + 1);
}

/// The zoom level from the map's title.
fn zoom(text: &str) -> u32 {
    if text.contains("1 cell = 2 columns") {
        return 0;
    }
    let at = text.find(" cells per ▀").expect("a zoom label");
    let head = &text[..at];
    let k = head.rsplit('x').next().expect("kxk");
    k.trim().parse().expect("a level")
}

#[test]
fn speed_planner_zoom_help_and_quit() {
    let mut app = fig1_app(scripted_options());
    let text = play(&mut app, "+\n+\n-\n-\n-\ntab\nz\nx\nx\n");
    let v = app.run().expect("run view");
    assert_eq!(v.speed, 5);
    assert!(text.contains("speed 50 steps/s"), "{text}");
    assert_eq!(v.selected, 1);
    assert_eq!(zoom(&text), 0, "fig1 fits at level 0");
    assert!(text.contains("zoom: already the whole map"), "{text}");
    let text = play(&mut app, "0\nright\ndown\n");
    assert_eq!(zoom(&text), 0);
    let text = play(&mut app, "?\n");
    assert!(app.help && text.contains("keys (any key closes)"));
    play(&mut app, "n\n");
    assert!(!app.help, "any key closes the help");
    play(&mut app, "q\n");
    assert!(app.quit);
}

#[test]
fn backend_without_a_port_stays_on_sim() {
    let mut app = fig1_app(scripted_options());
    let text = play(&mut app, "b\n");
    assert!(
        text.contains("no micro:bit found (USB 0D28:0204) and no --port given; staying on sim"),
        "{text}"
    );
    assert_eq!(app.run().expect("run").exp.robot, RobotSpec::default());
    let mut opts = scripted_options();
    opts.find_ports = || vec!["/dev/ttyACM7".into()];
    let mut app = fig1_app(opts);
    let text = play(&mut app, "b\n");
    assert!(text.contains("micro:bit on /dev/ttyACM7"), "{text}");
    let v = app.run().expect("run");
    assert_eq!(
        v.exp.robot,
        RobotSpec::default().microbit_at(Some("/dev/ttyACM7".into()))
    );
    play(&mut app, "b\n");
    let v = app.run().expect("run");
    assert_eq!(v.exp.robot, RobotSpec::default());
}

#[test]
fn restart_and_save() {
    let root = std::env::temp_dir().join(format!("amrlab-tui-save-{}", std::process::id()));
    let mut opts = scripted_options();
    opts.save_root = root.clone();
    let mut app = fig1_app(opts);
    let text = play(&mut app, "s\n");
    assert!(text.contains("nothing to save yet"), "{text}");
    play(&mut app, "space\nwait 100000\ns\n");
    let dir = root.join("fig1-1");
    let csv = std::fs::read_to_string(dir.join("results.csv")).expect("csv written");
    assert!(csv.lines().count() > 1);
    let json = std::fs::read_to_string(dir.join("results.json")).expect("json written");
    assert!(json.contains("\"experiment\": \"fig1\"") || json.contains("\"experiment\":\"fig1\""));
    play(&mut app, "r\n");
    let v = app.run().expect("run");
    assert!(!v.model.finished);
    assert_eq!(v.model.episodes_seen, 1, "restarted at episode 1 of run 1");
    let _ = std::fs::remove_dir_all(root);
}

#[test]
fn screen_dump_command() {
    let dir = std::env::temp_dir().join(format!("amrlab-tui-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let script = dir.join("keys.txt");
    let out = dir.join("screen.txt");
    std::fs::write(
        &script,
        "size 120x40\nruns 2\nspace\nwait 30\nspace\nn\ntab\n",
    )
    .expect("write");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .args(["tui", "experiments/fig1.toml", "--script"])
        .arg(&script)
        .arg("--screen-dump")
        .arg(&out)
        .status()
        .expect("runs");
    assert!(status.success());
    let screen = std::fs::read_to_string(&out).expect("dump written");
    assert_eq!(screen.lines().count(), 40);
    assert!(screen.contains("‖ paused"), "{screen}");
    assert!(screen.contains("run 1/4 QL run 1 ep 32"), "{screen}");
    std::fs::write(&script, "size 120x40\nfrobnicate\n").expect("write");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .args(["tui", "experiments/fig1.toml", "--script"])
        .arg(&script)
        .output()
        .expect("runs");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("line 2: unknown key `frobnicate`"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn real_time_speed_releases_at_the_chosen_rate() {
    let opts = amrlab::tui::app::Options {
        find_ports: Vec::new,
        ..Default::default()
    };
    let mut app = fig1_app(opts);
    app.on_key(amrlab::tui::input::Key::Char(' '));
    // 30 frames of 33 ms at 100 ep/s: about 100 episodes, never more than the credit.
    for _ in 0..30 {
        app.on_frame(std::time::Duration::from_millis(33));
        std::thread::sleep(std::time::Duration::from_millis(5));
        app.pump();
    }
    std::thread::sleep(std::time::Duration::from_millis(50));
    app.pump();
    let n = episodes(&app);
    assert!((90..=101).contains(&n), "{n} episodes");
}

fn log_lines(app: &App) -> Vec<String> {
    let v = app.run().expect("run view");
    v.model.log.lines.iter().map(|(_, l)| l.clone()).collect()
}

#[test]
fn one_speed_line_per_change_and_zoom_bounds() {
    let mut app = fig1_app(scripted_options());
    play(&mut app, &"+\n".repeat(30));
    let speeds = log_lines(&app)
        .iter()
        .filter(|l| l.starts_with("speed"))
        .count();
    assert_eq!(
        speeds, 6,
        "from 100 steps/s to full speed is 6 changes, not 30 lines"
    );
    // A map larger than the panel: zoom in to 1 cell = 2 columns, out to the whole map.
    let mut e = spec::load(Path::new("tests/data/random512.toml")).expect("loads");
    e.runs = 1;
    let mut app = App::run_view(e, scripted_options());
    let text = play(&mut app, "size 160x50\n");
    let fit = zoom(&text);
    assert!(fit > 2, "{fit}");
    assert!(
        text.contains("x 0-511 y 0-511"),
        "the whole map's coordinates: {text}"
    );
    let text = play(&mut app, &"z\n".repeat(fit as usize + 3));
    assert_eq!(zoom(&text), 0);
    assert!(text.contains("zoom: already the closest"), "{text}");
    // Any other map key clears the note (here: left, at the left edge already).
    let text = play(&mut app, "left\n");
    assert!(
        text.contains("x 0-38 y 0-"),
        "the top-left corner's coordinates: {text}"
    );
    play(&mut app, "right\nright\n");
    let text = play(&mut app, "x\n");
    assert!(!text.contains("x 0-"), "scrolled right: {text}");
    let text = play(&mut app, &"x\n".repeat(fit as usize + 3));
    assert_eq!(zoom(&text), fit, "never past the whole map");
}

#[test]
fn the_clock_stops_while_paused() {
    let opts = amrlab::tui::app::Options {
        find_ports: Vec::new,
        ..Default::default()
    };
    // Opened paused: the clock stands until space.
    let mut app = fig1_app(opts);
    let a = app.run().expect("run").elapsed();
    std::thread::sleep(std::time::Duration::from_millis(120));
    let b = app.run().expect("run").elapsed();
    assert!(
        b - a < std::time::Duration::from_millis(30),
        "{a:?} -> {b:?}"
    );
    app.on_key(amrlab::tui::input::Key::Char(' '));
    std::thread::sleep(std::time::Duration::from_millis(60));
    assert!(app.run().expect("run").elapsed() >= b + std::time::Duration::from_millis(50));
    app.quit();
}

#[test]
fn esc_goes_back_to_the_browser_and_r_reloads_it() {
    let dir = tempfile::tempdir().unwrap();
    let copy = |name: &str| {
        let text = std::fs::read_to_string(format!("experiments/{name}"))
            .unwrap()
            .replace("../maps/", &format!("{}/maps/", env!("CARGO_MANIFEST_DIR")));
        std::fs::write(dir.path().join(name), text).unwrap();
    };
    copy("fig1.toml");
    let cat = amrlab::tui::catalog::Catalog::scan(dir.path());
    let mut app = App::browser(cat, scripted_options());
    let text = play(&mut app, "size 120x36\nenter\nwait 5\n");
    assert!(text.contains("fig1 20x20"), "{text}");
    let text = play(&mut app, "esc\n");
    assert!(app.run().is_none() && !app.quit, "back in the browser");
    assert!(text.contains("experiments in"), "{text}");
    copy("paper-static.toml");
    let text = play(&mut app, "R\n");
    assert!(text.contains("paper-static"), "reloaded: {text}");
    play(&mut app, "esc\n");
    assert!(app.quit, "esc in the browser quits");
    // A run view opened directly goes back to its file's folder.
    let mut app = fig1_app(scripted_options());
    let text = play(&mut app, "size 120x36\nesc\n");
    assert!(text.contains("experiments in experiments"), "{text}");
    assert!(text.contains("paper-dynamic"), "{text}");
}

/// The README's screenshot is remade by the command in docs/img/console.keys: it still
/// plays, to the screen it describes.
#[test]
fn the_readme_screenshot_can_be_remade() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("console.svg");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .args([
            "tui",
            "experiments/paper-dynamic.toml",
            "--script",
            "docs/img/console.keys",
        ])
        .arg("--screen-dump")
        .arg(&svg)
        .status()
        .expect("runs");
    assert!(status.success());
    let text = std::fs::read_to_string(&svg).expect("written");
    assert!(text.starts_with("<svg"), "{text}");
    assert!(text.contains("DOQL run 2 tick 45"), "{text}");
}

/// Off by default, the planners' traces (and their cost in CPU time) are taken only with
/// `--plan-trace`.
#[test]
fn plan_traces_only_when_asked() {
    for (plan_trace, logged) in [(false, false), (true, true)] {
        let opts = amrlab::tui::app::Options {
            plan_trace,
            ..scripted_options()
        };
        let mut e = spec::load(Path::new("experiments/paper-dynamic.toml")).expect("loads");
        e.runs = 1;
        let mut app = App::run_view(e, opts);
        play(&mut app, "e\n");
        let lines = log_lines(&app);
        let traced = lines.iter().any(|l| l.contains("grid steps by mode"));
        assert_eq!(traced, logged, "plan_trace {plan_trace}: {lines:?}");
        app.quit();
    }
}
