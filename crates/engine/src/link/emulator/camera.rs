//! The emulator's ceiling camera (`amrlab emulate --camera-dir DIR`): one rendered frame
//! of the arena per `T` frame in lockstep (at most [`REALTIME_FPS`] a second in real
//! time), written in the live-directory format of `crate::link::camera::live`, with the
//! true poses beside them. With a camera the emulator sends no pose telemetry: the host
//! must track.
//!
//! The camera is honest by default ([`CameraRealism`]): a phone's tilt and barrel
//! distortion, LEDs 4 cm above the floor, stickers of the markers' colours on the floor,
//! and a delay between what a frame shows and when it is written (stamped when written,
//! as a host stamps a real camera's frames on arrival). Its `camera.toml` is then what
//! `amrlab calibrate` fits to the map's 3 x 3 lattice of points clicked to 0.1 px, not
//! the renderer's own lens.

use std::collections::VecDeque;
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use rand::{RngExt, SeedableRng};

use super::{Emulator, EmulatorError};
use crate::Rng;
use crate::grid::Cell;
use crate::grid::Grid;
use crate::link::camera::live::{FRAMES_HEADER, TRUTH_HEADER, frame_file, wall_us};
use crate::link::protocol::Rgb;
use crate::robot::Observation;
use crate::robot::kinematics::wrap_angle;
use crate::vision::lens_fit::FitOptions;
use crate::vision::{
    Calibration, CameraModel, CameraScene, Distractor, FrameRenderer, RenderParams, RobotMarkers,
    View,
};

/// Real time: frames a second at most (a webcam's rate).
pub const REALTIME_FPS: f64 = 30.0;

/// What the camera films and where its frames go.
#[derive(Debug, Clone)]
pub struct CameraOptions {
    pub dir: PathBuf,
    pub grid: Grid,
    pub cell_size_m: f64,
    /// (front, rear) RGB per robot until the host lights the LEDs itself (`C` frames).
    pub markers: Vec<[[u8; 3]; 2]>,
    /// Image size, pixels (default 640 x 480).
    pub size: (u32, u32),
    /// Keep only the newest this many frame files (0 = all); the CSV files keep every
    /// frame. Default 300: a lockstep host reads each frame at once, and 640 x 480 PNGs
    /// with sensor noise are about 0.5 MB each.
    pub keep: u64,
    /// Seed of the sensor noise, the floor texture and the distractors' places.
    pub seed: u64,
    pub realism: CameraRealism,
}

/// What makes the emulated camera a real one's equal.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraRealism {
    /// Tilt, roll and lens distortion (default [`View::phone`]).
    pub view: View,
    /// Height of the cars' LEDs above the floor, m (default 0.04).
    pub led_height_m: f64,
    /// Stickers of the markers' colours on free floor (default 6).
    pub distractors: usize,
    /// World time between what a frame shows and when it is written, s (default 0.15,
    /// inside DroidCam's 0.1-0.3 s).
    pub delay_s: f64,
}

impl Default for CameraRealism {
    fn default() -> Self {
        CameraRealism {
            view: View::phone(),
            led_height_m: 0.04,
            distractors: 6,
            delay_s: 0.15,
        }
    }
}

impl CameraRealism {
    /// The exact camera: straight down, no distortion, LEDs on the floor, nothing to
    /// confuse, no delay, and the renderer's own calibration written.
    pub fn exact() -> CameraRealism {
        CameraRealism {
            view: View::down(),
            led_height_m: 0.0,
            distractors: 0,
            delay_s: 0.0,
        }
    }

    fn is_exact(&self) -> bool {
        *self == CameraRealism::exact()
    }
}

impl CameraOptions {
    pub fn new(dir: PathBuf, grid: Grid, cell_size_m: f64, markers: Vec<[[u8; 3]; 2]>) -> Self {
        CameraOptions {
            dir,
            grid,
            cell_size_m,
            markers,
            size: (640, 480),
            keep: 300,
            seed: 1,
            realism: CameraRealism::default(),
        }
    }
}

/// The camera of a running emulator.
pub(super) struct CameraWriter {
    opts: CameraOptions,
    renderer: FrameRenderer,
    index: u64,
    /// Frames since the last placement: with the seed, they fix each frame's noise, so
    /// a run's frames do not depend on the runs served before it.
    run_frame: u64,
    frames: File,
    truth: File,
    /// What the camera saw and has not written yet, oldest first ([`CameraRealism::delay_s`]).
    pending: VecDeque<(Observation, Vec<[Rgb; 2]>)>,
    distractors: Vec<Distractor>,
    prev: Option<Observation>,
    pub(super) last_wall: Option<std::time::Instant>,
}

fn io(dir: &std::path::Path, e: std::io::Error) -> EmulatorError {
    EmulatorError::Camera(format!("{}: {e}", dir.display()))
}

/// Radius of a distractor sticker, m: an LED's glow on the floor is about as wide.
const STICKER_M: f64 = 0.012;

/// How carefully the emulated lab clicks its calibration points, pixels.
const CLICK_PX: f64 = 0.1;

