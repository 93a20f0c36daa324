//! The camera closed loop without hardware: the emulator films its world (`--camera-dir`)
//! and sends no pose telemetry; the host tracks the marker LEDs in those frames
//! (`[tracking] source = "camera"`) and drives the AMR over a real pseudo-terminal, in
//! lockstep.

use std::path::Path;
use std::sync::atomic::Ordering;

use amrlab_engine::experiment::runner::{self, Quiet, RunOptions};
use amrlab_engine::experiment::spec;
use amrlab_engine::link::{CameraOptions, Emulator, EmulatorOptions};

const MAP: &str = "type octile\nheight 8\nwidth 14\nmap\n\
..............\n\
..............\n\
......@.......\n\
......@.......\n\
......@.......\n\
..............\n\
..............\n\
..............\n";

fn experiment(dir: &Path, link: &Path) -> std::path::PathBuf {
    std::fs::write(dir.join("small.map"), MAP).unwrap();
    let text = format!(
        "name = \"camera-small\"\nmap = \"small.map\"\nstart = [1, 3]\ngoal = [12, 3]\n\
         runs = 2\n\n[[planner]]\nname = \"A*\"\nkind = \"astar\"\n\n[execution]\n\n\
         [robot]\nbackend = \"microbit\"\nport = {:?}\nlockstep = true\n\n\
         [tracking]\nsource = \"camera\"\nframes = \"dir:cam\"\n\
         markers = [[\"red\", \"green\"]]\nlatency_ms = 150\n",
        link.display().to_string()
    );
    let file = dir.join("camera-small.toml");
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn lockstep_runs_on_camera_frames_alone_and_track_within_a_centimetre() {
    let dir = tempfile::tempdir().unwrap();
    let link = std::env::temp_dir().join(format!("amrlab-camera-{}", std::process::id()));
    let file = experiment(dir.path(), &link);
    let exp = spec::load(&file).expect("experiment loads");
    assert!(exp.tracking.is_camera());

    let mut opts = EmulatorOptions::new(&link);
    opts.lockstep = true;
    let mut camera = CameraOptions::new(
        dir.path().join("cam"),
        exp.world.grid.clone(),
        exp.cell_size_m,
        vec![[[0; 3]; 2]], // dark until the host lights the LEDs
    );
    camera.size = (320, 200);
    opts.camera = Some(camera);
    let emu = Emulator::start(
        opts,
        Box::new(amrlab_engine::experiment::emulated_world(&exp)),
    )
    .expect("emulator");
    let stop = emu.stop_handle();
    let thread = std::thread::spawn(move || emu.run().expect("emulator run"));

    let res = runner::run(
        &exp,
        &RunOptions {
            threads: 1,
            ..RunOptions::default()
        },
        &Quiet,
    );
    stop.store(true, Ordering::Relaxed);
    let report = thread.join().unwrap();

    // The host lit the AMR's LEDs (`C` frames) in its marker colours, front then rear.
    let m = report.markers[0].map(|c| [c.r, c.g, c.b]);
    assert_eq!(m, [[255, 20, 20], [20, 255, 40]]);
    let mut frames = 0;
    for r in res.records() {
        let e = r.execution.as_ref().expect("executed");
        assert!(e.success, "run {}: {:?}", r.run, e.failure);
        let t = e.tracking.as_ref().expect("tracking stats");
        let mean = t.mean_error_m.expect("truth known");
        let max = t.max_error_m.expect("truth known");
        eprintln!(
            "run {}: {} frames, {} lost, error mean {:.4} m, max {:.4} m, {} ticks",
            r.run, t.frames, t.lost_frames, mean, max, e.ticks
        );
        assert!(mean <= 0.01 && max < 0.03, "run {}: {t:?}", r.run);
        assert_eq!(t.lost_frames, 0, "run {}", r.run);
        // A frame per control tick's observation.
        assert!(t.frames >= e.ticks, "run {}: {t:?}", r.run);
        frames += t.frames;
    }
    assert_eq!(res.records().count(), 2);
    // Every frame the emulator filmed was tracked, but for at most the last of each run
    // (filmed after the final advance): no telemetry stood in.
    assert!(
        frames <= report.camera_frames && frames + 2 >= report.camera_frames,
        "{frames} tracked of {} filmed",
        report.camera_frames
    );
    let json = serde_json::to_value(res.records().next().unwrap().execution.as_ref()).unwrap();
    assert!(json["tracking"]["mean_error_m"].is_number(), "{json}");
}

#[test]
fn camera_tracking_refuses_a_sim_backend_and_names_the_key() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("small.map"), MAP).unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(
        &file,
        "name = \"x\"\nmap = \"small.map\"\nstart = [1, 3]\ngoal = [12, 3]\n\
         [[planner]]\nkind = \"astar\"\n[execution]\n\
         [tracking]\nsource = \"camera\"\nframes = \"dir:cam\"\n",
    )
    .unwrap();
    let e = spec::load(&file).unwrap_err().to_string();
    assert!(
        e.contains("field `tracking`") && e.contains("backend = \"microbit\""),
        "{e}"
    );
    std::fs::write(
        &file,
        "name = \"x\"\nmap = \"small.map\"\nstart = [1, 3]\ngoal = [12, 3]\n\
         [[planner]]\nkind = \"astar\"\n[execution]\n\
         [tracking]\nsource = \"camera\"\nframes = \"dir:cam\"\nmax_lost_frames = 0\n",
    )
    .unwrap();
    let e = spec::load(&file).unwrap_err().to_string();
    assert!(e.contains("tracking.max_lost_frames"), "{e}");
}

/// A camera's calibration is read before any planning: `run` with none exits 2 naming
/// the key and how to get one, having planned nothing (it used to fail the first
/// execution after its planning, and skip every later one as "link lost").
#[test]
fn a_missing_calibration_is_bad_input_before_any_planning() {
    let dir = tempfile::tempdir().unwrap();
    let port = dir.path().join("port");
    std::fs::write(&port, "").unwrap();
    let file = experiment(dir.path(), &port);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .arg("run")
        .arg(&file)
        .output()
        .expect("amrlab runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("tracking.calibration") && err.contains("cam/camera.toml"),
        "{err}"
    );
    assert!(err.contains("amrlab emulate"), "says how to get one: {err}");
    assert!(out.stdout.is_empty(), "nothing planned or printed");
    // `check` reads no calibration: a live folder may not exist before its emulator.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .arg("check")
        .arg(&file)
        .output()
        .expect("amrlab checks");
    assert_eq!(out.status.code(), Some(0));
}
