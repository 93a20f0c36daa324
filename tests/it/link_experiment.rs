//! A whole experiment over the micro:bit link: paper-static planned as usual, every plan
//! executed through `MicrobitBackend` on a real pseudo-terminal against the emulator (in a
//! thread, lockstep) serving the experiment's simulated world; compared with the same
//! experiment on the sim backend; then with faults, a disconnect mid-run (through the real
//! binary), and the console's status bar.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use amrlab_engine::exec::RobotSpec;
use amrlab_engine::experiment::results::Results;
use amrlab_engine::experiment::runner::{self, Quiet, RunOptions};
use amrlab_engine::experiment::spec::{self, Experiment};
use amrlab_engine::link::{Emulator, EmulatorOptions, EmulatorReport, Faults};

struct Running {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<EmulatorReport>,
    link: PathBuf,
}

impl Running {
    fn finish(self) -> EmulatorReport {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().expect("emulator thread")
    }
}

fn link_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("amrlab-exp-{tag}-{}", std::process::id()))
}

/// The emulator of `amrlab emulate EXP --link PATH --lockstep`, in a thread.
fn emulate(tag: &str, exp: &Experiment, faults: Faults) -> Running {
    let link = link_path(tag);
    let mut opts = EmulatorOptions::new(&link);
    opts.lockstep = true;
    opts.faults = faults;
    let emu = Emulator::start(
        opts,
        Box::new(amrlab_engine::experiment::emulated_world(exp)),
    )
    .expect("emulator");
    let stop = emu.stop_handle();
    let thread = std::thread::spawn(move || emu.run().expect("emulator run"));
    Running { stop, thread, link }
}

fn paper_static(runs: u32) -> Experiment {
    let mut e = spec::load(Path::new("experiments/paper-static.toml")).expect("paper-static");
    e.runs = runs;
    e
}

fn on_link(mut exp: Experiment, link: &Path) -> Experiment {
    exp.robot = RobotSpec::default()
        .microbit_at(Some(link.to_path_buf()))
        .with_lockstep(true);
    exp
}

fn run(exp: &Experiment) -> Results {
    let opts = RunOptions {
        threads: 1,
        ..RunOptions::default()
    };
    runner::run(exp, &opts, &Quiet)
}

#[test]
fn paper_static_over_the_link_matches_the_sim_backend() {
    // Two runs, so the second run of each planner starts from a world the first one left
    // elsewhere: the host must place the AMR at its start (`W` frames).
    let exp = paper_static(2);
    let sim = run(&exp);
    let emu = emulate("match", &exp, Faults::default());
    let link = run(&on_link(exp.clone(), &emu.link));
    let report = emu.finish();

    assert_eq!(sim.records().count(), link.records().count());
    assert_eq!(
        report.placements,
        link.records().count() as u64,
        "one W per run"
    );
    assert_eq!(report.frames_bad, 0);
    let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (s, l) in sim.records().zip(link.records()) {
        let who = format!("{} run {}", exp.planners[s.planner].name, s.run);
        // Planning does not see the backend: the same cells are driven.
        assert_eq!(s.path, l.path, "{who}");
        let (se, le) = (s.execution.as_ref().unwrap(), l.execution.as_ref().unwrap());
        assert!(se.success, "{who} on sim: {:?}", se.failure);
        assert!(le.success, "{who} over the link: {:?}", le.failure);
        // Both drove: every value is measured.
        let m = |v: Option<f64>| v.unwrap_or_else(|| panic!("{who}: a value not measured"));
        let (lt, ld, lmean, lmax) = (
            m(le.time_taken_s),
            m(le.distance_m),
            m(le.mean_deviation_m),
            m(le.max_deviation_m),
        );
        let d = (
            (lt - m(se.time_taken_s)).abs(),
            (ld - m(se.distance_m)).abs(),
            (lmean - m(se.mean_deviation_m)).abs(),
            (lmax - m(se.max_deviation_m)).abs(),
        );
        eprintln!(
            "{who}: time {lt:.3} s (diff {:.1e}), distance {ld:.6} m (diff {:.1e}), mean dev {lmean:.6} m (diff {:.1e}), max dev {lmax:.6} m (diff {:.1e})",
            d.0, d.1, d.2, d.3
        );
        // Tolerances. The emulated world is the same SimBackend with the same parameters,
        // placed at the same start pose (quantised to 1 um / 1 urad), and lockstep advances
        // it by exactly the executor's dt: so the same ticks run and the time taken is the
        // same number of 50 ms ticks, exact up to the microsecond clock of the telemetry.
        assert!(d.0 <= 2e-6, "{who}: time differs by {} s", d.0);
        // Poses reach the controller quantised to 1 um (0.5 um rounding per axis) and
        // 1 urad. Distance sums ~100 steps whose endpoints each move by <= 0.71 um:
        // <= 2 * 0.71 um per step would be 1.4e-4 m in the worst case; deviations are
        // per-tick distances, each off by <= 0.71 um. A sensor pixel is 5 mm, so a flipped
        // reading (and a diverging command) would show as millimetres, far above these
        // bounds. Measured: all four differences below 1e-6 (see the eprintln above).
        assert!(d.1 <= 1.5e-4, "{who}: distance differs by {} m", d.1);
        assert!(d.2 <= 1e-6, "{who}: mean deviation differs by {} m", d.2);
        assert!(d.3 <= 1e-6, "{who}: max deviation differs by {} m", d.3);
        worst = (
            worst.0.max(d.0),
            worst.1.max(d.1),
            worst.2.max(d.2),
            worst.3.max(d.3),
        );
    }
    eprintln!(
        "sim vs link, largest differences: time {:.1e} s, distance {:.1e} m, mean deviation {:.1e} m, max deviation {:.1e} m; emulator: {} frames in, {} ticks, {} placements",
        worst.0, worst.1, worst.2, worst.3, report.lines_in, report.ticks, report.placements
    );
}

