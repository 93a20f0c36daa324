//! The camera pose source on live directories written by hand, as the emulator writes them.
use super::*;
use crate::Rng;
use crate::grid::Grid;
use crate::vision::{CameraModel, CameraScene, FrameRenderer, RenderParams, RobotMarkers, View};
use live::{FRAMES_HEADER, TRUTH_HEADER, frame_file};
use rand::SeedableRng;
use std::fs::File;
use std::io::Write;

/// A live directory written by hand, one frame at a time, as the emulator does.
struct Film {
    dir: tempfile::TempDir,
    grid: Grid,
    renderer: FrameRenderer,
    frames: File,
    truth: File,
    index: u64,
}

impl Film {
    fn new() -> Film {
        let dir = tempfile::tempdir().unwrap();
        let grid = Grid::new(10, 8);
        let cam =
            CameraModel::overhead(0.5, 0.4, (200, 160), View::down(), RenderParams::default())
                .unwrap();
        cam.write_calibration(dir.path()).unwrap();
        let scene = CameraScene {
            grid: &grid,
            cell_size_m: 0.05,
            robots: vec![],
            distractors: vec![],
        };
        let renderer = FrameRenderer::new(&scene, &cam);
        let mut frames = File::create(dir.path().join("frames.csv")).unwrap();
        writeln!(frames, "{FRAMES_HEADER}").unwrap();
        let mut truth = File::create(dir.path().join("truth.csv")).unwrap();
        writeln!(truth, "{TRUTH_HEADER}").unwrap();
        Film {
            dir,
            grid,
            renderer,
            frames,
            truth,
            index: 0,
        }
    }

    /// The next frame, 50 ms after the last: the car at (x, 0.2) facing +x, or none.
    fn shoot(&mut self, x: Option<f64>) {
        let k = self.index + 1;
        self.shoot_as(x, k, None);
    }

    /// The next frame, its noise from `noise`, or `image` itself.
    fn shoot_as(&mut self, x: Option<f64>, noise: u64, image: Option<&Image>) {
        self.index += 1;
        let k = self.index;
        let robots = x.map(|x| RobotMarkers {
            x_m: x,
            y_m: 0.2,
            heading_rad: 0.0,
            v_m_s: 0.0,
            omega_rad_s: 0.0,
            front: [255, 20, 20],
            rear: [20, 255, 40],
            digit: None,
        });
        let scene = CameraScene {
            grid: &self.grid,
            cell_size_m: 0.05,
            robots: robots.into_iter().collect(),
            distractors: vec![],
        };
        let image = match image {
            Some(i) => i.clone(),
            None => self.renderer.render(&scene, &mut Rng::seed_from_u64(noise)),
        };
        image
            .save_png(&self.dir.path().join(frame_file(k)))
            .unwrap();
        if let Some(x) = x {
            writeln!(self.truth, "{k},0,{x},0.2,0").unwrap();
        }
        writeln!(self.frames, "{k},{},{}", k * 50_000, frame_file(k)).unwrap();
    }

    fn spec(&self) -> TrackingSpec {
        let text = format!(
            "source = \"camera\"\nframes = \"dir:{}\"\nmax_lost_frames = 3",
            self.dir.path().display()
        );
        toml::from_str::<TrackingSpec>(&text)
            .unwrap()
            .resolve(Path::new("."), 1)
            .unwrap()
    }
}

