//! Rendered camera sequences with known truth, for the tracking tests and the CLI tests:
//! cars wander over a random 37 x 29 arena (0.05 m cells) at 30 frames/s, steering
//! clear of its blocks and edges, seen by a slightly tilted 640 x 480 camera with noise,
//! motion blur, uneven light and (optionally) distractors near the cars' paths.

use amrlab_engine::Rng;
use amrlab_engine::grid::{Cell, Grid};
use amrlab_engine::vision::render::FrameRenderer;
use amrlab_engine::vision::{
    CameraModel, CameraScene, Distractor, Image, MarkerPair, RenderParams, RobotMarkers, View,
};
use rand::{RngExt, SeedableRng};

pub const CELL_M: f64 = 0.05;
pub const FPS: f64 = 30.0;
pub const MARKERS: &str = "red,green;blue,yellow;magenta,cyan";

pub struct Sequence {
    pub frames: Vec<Image>,
    /// Per frame, per car: (front, rear) LED pixels.
    pub truth: Vec<Vec<[(f64, f64); 2]>>,
    /// Per frame, per car: its position on the floor, metres.
    pub truth_m: Vec<Vec<(f64, f64)>>,
    /// Per frame, its capture time, s.
    pub t_s: Vec<f64>,
    pub camera: CameraModel,
    pub grid: Grid,
    pub markers: Vec<MarkerPair>,
}

/// A 37 x 29 grid with a few random blocks away from the border.
pub fn arena(rng: &mut Rng) -> Grid {
    let mut g = Grid::new(37, 29);
    for _ in 0..5 {
        let (x0, y0) = (rng.random_range(3..30), rng.random_range(3..22));
        let (w, h) = (rng.random_range(1..5), rng.random_range(1..5));
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                g.set_blocked(Cell::new(x, y), true);
            }
        }
    }
    g
}

fn clear(g: &Grid, x: f64, y: f64, margin: f64) -> bool {
    let (w, h) = (g.width() as f64 * CELL_M, g.height() as f64 * CELL_M);
    if x < margin || y < margin || x > w - margin || y > h - margin {
        return false;
    }
    [
        (-1.0, -1.0),
        (1.0, -1.0),
        (1.0, 1.0),
        (-1.0, 1.0),
        (0.0, 0.0),
    ]
    .iter()
    .all(|(dx, dy)| {
        let c = Cell::new(
            ((x + dx * margin) / CELL_M) as i32,
            ((y + dy * margin) / CELL_M) as i32,
        );
        g.is_free(c)
    })
}

/// The cars' poses frame by frame: a random walk in turn rate, hard turns at blocks.
fn trajectories(g: &Grid, cars: usize, frames: usize, rng: &mut Rng) -> Vec<Vec<RobotMarkers>> {
    let pairs = MarkerPair::parse_list(MARKERS).unwrap();
    let dt = 1.0 / FPS;
    let mut state: Vec<RobotMarkers> = (0..cars)
        .map(|k| {
            let (mut x, mut y) = (0.0, 0.0);
            while !clear(g, x, y, 0.12) {
                x = rng.random_range(0.2..1.65);
                y = rng.random_range(0.2..1.25);
            }
            RobotMarkers {
                x_m: x,
                y_m: y,
                heading_rad: rng.random_range(-3.1..3.1),
                v_m_s: rng.random_range(0.2..0.5),
                omega_rad_s: 0.0,
                front: pairs[k].front.rgb,
                rear: pairs[k].rear.rgb,
                digit: None,
            }
        })
        .collect();
    let mut out = Vec::with_capacity(frames);
    for _ in 0..frames {
        out.push(state.clone());
        for r in &mut state {
            let ahead = (
                r.x_m + 0.12 * r.heading_rad.cos(),
                r.y_m + 0.12 * r.heading_rad.sin(),
            );
            r.omega_rad_s = if clear(g, ahead.0, ahead.1, 0.07) {
                (r.omega_rad_s + rng.random_range(-0.6..0.6)).clamp(-1.5, 1.5)
            } else {
                3.0
            };
            let th = r.heading_rad + r.omega_rad_s * dt / 2.0;
            let (nx, ny) = (
                r.x_m + r.v_m_s * dt * th.cos(),
                r.y_m + r.v_m_s * dt * th.sin(),
            );
            if clear(g, nx, ny, 0.05) {
                (r.x_m, r.y_m) = (nx, ny);
            }
            r.heading_rad += r.omega_rad_s * dt;
        }
    }
    out
}