#[test]
fn paper_static_survives_corrupted_and_dropped_frames() {
    let exp = paper_static(1);
    let faults = Faults {
        corrupt_prob: 0.10,
        drop_prob: 0.05,
        seed: 3,
        ..Faults::default()
    };
    let emu = emulate("faults", &exp, faults);
    let t0 = std::time::Instant::now();
    let res = run(&on_link(exp.clone(), &emu.link));
    let wall = t0.elapsed();
    let r = emu.finish();
    assert!(
        r.corrupted_in + r.corrupted_out > 20 && r.dropped_in + r.dropped_out > 10,
        "faults were injected: {r:?}"
    );
    // Either every execution reaches the target (retransmission hides the faults), or the
    // link counts as lost with a clear reason and the later executions are skipped.
    let mut lost = false;
    for rec in res.records() {
        let e = rec.execution.as_ref().expect("executed");
        let who = format!("{} run {}", exp.planners[rec.planner].name, rec.run);
        let why = e.failure.as_ref().map(ToString::to_string);
        match &why {
            None => assert!(!lost && e.success, "{who}"),
            Some(why) if !lost => {
                assert!(why.starts_with("backend: link lost: "), "{who}: {why}");
                lost = true;
            }
            Some(why) => assert!(why.starts_with("skipped: the robot link was lost in ")),
        }
        eprintln!(
            "faults: {who}: {:?}",
            why.as_deref().unwrap_or("reached the target")
        );
    }
    eprintln!(
        "faults: {:.1} s wall; emulator dropped {}+{} corrupted {}+{} (in+out), {} bad frames seen",
        wall.as_secs_f64(),
        r.dropped_in,
        r.dropped_out,
        r.corrupted_in,
        r.corrupted_out,
        r.frames_bad
    );
}