#[test]
fn tracks_new_frames_predicts_over_the_latency_and_stops_when_lost() {
    let mut film = Film::new();
    film.shoot(Some(0.1)); // before the source opened: never taken
    let drive = DriveParams::default();
    let mut cam = CameraPoses::open(&film.spec(), &drive, true).unwrap();
    assert!(cam.poses().unwrap_err().to_string().contains("no frame"));
    for k in 0..3 {
        let x = 0.2 + 0.01 * k as f64;
        film.shoot(Some(x));
        let obs = cam.poses().unwrap();
        assert!((obs.poses[0].x_m - x).abs() < 0.002, "{obs:?}");
        assert!(obs.poses[0].heading_rad.abs() < 0.05, "{obs:?}");
        assert!((obs.time_s - (k + 2) as f64 * 0.05).abs() < 1e-9);
    }
    // No new frame: the same observation again.
    assert!((cam.poses().unwrap().poses[0].x_m - 0.22).abs() < 0.002);
    let t = cam.tracking().unwrap();
    assert_eq!((t.frames, t.lost_frames), (3, 0));
    assert!(t.mean_error_m.unwrap() < 0.002 && t.max_error_m.unwrap() < 0.003);

    // 100 ms of camera latency at wheels (100, 100): carried 4.4 cm forward.
    let mut spec = film.spec();
    spec.latency_ms = Some(100.0);
    let mut cam = CameraPoses::open(&spec, &drive, true).unwrap();
    cam.commanded(&[MotorCommand {
        robot: 0,
        left: 100,
        right: 100,
    }]);
    film.shoot(Some(0.2));
    let obs = cam.poses().unwrap();
    let ahead = 0.1 * drive.wheel_speed_mps(100);
    assert!((obs.poses[0].x_m - (0.2 + ahead)).abs() < 0.002, "{obs:?}");
    assert!((obs.time_s - film.index as f64 * 0.05).abs() < 1e-9);

    // Lost: the pose is carried along the command (50 ms a frame at 100: 2.2 cm), the
    // car slowed to stand within the 2.5 cm blind distance, until 3 frames in a row.
    assert_eq!(cam.speed_scale(0), 1.0);
    let step = 0.05 * drive.wheel_speed_mps(100);
    for n in 1..=2 {
        film.shoot(None);
        let obs = cam.poses().unwrap();
        let want = 0.2 + n as f64 * step + ahead;
        assert!((obs.poses[0].x_m - want).abs() < 0.003, "{obs:?} vs {want}");
        assert!(cam.speed_scale(0) < 0.2, "{}", cam.speed_scale(0));
    }
    film.shoot(None);
    let e = cam.poses().unwrap_err().to_string();
    assert!(
        e.contains("robot 0's markers (red front, green rear) lost in 3 frames in a row"),
        "{e}"
    );
    assert_eq!(cam.tracking().unwrap().lost_frames, 3);

    // Placed elsewhere: frames from before are void.
    cam.placed().unwrap();
    assert!(cam.poses().unwrap_err().to_string().contains("no frame"));
}

#[test]
fn a_stalled_a_frozen_and_a_resized_camera_are_link_faults() {
    let drive = DriveParams::default();
    // Stalled: lockstep ticks film a frame each; three polls without one.
    let mut film = Film::new();
    film.shoot(Some(0.1)); // before the source opened: never taken
    let mut cam = CameraPoses::open(&film.spec(), &drive, true).unwrap();
    film.shoot(Some(0.2));
    cam.poses().unwrap();
    cam.poses().unwrap();
    cam.poses().unwrap();
    let e = cam.poses().unwrap_err().to_string();
    assert!(e.contains("camera stalled"), "{e}");
    // Frozen: the very same frame again and again.
    let mut film = Film::new();
    film.shoot(Some(0.1));
    let mut cam = CameraPoses::open(&film.spec(), &drive, true).unwrap();
    for _ in 0..2 {
        film.shoot_as(Some(0.2), 3, None);
        cam.poses().unwrap();
    }
    film.shoot_as(Some(0.2), 3, None);
    let e = cam.poses().unwrap_err().to_string();
    assert!(e.contains("camera frozen, the same frame 3 times"), "{e}");
    // Resized: a 100 x 80 frame from a 200 x 160 camera.
    let mut film = Film::new();
    let mut cam = CameraPoses::open(&film.spec(), &drive, true).unwrap();
    let small = Image::new(100, 80);
    film.shoot_as(None, 1, Some(&small));
    let e = cam.poses().unwrap_err().to_string();
    assert!(
        e.contains("is 100x80, but the calibration is of a 200x160 camera"),
        "{e}"
    );
}
