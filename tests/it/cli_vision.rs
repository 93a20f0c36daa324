//! `amrlab track`, `amrlab calibrate` and `amrlab map from-image` on rendered frames
//! written to a temporary directory (nothing large is committed).

use crate::common;
use crate::vision_support;

use amrlab_engine::Rng;
use amrlab_engine::grid::read_map;
use amrlab_engine::vision::{Calibration, CameraScene, render_frame};
use common::amrlab;
use rand::SeedableRng;
use std::path::Path;
use vision_support::{CELL_M, MARKERS, sequence};

fn corners_arg(c: &Calibration) -> String {
    c.corners_px
        .iter()
        .map(|p| format!("{:.3},{:.3}", p[0], p[1]))
        .collect::<Vec<_>>()
        .join(";")
}

#[test]
fn track_writes_one_row_per_frame_and_car_in_pixels_and_metres() {
    let seq = sequence(3, 2, 12, false);
    let dir = tempfile::tempdir().unwrap();
    for (i, f) in seq.frames.iter().enumerate() {
        f.save_png(&dir.path().join(format!("frame{i:04}.png")))
            .unwrap();
    }
    seq.camera.write_calibration(dir.path()).unwrap();
    let cal = dir.path().join("camera.toml");
    let markers = MARKERS.split(';').take(2).collect::<Vec<_>>().join(";");
    let d = dir.path().to_str().unwrap();
    let (code, out, err) = amrlab(&[
        "track",
        d,
        "--markers",
        &markers,
        "--calibration",
        cal.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let mut lines = out.lines();
    assert_eq!(
        lines.next(),
        Some("frame,robot,x_px,y_px,heading_rad,x_m,y_m,lost")
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 12 * 2);
    // Frames count from 1, as the emulator's frames.csv and truth.csv number them.
    let numbers: Vec<&str> = rows.iter().step_by(2).map(|r| r[0].as_str()).collect();
    assert_eq!(numbers, (1..=12).map(|k| k.to_string()).collect::<Vec<_>>());
    for r in &rows {
        let (frame, robot): (usize, usize) = (r[0].parse().unwrap(), r[1].parse().unwrap());
        let v = |k: usize| r[k].parse::<f64>().unwrap();
        let [f, b] = seq.truth[frame - 1][robot];
        let (tx, ty) = ((f.0 + b.0) / 2.0, (f.1 + b.1) / 2.0);
        assert!((v(2) - tx).hypot(v(3) - ty) < 1.0, "{r:?} vs ({tx}, {ty})");
        let m = seq.camera.calibration.marker_metres((tx, ty)).unwrap();
        assert!((v(5) - m.0).hypot(v(6) - m.1) < 0.005, "{r:?} vs {m:?}");
        assert_eq!(r[7], "false");
    }

    let (code, out, err) = amrlab(&[
        "track",
        &format!("dir:{d}"),
        "--markers",
        &markers,
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (j["frames"].as_u64(), j["robots"].as_u64()),
        (Some(12), Some(2))
    );
    assert_eq!(j["lost_frames"].as_u64(), Some(0));
    assert!(j["frames_per_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn track_reads_raw_frames_from_a_pipe() {
    let seq = sequence(8, 1, 5, false);
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("video.rgb");
    let bytes: Vec<u8> = seq
        .frames
        .iter()
        .flat_map(|f| f.as_raw().to_vec())
        .collect();
    std::fs::write(&raw, bytes).unwrap();
    let pipe = format!("pipe:cat '{}'", raw.display());
    let (code, out, err) = amrlab(&[
        "track",
        &pipe,
        "--size",
        "640x480",
        "--markers",
        "red,green",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (j["frames"].as_u64(), j["lost_frames"].as_u64()),
        (Some(5), Some(0))
    );
    let (code, _, err) = amrlab(&[
        "track",
        &pipe,
        "--size",
        "641x480",
        "--markers",
        "red,green",
    ]);
    assert_eq!(code, 1, "frames of another size are a failed run");
    assert!(err.contains("640x480 frames, not the 641x480"), "{err}");
    for wrong in ["320x240", "640x360", "1280x720"] {
        let (code, out, err) = amrlab(&["track", &pipe, "--size", wrong, "--markers", "red,green"]);
        assert_eq!(code, 1, "{wrong}: {out}");
        assert!(
            err.contains(&format!("640x480 frames, not the {wrong} expected")),
            "{wrong}: {err}"
        );
    }
    let (code, _, err) = amrlab(&["track", &pipe, "--markers", "red,green"]);
    assert_eq!(code, 2);
    assert!(err.contains("frame size"), "{err}");
}

#[test]
fn a_dead_pipe_fails_with_its_status() {
    let track = |pipe: &str| amrlab(&["track", pipe, "--size", "64x48", "--markers", "red,green"]);
    let (code, out, err) = track("pipe:false");
    assert_eq!(code, 1, "{out}");
    assert!(
        err.contains("`false` ended (exit status: 1) after 0 frame"),
        "{err}"
    );
    let (code, _, err) = track("pipe:no-such-camera-command");
    assert_eq!(code, 1);
    assert!(err.contains("exit status: 127"), "{err}");
    let (code, _, err) = track("pipe:true");
    assert_eq!(code, 1);
    assert!(err.contains("after 0 frame"), "{err}");
    let (code, _, err) = track("pipe:");
    assert_eq!(code, 2, "an empty command is bad input");
    assert!(err.contains("needs a command"), "{err}");
}

#[test]
fn track_refuses_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let (code, _, err) = amrlab(&["track", d, "--markers", "red,green"]);
    assert_eq!(code, 2);
    assert!(err.contains("no .png, .jpg or .jpeg files"), "{err}");
    let (code, _, err) = amrlab(&["track", d, "--markers", "red,pink"]);
    assert_eq!(code, 2);
    assert!(err.contains("`pink`") && err.contains("known:"), "{err}");
    // A frame of the wrong size for the calibration.
    let seq = sequence(4, 1, 1, false);
    seq.frames[0].save_png(&dir.path().join("a.png")).unwrap();
    let cal = Calibration::from_corners(
        [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)],
        1.0,
        1.0,
        (320, 240),
    )
    .unwrap();
    let cal_path = dir.path().join("small.toml");
    cal.save(&cal_path).unwrap();
    let with_calibration = || {
        let c = cal_path.to_str().unwrap();
        amrlab(&["track", d, "--markers", "red,green", "--calibration", c])
    };
    let (code, _, err) = with_calibration();
    assert_eq!(code, 2);
    assert!(err.contains("640x480") && err.contains("320x240"), "{err}");
    std::fs::write(&cal_path, "image_width = 640\nimage_height = \"x\"\n").unwrap();
    let (code, _, err) = with_calibration();
    assert_eq!(code, 2);
    assert!(
        err.contains("small.toml") && err.contains("line 2"),
        "{err}"
    );
    std::fs::write(dir.path().join("b.png"), "not a png").unwrap();
    let (code, _, err) = amrlab(&["track", d, "--markers", "red,green"]);
    assert_eq!(code, 2);
    assert!(err.contains("b.png"), "{err}");
}

#[test]
fn calibrate_recovers_the_cameras_homography() {
    let seq = sequence(5, 1, 1, false);
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("arena.png");
    seq.frames[0].save_png(&img).unwrap();
    let out = dir.path().join("cam.toml");
    let map = dir.path().join("arena.map");
    std::fs::write(&map, amrlab_engine::grid::write_map(&seq.grid)).unwrap();
    let corners = corners_arg(&seq.camera.calibration);
    for size in [
        vec!["--size-m", "1.85,1.45"],
        vec!["--map", map.to_str().unwrap(), "--cell-size-m", "0.05"],
    ] {
        let mut args = vec![
            "calibrate",
            img.to_str().unwrap(),
            "--corners",
            &corners,
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(size);
        let (code, stdout, err) = amrlab(&args);
        assert_eq!(code, 0, "{err}");
        assert!(stdout.contains("1.850 x 1.450 m"), "{stdout}");
        let cal = Calibration::load(&out).unwrap();
        for p in [(100.0, 100.0), (320.0, 240.0), (600.0, 400.0)] {
            let a = cal.to_metres(p).unwrap();
            let b = seq.camera.calibration.to_metres(p).unwrap();
            assert!((a.0 - b.0).hypot(a.1 - b.1) < 1e-4, "{a:?} vs {b:?}");
        }
    }
    let bad = [
        (
            vec!["--corners", "1,2;3,4;5,6", "--size-m", "1,1"],
            "found 3 corners",
        ),
        (
            vec![
                "--corners",
                "10,10;900,10;600,400;10,400",
                "--size-m",
                "1,1",
            ],
            "off the 640x480",
        ),
        (
            vec!["--corners", &corners, "--size-m", "1,-1"],
            "both positive",
        ),
        (vec!["--corners", &corners], "give the floor size"),
    ];
    for (extra, want) in bad {
        let mut args = vec![
            "calibrate",
            img.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let (code, _, err) = amrlab(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

#[test]
fn map_from_image_reads_the_arena_back() {
    let seq = sequence(6, 1, 1, false);
    // The empty arena as the camera sees it: no cars.
    let scene = CameraScene {
        grid: &seq.grid,
        cell_size_m: CELL_M,
        robots: vec![],
        distractors: vec![],
    };
    let photo = render_frame(&scene, &seq.camera, &mut Rng::seed_from_u64(1));
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("arena.png");
    photo.save_png(&img).unwrap();
    let out = dir.path().join("arena.map");
    let corners = corners_arg(&seq.camera.calibration);
    let run = |extra: &[&str]| {
        let mut args = vec![
            "map",
            "from-image",
            img.to_str().unwrap(),
            "--corners",
            &corners,
            "--size",
            "37x29",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        amrlab(&args)
    };
    let (code, stdout, err) = run(&[]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("37x29 cells"), "{stdout}");
    assert_eq!(read_map(&out).unwrap(), seq.grid);
    let (code, _, err) = run(&["--inflate", "1"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(read_map(&out).unwrap(), seq.grid.inflated(1));
    let (code, _, err) = run(&["--dark-ratio", "1.5"]);
    assert_eq!(code, 2);
    assert!(err.contains("--dark-ratio"), "{err}");
    let (code, _, err) = amrlab(&[
        "map",
        "from-image",
        "/nonexistent.png",
        "--corners",
        &corners,
        "--size",
        "37x29",
        "-o",
        "x.map",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent.png"), "{err}");
    assert!(!Path::new("x.map").exists());
}