/// A run that would drive in real time asks the link first: against an emulator in
/// lockstep it drives in lockstep (said on stderr), with the results of `--lockstep`;
/// against one in real time it stays in real time (the probe is refused, nothing said).
#[test]
fn a_run_takes_up_the_emulators_lockstep() {
    let dir = tempfile::tempdir().expect("temp dir");
    let locked = lockstep_experiment_file(dir.path());
    let free = dir.path().join("paper-static-free.toml");
    let text = std::fs::read_to_string(&locked)
        .expect("experiment")
        .replace("lockstep = true", "lockstep = false");
    std::fs::write(&free, text).expect("write experiment");
    let exp = spec::load(&free).expect("experiment loads");
    let run = |file: &Path, link: &Path, extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
            .arg("run")
            .arg(file)
            .args(["--runs", "1", "--format", "json", "--port"])
            .arg(link)
            .args(extra)
            .output()
            .expect("amrlab runs")
    };
    let emu = emulate("negotiate", &exp, Faults::default());
    let taken = run(&free, &emu.link, &[]);
    let asked = run(&free, &emu.link, &["--lockstep"]);
    emu.finish();
    let err = String::from_utf8_lossy(&taken.stderr);
    assert_eq!(taken.status.code(), Some(0), "{err}");
    assert!(err.contains("driving it in lockstep"), "{err}");
    assert!(
        !String::from_utf8_lossy(&asked.stderr).contains("driving it in lockstep"),
        "--lockstep asks nothing"
    );
    let json = |o: &std::process::Output| {
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
        let mut records: Vec<serde_json::Value> = v["planners"]
            .as_array()
            .expect("planners")
            .iter()
            .flat_map(|p| p["runs"].as_array().expect("runs").clone())
            .collect();
        for r in &mut records {
            assert_eq!(r["execution"]["success"], true, "{r}");
            // CPU and wall timings differ between any two runs; the world's own time
            // is compared to the millisecond (the emulator's clock runs on between runs).
            let t = r["execution"]["time_taken_s"].as_f64().expect("time taken");
            r["execution"]["time_taken_s"] = serde_json::json!((t * 1e3).round());
            for level in ["planning", "execution"] {
                let keys: Vec<String> = r[level]
                    .as_object()
                    .expect("a level")
                    .keys()
                    .filter(|k| k.contains("time") && *k != "time_taken_s")
                    .cloned()
                    .collect();
                for k in keys {
                    r[level][&k] = serde_json::Value::Null;
                }
            }
        }
        records
    };
    assert_eq!(json(&taken), json(&asked), "taken-up lockstep = --lockstep");

    // An emulator in real time refuses the probe: the run drives it in real time.
    let mut opts = EmulatorOptions::new(link_path("realtime"));
    opts.lockstep = false;
    let emu = Emulator::start(
        opts,
        Box::new(amrlab_engine::experiment::emulated_world(&exp)),
    )
    .expect("emulator");
    let stop = emu.stop_handle();
    let link = link_path("realtime");
    let thread = std::thread::spawn(move || emu.run().expect("emulator run"));
    let mut backend = amrlab_engine::link::MicrobitBackend::open(
        amrlab_engine::link::MicrobitOptions::path(&link),
    )
    .expect("opens");
    assert!(!backend.is_lockstep_emulator().expect("answers"));
    drop(backend);
    stop.store(true, Ordering::Relaxed);
    thread.join().expect("emulator thread");
}

/// paper-static with `[robot] backend = "microbit"`, `lockstep = true`, in a temp folder.
fn lockstep_experiment_file(dir: &Path) -> PathBuf {
    let map = std::fs::canonicalize("maps/static-37x29.map").expect("map");
    let text = std::fs::read_to_string("experiments/paper-static.toml")
        .expect("paper-static")
        .replace(
            "map = \"../maps/static-37x29.map\"",
            &format!("map = {:?}", map.display().to_string()),
        );
    let text = format!("{text}\n[robot]\nbackend = \"microbit\"\nlockstep = true\n");
    let file = dir.join("paper-static-lockstep.toml");
    std::fs::write(&file, text).expect("write experiment");
    file
}

