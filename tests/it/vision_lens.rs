//! Calibration with a lens model on rendered fields seen as a lab's phone sees them: tilted
//! 6-9 degrees, barrel-distorted (k1 -0.12 to -0.18), LEDs 4 cm above the floor.
//! `amrlab calibrate --points` on the map's 3 x 3 lattice clicked to within half a pixel;
//! `amrlab track` with that calibration; the error against the cars' true floor
//! positions. The four-corner homography at floor level is measured on the same frames
//! as the baseline.

use crate::common::amrlab;
use crate::vision_support::{CELL_M, Distractors, MARKERS, sequence_through};

use amrlab_engine::Rng;
use amrlab_engine::vision::View;
use rand::{RngExt, SeedableRng};
use std::path::Path;

const W_M: f64 = 37.0 * CELL_M;
const H_M: f64 = 29.0 * CELL_M;

/// The lattice's pixels as a person clicks them: the truth off by up to half a pixel.
fn clicked(view_seed: u64, px: &[(f64, f64)]) -> String {
    let mut rng = Rng::seed_from_u64(view_seed);
    px.iter()
        .map(|p| {
            let dx: f64 = rng.random_range(-0.5..0.5);
            let dy: f64 = rng.random_range(-0.5..0.5);
            format!("{:.2},{:.2}", p.0 + dx, p.1 + dy)
        })
        .collect::<Vec<_>>()
        .join(";")
}