/// A rendered sequence of `frames` frames of `cars` cars (at most 3), through a camera
/// tilted 3 degrees with an undistorted lens.
pub fn sequence(seed: u64, cars: usize, frames: usize, distractors: bool) -> Sequence {
    let d = if distractors {
        Distractors::OnPath
    } else {
        Distractors::None
    };
    sequence_through(seed, cars, frames, d, View::tilted(3.0), false)
}

/// Look-alikes in a sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distractors {
    None,
    /// A light of car 0's front colour on its path half-way (it drives over it), a
    /// sticker of its rear colour and an orange one beside it.
    OnPath,
    /// Lights and stickers of every car's colours 6-9 cm beside its path, every 30
    /// frames of it.
    Beside,
}

/// The same through the camera `view`, with each car's id digit lit on its LED matrix
/// when `digits`.
pub fn sequence_through(
    seed: u64,
    cars: usize,
    frames: usize,
    distractors: Distractors,
    view: View,
    digits: bool,
) -> Sequence {
    let mut rng = Rng::seed_from_u64(seed);
    let grid = arena(&mut rng);
    let mut poses = trajectories(&grid, cars, frames, &mut rng);
    if digits {
        for frame in &mut poses {
            for (k, r) in frame.iter_mut().enumerate() {
                r.digit = Some(k as u8);
            }
        }
    }
    let params = RenderParams {
        floor_seed: seed,
        ..RenderParams::default()
    };
    let (w, h) = (37.0 * CELL_M, 29.0 * CELL_M);
    let camera = CameraModel::overhead(w, h, (640, 480), view, params).unwrap();
    let markers = MarkerPair::parse_list(MARKERS).unwrap()[..cars].to_vec();
    let mut ds = Vec::new();
    if distractors == Distractors::Beside {
        for (k, m) in markers.iter().enumerate() {
            for (j, frame) in poses.iter().enumerate().step_by(30).skip(1) {
                let r = &frame[k];
                let side = r.heading_rad + std::f64::consts::FRAC_PI_2;
                let d = if j % 60 == 0 { 0.06 } else { -0.09 };
                ds.push(Distractor {
                    x_m: r.x_m + d * side.cos(),
                    y_m: r.y_m + d * side.sin(),
                    radius_m: if j % 60 == 0 { 0.006 } else { 0.012 },
                    rgb: if j % 60 == 0 { m.front.rgb } else { m.rear.rgb },
                    glow: j % 60 == 0,
                });
            }
        }
    }
    if distractors == Distractors::OnPath {
        // On car 0's path half-way, a light of its front colour (the car drives over it);
        // beside the path a sticker of its rear colour and an orange one (the hue next
        // to red).
        let mid = &poses[frames / 2][0];
        let side = mid.heading_rad + std::f64::consts::FRAC_PI_2;
        let at = |d: f64, along: f64| {
            (
                mid.x_m + d * side.cos() + along * mid.heading_rad.cos(),
                mid.y_m + d * side.sin() + along * mid.heading_rad.sin(),
            )
        };
        let (a, b, c) = (at(0.0, 0.0), at(-0.05, 0.08), at(0.05, -0.10));
        ds = vec![
            Distractor {
                x_m: a.0,
                y_m: a.1,
                radius_m: 0.006,
                rgb: markers[0].front.rgb,
                glow: true,
            },
            Distractor {
                x_m: b.0,
                y_m: b.1,
                radius_m: 0.012,
                rgb: markers[0].rear.rgb,
                glow: false,
            },
            Distractor {
                x_m: c.0,
                y_m: c.1,
                radius_m: 0.012,
                rgb: [255, 110, 0],
                glow: false,
            },
        ];
    }
    let empty = CameraScene {
        grid: &grid,
        cell_size_m: CELL_M,
        robots: vec![],
        distractors: vec![],
    };
    let renderer = FrameRenderer::new(&empty, &camera);
    let mut noise = Rng::seed_from_u64(seed ^ 0x5EED);
    let mut frames_out = Vec::with_capacity(frames);
    let mut truth = Vec::with_capacity(frames);
    let mut truth_m = Vec::with_capacity(frames);
    for robots in &poses {
        let scene = CameraScene {
            grid: &grid,
            cell_size_m: CELL_M,
            robots: robots.clone(),
            distractors: ds.clone(),
        };
        frames_out.push(renderer.render(&scene, &mut noise));
        truth.push(robots.iter().map(|r| camera.led_pixels(r)).collect());
        truth_m.push(robots.iter().map(|r| (r.x_m, r.y_m)).collect());
    }
    Sequence {
        frames: frames_out,
        t_s: (0..truth.len()).map(|i| i as f64 / FPS).collect(),
        truth,
        truth_m,
        camera,
        grid,
        markers,
    }
}

/// The difference of two angles in (-pi, pi].
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}