#[test]
fn disconnect_mid_run_fails_that_execution_skips_the_rest_and_exits_1() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = lockstep_experiment_file(dir.path());
    let exp = spec::load(&file).expect("experiment loads");
    // Frames from the host in a clean lockstep run of paper-static (measured: 1290 frames
    // for 6 executions): each execution sends a ping, a place, a 0-tick, then M + T per
    // 50 ms tick and a stop, so QL's 110 ticks take frames 1..~225 and DMMTQL's 98 ticks
    // ~225..~425. Going silent after 330 frames cuts DMMTQL's execution in the middle,
    // with ~100 frames of margin either way for retransmissions on a loaded machine.
    let faults = Faults {
        disconnect_after_frames: Some(330),
        ..Faults::default()
    };
    let emu = emulate("cut", &exp, faults);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .arg("run")
        .arg(&file)
        .args(["--runs", "1", "--format", "json", "--port"])
        .arg(&emu.link)
        .output()
        .expect("amrlab runs");
    let r = emu.finish();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(
        stderr.contains("failed on the robot link (results above are kept)"),
        "{stderr}"
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let records: Vec<&serde_json::Value> = json["planners"]
        .as_array()
        .expect("planners")
        .iter()
        .flat_map(|p| p["runs"].as_array().expect("runs"))
        .collect();
    assert_eq!(records.len(), 3);
    let exec = |k: usize| &records[k]["execution"];
    // QL's execution, before the cut, is kept.
    assert_eq!(exec(0)["success"], true, "{}", exec(0));
    assert!(exec(0)["time_taken_s"].as_f64().unwrap() > 1.0);
    // DMMTQL's fails with the link loss.
    let why = exec(1)["failure"].as_str().expect("DMMTQL failed");
    assert!(why.starts_with("backend: link lost: no reply"), "{why}");
    // A*'s is not attempted; its planning result is kept.
    assert_eq!(
        exec(2)["failure"],
        "skipped: the robot link was lost in DMMTQL run 1"
    );
    assert_eq!(records[2]["planning"]["success"], true);
    eprintln!("disconnect: DMMTQL: {why}");

    // The emulated AMR was driving when the link went silent: its watchdog stopped it
    // within 300 ms of the last valid command.
    let cut = r.disconnected_at.expect("disconnected");
    let last_valid = r.last_valid_frame_at.expect("frames");
    let stop = r
        .watchdog_stops
        .iter()
        .find(|s| s.robot == 0 && s.at >= cut)
        .expect("the AMR was stopped by its watchdog");
    assert!(stop.after <= Duration::from_millis(300), "{:?}", stop.after);
    assert!(stop.at.duration_since(last_valid) <= Duration::from_millis(300));
    eprintln!(
        "disconnect: frames in {}, watchdog stop {:?} after the last command ({:?} after the last valid frame)",
        r.lines_in,
        stop.after,
        stop.at.duration_since(last_valid)
    );
}

/// `microbit <port> connected, rtt X ms, dropped N, car 0 X s lag N` with the port and
/// the numbers (which depend on the machine's load) masked.
fn redact(screen: &str, link: &Path) -> String {
    let mut out = screen.replace(&link.display().to_string(), "[PORT]");
    for key in ["rtt ", "dropped ", "car 0 ", "lag "] {
        let mut done = String::new();
        let mut rest = out.as_str();
        while let Some(i) = rest.find(key) {
            let (head, tail) = rest.split_at(i + key.len());
            done.push_str(head);
            let n = tail
                .find(|c: char| !(c.is_ascii_digit() || c == '.'))
                .unwrap_or(tail.len());
            if n > 0 {
                done.push('N');
            }
            rest = &tail[n..];
        }
        done.push_str(rest);
        out = done;
    }
    out
}

#[test]
fn console_switches_to_the_link_and_shows_its_state() {
    use amrlab::tui::app::{App, Options};
    use amrlab::tui::{play_app, script, scripted_options};
    let exp = paper_static(1);
    let emu = emulate("console", &exp, Faults::default());
    // The emulator runs lockstep, and so does the link `b` opens.
    let opts = Options {
        port: Some(emu.link.clone()),
        lockstep: true,
        ..scripted_options()
    };
    let mut app = App::run_view(exp, opts);
    // Wide enough that the status bar holds the port (of any temporary folder and pid) and
    // the car's heartbeat.
    let s = script::parse("size 210x50\nb\nspace\nwait 100000\n").expect("script");
    let text = play_app(&mut app, &s).expect("plays");
    let view = app.run().expect("run view");
    assert_eq!(
        view.exp.robot,
        RobotSpec::default()
            .microbit_at(Some(emu.link.clone()))
            .with_lockstep(true)
    );
    let link = view.model.link.clone().expect("link status");
    assert!(link.connected && link.round_trip_ms.is_some(), "{link:?}");
    for r in &view.model.records {
        let e = r.execution.as_ref().expect("executed");
        assert!(e.success, "{:?}", e.failure);
    }
    app.quit();
    let port = emu.link.clone();
    let report = emu.finish();
    assert_eq!(report.placements, 3, "one W per execution");
    assert!(
        text.contains(&format!(
            "backend microbit {} connected, rtt ",
            port.display()
        )),
        "{text}"
    );
    insta::assert_snapshot!("console_on_the_link", redact(&text, &port));
}