/// Mean and max floor error, mm, of `amrlab track` rows against the truth.
fn track_error(dir: &Path, cal: &Path, truth: &[Vec<(f64, f64)>], cars: usize) -> (f64, f64) {
    let markers = MARKERS.split(';').take(cars).collect::<Vec<_>>().join(";");
    let (code, out, err) = amrlab(&[
        "track",
        dir.to_str().unwrap(),
        "--markers",
        &markers,
        "--calibration",
        cal.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0);
    for line in out.lines().skip(1) {
        let r: Vec<&str> = line.split(',').collect();
        let (frame, robot): (usize, usize) = (r[0].parse().unwrap(), r[1].parse().unwrap());
        assert_eq!(r[7], "false", "lost: {line}");
        let (x, y): (f64, f64) = (r[5].parse().unwrap(), r[6].parse().unwrap());
        // `track` counts frames from 1.
        let t = truth[frame - 1][robot];
        let e = 1e3 * (x - t.0).hypot(y - t.1);
        sum += e;
        max = max.max(e);
        n += 1;
    }
    (sum / n as f64, max)
}

#[test]
fn a_lens_calibration_tracks_within_millimetres_on_tilted_distorted_fields() {
    for (k, (tilt_deg, k1)) in [(6.0, -0.12), (7.5, -0.15), (9.0, -0.18)]
        .into_iter()
        .enumerate()
    {
        let view = View {
            tilt_rad: f64::to_radians(tilt_deg),
            k1,
            ..View::phone()
        };
        let seq = sequence_through(40 + k as u64, 2, 40, Distractors::None, view, false);
        let dir = tempfile::tempdir().unwrap();
        let frames = dir.path().join("frames");
        std::fs::create_dir(&frames).unwrap();
        for (i, f) in seq.frames.iter().enumerate() {
            f.save_png(&frames.join(format!("frame{i:04}.png")))
                .unwrap();
        }
        let photo = dir.path().join("arena.png");
        seq.frames[0].save_png(&photo).unwrap();
        let lattice: Vec<(f64, f64)> = (0..3)
            .flat_map(|j| (0..3).map(move |i| (W_M * i as f64 / 2.0, H_M * j as f64 / 2.0)))
            .map(|m| seq.camera.to_pixels(m))
            .collect();
        let size = format!("{W_M},{H_M}");
        let cal = dir.path().join("lens.toml");
        let (code, out, err) = amrlab(&[
            "calibrate",
            photo.to_str().unwrap(),
            "--points",
            &clicked(k as u64, &lattice),
            "--size-m",
            &size,
            "--marker-height-m",
            "0.04",
            "-o",
            cal.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let residual: f64 = out
            .lines()
            .filter_map(|l| l.split("residual ").nth(1))
            .filter_map(|r| r.split(" mm").next()?.parse::<f64>().ok())
            .fold(0.0, f64::max);
        let (mean, max) = track_error(&frames, &cal, &seq.truth_m, 2);
        // The baseline: a homography through the four corners, markers on the floor.
        let corners = [lattice[0], lattice[2], lattice[8], lattice[6]]
            .map(|p| format!("{:.2},{:.2}", p.0, p.1))
            .join(";");
        let flat = dir.path().join("corners.toml");
        let (code, _, err) = amrlab(&[
            "calibrate",
            photo.to_str().unwrap(),
            "--corners",
            &corners,
            "--size-m",
            &size,
            "--marker-height-m",
            "0",
            "-o",
            flat.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let (b_mean, b_max) = track_error(&frames, &flat, &seq.truth_m, 2);
        eprintln!(
            "tilt {tilt_deg} deg, k1 {k1}: residual max {residual:.2} mm; tracked error \
             mean {mean:.2} mm, max {max:.2} mm; four-corner homography mean {b_mean:.1} mm, \
             max {b_max:.1} mm"
        );
        assert!(residual <= 5.0, "residual {residual} mm");
        assert!(mean <= 5.0 && max <= 12.0, "{mean} / {max} mm");
        assert!(
            b_mean > 2.0 * mean,
            "the lens model must matter: {b_mean} vs {mean}"
        );
    }
}

#[test]
fn a_point_clicked_wrong_is_refused_by_number() {
    let seq = sequence_through(7, 1, 1, Distractors::None, View::phone(), false);
    let dir = tempfile::tempdir().unwrap();
    let photo = dir.path().join("arena.png");
    seq.frames[0].save_png(&photo).unwrap();
    let mut lattice: Vec<(f64, f64)> = (0..3)
        .flat_map(|j| (0..3).map(move |i| (W_M * i as f64 / 2.0, H_M * j as f64 / 2.0)))
        .map(|m| seq.camera.to_pixels(m))
        .collect();
    lattice[4].1 += 12.0; // the centre clicked 12 px low
    let out = dir.path().join("lens.toml");
    let (code, _, err) = amrlab(&[
        "calibrate",
        photo.to_str().unwrap(),
        "--points",
        &clicked(1, &lattice),
        "--size-m",
        &format!("{W_M},{H_M}"),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("point 5 ") && err.contains("nothing written"),
        "{err}"
    );
    assert!(!out.exists());
}

/// Cells where two grids disagree.
fn wrong_cells(a: &amrlab_engine::grid::Grid, b: &amrlab_engine::grid::Grid) -> usize {
    (0..a.len())
        .filter(|&i| a.is_blocked(a.cell(i)) != b.is_blocked(a.cell(i)))
        .count()
}

#[test]
fn map_from_image_through_the_lens_bends_no_edge_cell() {
    let seq = sequence_through(11, 0, 1, Distractors::None, View::phone(), false);
    let dir = tempfile::tempdir().unwrap();
    let photo = dir.path().join("arena.png");
    seq.frames[0].save_png(&photo).unwrap();
    let lattice: Vec<(f64, f64)> = (0..3)
        .flat_map(|j| (0..3).map(move |i| (W_M * i as f64 / 2.0, H_M * j as f64 / 2.0)))
        .map(|m| seq.camera.to_pixels(m))
        .collect();
    let cal = dir.path().join("lens.toml");
    let (code, _, err) = amrlab(&[
        "calibrate",
        photo.to_str().unwrap(),
        "--points",
        &clicked(3, &lattice),
        "--size-m",
        &format!("{W_M},{H_M}"),
        "-o",
        cal.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let read = |how: &[&str]| {
        let out = dir.path().join("read.map");
        let mut args = vec![
            "map",
            "from-image",
            photo.to_str().unwrap(),
            "--size",
            "37x29",
        ];
        args.extend_from_slice(how);
        args.extend_from_slice(&["-o", out.to_str().unwrap()]);
        let (code, _, err) = amrlab(&args);
        assert_eq!(code, 0, "{err}");
        amrlab_engine::grid::read_map(&out).unwrap()
    };
    let lens = wrong_cells(&read(&["--calibration", cal.to_str().unwrap()]), &seq.grid);
    let corners = [lattice[0], lattice[2], lattice[8], lattice[6]]
        .map(|p| format!("{:.2},{:.2}", p.0, p.1))
        .join(";");
    let flat = wrong_cells(&read(&["--corners", &corners]), &seq.grid);
    eprintln!("map from-image: {lens} wrong cells through the lens, {flat} through the corners");
    assert_eq!(lens, 0);
    assert!(flat > lens);
}