impl CameraWriter {
    pub(super) fn new(opts: CameraOptions) -> Result<CameraWriter, EmulatorError> {
        let dir = &opts.dir;
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        // Frames of an earlier session would look like this one's.
        for e in std::fs::read_dir(dir).map_err(|e| io(dir, e))?.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let ours = name.len() == 13
                && name.starts_with('f')
                && name.ends_with(".png")
                && name[1..9].bytes().all(|b| b.is_ascii_digit());
            if ours {
                let _ = std::fs::remove_file(e.path());
            }
        }
        let real = &opts.realism;
        let params = RenderParams {
            floor_seed: opts.seed,
            led_height_m: real.led_height_m,
            ..RenderParams::default()
        };
        let (w_m, h_m) = (
            opts.grid.width() as f64 * opts.cell_size_m,
            opts.grid.height() as f64 * opts.cell_size_m,
        );
        let cam = |e: crate::vision::VisionError| EmulatorError::Camera(e.to_string());
        let model = CameraModel::overhead(w_m, h_m, opts.size, real.view, params).map_err(cam)?;
        let calibration = if real.is_exact() {
            model.calibration.clone()
        } else {
            lattice_calibration(&model, (w_m, h_m)).map_err(cam)?
        };
        calibration.save(&dir.join("camera.toml")).map_err(cam)?;
        let distractors = place_distractors(&opts);
        let scene = CameraScene {
            grid: &opts.grid,
            cell_size_m: opts.cell_size_m,
            robots: Vec::new(),
            distractors: Vec::new(),
        };
        let renderer = FrameRenderer::new(&scene, &model);
        let create = |name: &str, header: &str| -> Result<File, EmulatorError> {
            let p = dir.join(name);
            let mut f = File::create(&p).map_err(|e| io(&p, e))?;
            writeln!(f, "{header}").map_err(|e| io(&p, e))?;
            Ok(f)
        };
        Ok(CameraWriter {
            frames: create("frames.csv", FRAMES_HEADER)?,
            truth: create("truth.csv", TRUTH_HEADER)?,
            renderer,
            run_frame: 0,
            pending: VecDeque::new(),
            distractors,
            opts,
            index: 0,
            prev: None,
            last_wall: None,
        })
    }

    /// A robot was placed: a new run starts (no blur from before it, its own noise).
    pub(super) fn placed(&mut self) {
        self.prev = None;
        self.run_frame = 0;
        self.pending.clear();
    }

    /// The camera sees `obs` now with each car's LEDs in `lit` (black = not set by the
    /// host: the configured markers); it writes what it saw [`CameraRealism::delay_s`]
    /// ago (the oldest view it has, just after a placement).
    fn capture(&mut self, obs: &Observation, lit: &[[Rgb; 2]]) -> Result<(), EmulatorError> {
        let now_s = obs.time_s;
        self.pending.push_back((obs.clone(), lit.to_vec()));
        let due = now_s - self.opts.realism.delay_s;
        while self.pending.len() > 1 && self.pending[1].0.time_s <= due + 1e-9 {
            self.pending.pop_front();
        }
        let (seen, lit) = self.pending.front().cloned().expect("pushed above");
        self.write(&seen, &lit, now_s)
    }

    /// Write the frame of `obs` at world time `now_s`, its truth and its index line.
    fn write(
        &mut self,
        obs: &Observation,
        lit: &[[Rgb; 2]],
        now_s: f64,
    ) -> Result<(), EmulatorError> {
        self.index += 1;
        let dt = self
            .prev
            .as_ref()
            .filter(|p| p.poses.len() == obs.poses.len())
            .map_or(0.0, |p| obs.time_s - p.time_s);
        let robots = obs
            .poses
            .iter()
            .enumerate()
            .map(|(k, p)| {
                // Motion blur from the last frame's pose: the speeds over that interval.
                let (v, w) = match (&self.prev, dt > 1e-9) {
                    (Some(prev), true) if dt < 1.0 => {
                        let q = prev.poses[k];
                        let (dx, dy) = (p.x_m - q.x_m, p.y_m - q.y_m);
                        let v = (dx * p.heading_rad.cos() + dy * p.heading_rad.sin()) / dt;
                        (v, wrap_angle(p.heading_rad - q.heading_rad) / dt)
                    }
                    _ => (0.0, 0.0),
                };
                let set = lit
                    .get(k)
                    .filter(|m| m.iter().any(|c| *c != Rgb::default()));
                let [front, rear] = match set {
                    Some(m) => m.map(|c| [c.r, c.g, c.b]),
                    None => self.opts.markers.get(k).copied().unwrap_or([[90; 3]; 2]),
                };
                // The firmware shows the car's id until the host lights its markers.
                let digit = set.is_none().then_some((k % 10) as u8);
                RobotMarkers {
                    x_m: p.x_m,
                    y_m: p.y_m,
                    heading_rad: p.heading_rad,
                    v_m_s: v,
                    omega_rad_s: w,
                    front,
                    rear,
                    digit,
                }
            })
            .collect();
        let scene = CameraScene {
            grid: &self.opts.grid,
            cell_size_m: self.opts.cell_size_m,
            robots,
            distractors: self.distractors.clone(),
        };
        self.run_frame += 1;
        let mut rng =
            Rng::seed_from_u64(self.opts.seed ^ self.run_frame.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let image = self.renderer.render(&scene, &mut rng);
        let dir = &self.opts.dir;
        let name = frame_file(self.index);
        let path = dir.join(&name);
        crate::files::replace_file(
            &path,
            &image.encode_png(),
            crate::files::Durability::Unsynced,
        )
        .map_err(|e| io(&path, e))?;
        let time_us = (now_s.max(0.0) * 1e6).round() as u64;
        let mut rows = String::new();
        for (k, p) in obs.poses.iter().enumerate() {
            rows.push_str(&format!(
                "{},{k},{},{},{}\n",
                self.index, p.x_m, p.y_m, p.heading_rad
            ));
        }
        // The truth first: a host that sees the index line finds its truth there.
        self.truth
            .write_all(rows.as_bytes())
            .and_then(|()| self.truth.flush())
            .map_err(|e| io(dir, e))?;
        writeln!(self.frames, "{},{time_us},{name},{}", self.index, wall_us())
            .and_then(|()| self.frames.flush())
            .map_err(|e| io(dir, e))?;
        if self.opts.keep > 0 && self.index > self.opts.keep {
            let _ = std::fs::remove_file(dir.join(frame_file(self.index - self.opts.keep)));
        }
        self.prev = Some(obs.clone());
        Ok(())
    }
}

/// The calibration a lab would fit: the map's corners, edge midpoints and centre seen
/// through the lens, each pixel rounded to [`CLICK_PX`], radial distortion free.
fn lattice_calibration(
    model: &CameraModel,
    floor_m: (f64, f64),
) -> Result<Calibration, crate::vision::VisionError> {
    let floor: Vec<(f64, f64)> = (0..3)
        .flat_map(|j| (0..3).map(move |i| (floor_m.0 * i as f64 / 2.0, floor_m.1 * j as f64 / 2.0)))
        .collect();
    let click = |v: f64| (v / CLICK_PX).round() * CLICK_PX;
    let pixels: Vec<(f64, f64)> = floor
        .iter()
        .map(|m| {
            let p = model.to_pixels(*m);
            (click(p.0), click(p.1))
        })
        .collect();
    let fit = Calibration::fit(
        &pixels,
        &floor,
        floor_m,
        model.size(),
        model.params.led_height_m,
        FitOptions::distortion(false),
    )?;
    Ok(Calibration {
        marker_spacing_m: model.params.led_spacing_m,
        ..fit
    })
}

/// Stickers of the markers' colours at corners of free cells, a cell's margin from
/// blocks, placed by the seed.
fn place_distractors(opts: &CameraOptions) -> Vec<Distractor> {
    let colours: Vec<[u8; 3]> = opts.markers.iter().flatten().copied().collect();
    if colours.is_empty() || opts.realism.distractors == 0 {
        return Vec::new();
    }
    let g = &opts.grid;
    let mut rng = Rng::seed_from_u64(opts.seed ^ 0xD157_AC70);
    let mut out = Vec::new();
    for k in 0..opts.realism.distractors * 20 {
        if out.len() == opts.realism.distractors {
            break;
        }
        let c = Cell::new(
            rng.random_range(0..g.width() as i32),
            rng.random_range(0..g.height() as i32),
        );
        let clear = (-1..=1).all(|dy| (-1..=1).all(|dx| g.is_free(Cell::new(c.x + dx, c.y + dy))));
        if clear {
            // A cell corner: between the cell centres routes run through.
            let (x, y) = c.centre_m(opts.cell_size_m);
            out.push(Distractor {
                x_m: x + opts.cell_size_m / 2.0,
                y_m: y + opts.cell_size_m / 2.0,
                radius_m: STICKER_M,
                rgb: colours[k % colours.len()],
                glow: false,
            });
        }
    }
    out
}

impl Emulator {
    /// Film the world now, when the emulator has a camera.
    pub(super) fn capture_frame(&mut self) -> Result<(), EmulatorError> {
        if self.camera.is_none() {
            return Ok(());
        }
        let obs = self.world.observe()?;
        let lit = self.report.markers.clone();
        let cam = self.camera.as_mut().expect("checked above");
        cam.capture(&obs, &lit)?;
        self.report.camera_frames += 1;
        Ok(())
    }

    /// Real time: film at most [`REALTIME_FPS`] frames a second.
    pub(super) fn realtime_frame(&mut self, now: std::time::Instant) -> Result<(), EmulatorError> {
        let every = Duration::from_secs_f64(1.0 / REALTIME_FPS);
        let due = self
            .camera
            .as_ref()
            .is_some_and(|c| c.last_wall.is_none_or(|t| now.duration_since(t) >= every));
        if due {
            if let Some(c) = self.camera.as_mut() {
                c.last_wall = Some(now);
            }
            self.capture_frame()?;
        }
        Ok(())
    }
}
