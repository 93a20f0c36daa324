//! A ceiling camera's view of the arena: the map's floor (free cells light, obstacle
//! cells dark) with texture and uneven light, the cars' bodies and their two LEDs (with
//! glow, and motion blur over the exposure), optional distractor blobs, and sensor noise.
//! Seen through a [`CameraModel`]'s lens (tilt, distortion), with the LEDs and the car
//! bodies at their own heights above the floor, so they stand off the floor as a real
//! camera sees them. A pure function of the scene, the camera and the generator: the same
//! inputs give the same frame. The emulator uses it to stand in for a camera; the tests
//! use it to measure the tracker against known truth.

use super::Image;
use super::camera_model::{CameraModel, PixelBox};
use super::render_fx::{Light, noise4, texture};
use super::scene::led_positions;
pub use super::scene::{CameraScene, Distractor, RenderParams, RobotMarkers};
use crate::Rng;
use crate::grid::Cell;
use nalgebra::Vector3;
use rand::SeedableRng;

/// Paints one pixel given its coordinates, its point on the plane painted (metres) and
/// its RGB.
type Painter<'a> = dyn FnMut(u32, u32, (f64, f64), &mut [f32]) + 'a;

const FREE: [f64; 3] = [200.0, 195.0, 182.0];
const BLOCKED: [f64; 3] = [38.0, 40.0, 48.0];
const OUTSIDE: [f64; 3] = [95.0, 88.0, 80.0];
const BODY: [f64; 3] = [55.0, 55.0, 62.0];

/// The micro:bit's LED matrix: red dots 4 mm apart (about its 2 cm square), each lit
/// like a small LED, 3 cm above the floor, centred on the car.
const MATRIX_RGB: [u8; 3] = [255, 24, 16];
const MATRIX_PITCH_M: f64 = 0.004;
const MATRIX_SIGMA_M: f64 = 0.0012;
const MATRIX_HEIGHT_M: f64 = 0.03;

/// Whether dot (row, col) of a 5 x 5 digit is lit (digits drawn for this renderer, one
/// row a line, `#` lit).
fn digit_lit(d: u8, row: usize, col: usize) -> bool {
    const GLYPHS: [[&str; 5]; 10] = [
        [".##..", "#..#.", "#..#.", "#..#.", ".##.."],
        ["..#..", ".##..", "..#..", "..#..", ".###."],
        ["###..", "...#.", ".##..", "#....", "####."],
        ["####.", "...#.", "..#..", "#..#.", ".##.."],
        ["..##.", ".#.#.", "#..#.", "#####", "...#."],
        ["#####", "#....", "####.", "....#", "####."],
        ["...#.", "..#..", ".###.", "#...#", ".###."],
        ["#####", "...#.", "..#..", ".#...", "#...."],
        [".###.", "#...#", ".###.", "#...#", ".###."],
        [".###.", "#...#", ".###.", "..#..", ".#..."],
    ];
    GLYPHS[d as usize % 10][row].as_bytes()[col] == b'#'
}

/// Dot (row, col) of a car's LED matrix on its plane, metres.
fn matrix_dot(r: &RobotMarkers, row: usize, col: usize) -> (f64, f64) {
    let (c, s) = (r.heading_rad.cos(), r.heading_rad.sin());
    let (along, across) = (
        (2.0 - row as f64) * MATRIX_PITCH_M,
        (col as f64 - 2.0) * MATRIX_PITCH_M,
    );
    (
        r.x_m + along * c - across * s,
        r.y_m + along * s + across * c,
    )
}

/// The car's poses sampled over the exposure (one when still or with no exposure).
fn exposure_poses(r: &RobotMarkers, exposure_s: f64) -> Vec<RobotMarkers> {
    let moving = r.v_m_s.abs() > 0.0 || r.omega_rad_s.abs() > 0.0;
    let k = if exposure_s > 0.0 && moving { 9 } else { 1 };
    (0..k)
        .map(|i| {
            let dt = if k == 1 {
                0.0
            } else {
                (i as f64 / (k - 1) as f64 - 0.5) * exposure_s
            };
            let th = r.heading_rad + r.omega_rad_s * dt / 2.0;
            RobotMarkers {
                x_m: r.x_m + r.v_m_s * dt * th.cos(),
                y_m: r.y_m + r.v_m_s * dt * th.sin(),
                heading_rad: r.heading_rad + r.omega_rad_s * dt,
                ..*r
            }
        })
        .collect()
}

/// Render one frame (see the module doc). Sensor noise draws from `rng`; everything
/// else is fixed by the scene and the camera. For a sequence over one map, a
/// [`FrameRenderer`] draws the static floor once.
pub fn render_frame(scene: &CameraScene, camera: &CameraModel, rng: &mut Rng) -> Image {
    FrameRenderer::new(scene, camera).render(scene, rng)
}

/// A camera over one map: the lit, textured floor is drawn once, each frame adds the
/// cars, the distractors and the noise.
pub struct FrameRenderer {
    camera: CameraModel,
    /// Per pixel, the world direction of its ray through the lens (undistorted once).
    rays: Vec<Vector3<f64>>,
    light: Light,
    floor: Vec<f32>,
    map: (usize, usize),
}

impl FrameRenderer {
    /// The floor of `scene`'s map (its cars and distractors are not drawn yet).
    pub fn new(scene: &CameraScene, camera: &CameraModel) -> FrameRenderer {
        let p = &camera.params;
        let (w, h) = camera.size();
        let light = Light::new(p.light_falloff, &mut Rng::seed_from_u64(p.floor_seed));
        let lens = camera.lens();
        let mut rays = Vec::with_capacity(w as usize * h as usize);
        for y in 0..h {
            for x in 0..w {
                rays.push(lens.ray((x as f64 + 0.5, y as f64 + 0.5)));
            }
        }
        let mut floor = vec![0f32; w as usize * h as usize * 3];
        let (map_w, map_h) = (
            scene.grid.width() as f64 * scene.cell_size_m,
            scene.grid.height() as f64 * scene.cell_size_m,
        );
        for y in 0..h {
            for x in 0..w {
                let (mx, my) = lens
                    .meet(rays[y as usize * w as usize + x as usize], 0.0)
                    .unwrap_or((-1.0, -1.0));
                let base = if mx >= 0.0 && my >= 0.0 && mx < map_w && my < map_h {
                    let c = Cell::new(
                        (mx / scene.cell_size_m) as i32,
                        (my / scene.cell_size_m) as i32,
                    );
                    if scene.grid.is_blocked(c) {
                        BLOCKED
                    } else {
                        FREE
                    }
                } else {
                    OUTSIDE
                };
                let u = (x as f64 + 0.5) / w as f64;
                let v = (y as f64 + 0.5) / h as f64;
                let f = texture(p.floor_seed, mx, my, p.texture_amp) * light.at(u, v);
                let i = (y as usize * w as usize + x as usize) * 3;
                for ch in 0..3 {
                    floor[i + ch] = (base[ch] * f) as f32;
                }
            }
        }
        FrameRenderer {
            camera: camera.clone(),
            rays,
            light,
            floor,
            map: (scene.grid.width(), scene.grid.height()),
        }
    }

    /// One frame of `scene`, whose map must be the one this renderer was made for.
    pub fn render(&self, scene: &CameraScene, rng: &mut Rng) -> Image {
        assert_eq!(
            self.map,
            (scene.grid.width(), scene.grid.height()),
            "a FrameRenderer draws the map it was made for"
        );
        let camera = &self.camera;
        let p = &camera.params;
        let (w, h) = camera.size();
        let light = self.light;
        let mut px = self.floor.clone();
        let lit = |x: u32, y: u32| {
            light.at((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64) as f32
        };
        let lens = camera.lens();
        let rays = &self.rays;
        // The point of the plane `z` above the floor that pixel (x, y) sees.
        let metre_at = |x: u32, y: u32, z: f64| {
            lens.meet(rays[y as usize * w as usize + x as usize], z)
                .unwrap_or((f64::NAN, f64::NAN))
        };
        let mut paint = |bx: PixelBox, z: f64, f: &mut Painter| {
            for y in bx.1..bx.3 {
                for x in bx.0..bx.2 {
                    let i = (y as usize * w as usize + x as usize) * 3;
                    f(x, y, metre_at(x, y, z), &mut px[i..i + 3]);
                }
            }
        };
        // Stickers on the floor are lit like the floor; glowing distractors come with LEDs.
        for d in scene.distractors.iter().filter(|d| !d.glow) {
            let bx = camera.pixel_box(d.x_m, d.y_m, d.radius_m, 0.0);
            paint(bx, 0.0, &mut |x, y, (mx, my), out| {
                if (mx - d.x_m).powi(2) + (my - d.y_m).powi(2) <= d.radius_m.powi(2) {
                    let l = lit(x, y);
                    for (o, c) in out.iter_mut().zip(d.rgb) {
                        *o = c as f32 * 0.85 * l;
                    }
                }
            });
        }
        let poses: Vec<Vec<RobotMarkers>> = scene
            .robots
            .iter()
            .map(|r| exposure_poses(r, p.exposure_s))
            .collect();
        // Bodies: the fraction of the exposure each pixel is covered.
        for sub in &poses {
            let r = &sub[sub.len() / 2];
            let reach = p.body_length_m.hypot(p.body_width_m) / 2.0 + r.v_m_s.abs() * p.exposure_s;
            let bx = camera.pixel_box(r.x_m, r.y_m, reach, p.body_height_m);
            paint(bx, p.body_height_m, &mut |x, y, (mx, my), out| {
                let cover = sub
                    .iter()
                    .filter(|s| {
                        let (dx, dy) = (mx - s.x_m, my - s.y_m);
                        let (c, sn) = (s.heading_rad.cos(), s.heading_rad.sin());
                        (dx * c + dy * sn).abs() <= p.body_length_m / 2.0
                            && (-dx * sn + dy * c).abs() <= p.body_width_m / 2.0
                    })
                    .count() as f32
                    / sub.len() as f32;
                if cover > 0.0 {
                    let l = lit(x, y);
                    for ch in 0..3 {
                        out[ch] = out[ch] * (1.0 - cover) + BODY[ch] as f32 * l * cover;
                    }
                }
            });
        }
        // Emitters: the LEDs (blurred over the exposure) and glowing distractors add light.
        let mut glow = |centres: &[(f64, f64)], rgb: [u8; 3], sigma_m: f64, z: f64| {
            let c = centres[centres.len() / 2];
            let first = centres[0];
            let last = centres[centres.len() - 1];
            let reach = 4.0 * sigma_m + (first.0 - last.0).hypot(first.1 - last.1);
            let two_s2 = 2.0 * sigma_m * sigma_m;
            paint(
                camera.pixel_box(c.0, c.1, reach, z),
                z,
                &mut |_, _, (mx, my), out| {
                    let i: f64 = centres
                        .iter()
                        .map(|q| (-((mx - q.0).powi(2) + (my - q.1).powi(2)) / two_s2).exp())
                        .sum::<f64>()
                        / centres.len() as f64;
                    if i > 1e-4 {
                        for ch in 0..3 {
                            // The colour, plus a white core where the sensor saturates.
                            out[ch] +=
                                (p.led_gain * i * rgb[ch] as f64 + 255.0 * i.powi(3) * 0.6) as f32;
                        }
                    }
                },
            );
        };
        for sub in &poses {
            let leds: Vec<[(f64, f64); 2]> = sub.iter().map(|s| led_positions(s, p)).collect();
            let r = &sub[0];
            let front: Vec<_> = leds.iter().map(|l| l[0]).collect();
            let rear: Vec<_> = leds.iter().map(|l| l[1]).collect();
            glow(&front, r.front, p.led_sigma_m, p.led_height_m);
            glow(&rear, r.rear, p.led_sigma_m, p.led_height_m);
            if let Some(d) = r.digit {
                for dot in 0..25 {
                    if !digit_lit(d, dot / 5, dot % 5) {
                        continue;
                    }
                    let at: Vec<_> = sub
                        .iter()
                        .map(|s| matrix_dot(s, dot / 5, dot % 5))
                        .collect();
                    glow(&at, MATRIX_RGB, MATRIX_SIGMA_M, MATRIX_HEIGHT_M);
                }
            }
        }
        for d in scene.distractors.iter().filter(|d| d.glow) {
            // A glowing distractor is an LED-like light whose glow radius is its radius,
            // as high as the LEDs.
            glow(
                &[(d.x_m, d.y_m)],
                d.rgb,
                d.radius_m.max(p.led_sigma_m),
                p.led_height_m,
            );
        }
        let sigma = p.noise_sigma as f32;
        let mut data = Vec::with_capacity(px.len());
        for chunk in px.chunks(4) {
            let n = if sigma > 0.0 { noise4(rng) } else { [0.0; 4] };
            for (v, n) in chunk.iter().zip(n) {
                data.push((v + sigma * n).round().clamp(0.0, 255.0) as u8);
            }
        }
        Image::from_raw(w, h, data).expect("a buffer of the camera's size")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::vision::View;
    use crate::vision::blob::{Rect, detect};
    use crate::vision::hsv::rgb_to_hsv;

    fn scene(grid: &Grid) -> CameraScene<'_> {
        CameraScene {
            grid,
            cell_size_m: 0.05,
            robots: vec![RobotMarkers {
                x_m: 0.5,
                y_m: 0.4,
                heading_rad: 0.3,
                v_m_s: 0.0,
                omega_rad_s: 0.0,
                front: [255, 20, 20],
                rear: [20, 255, 40],
                digit: None,
            }],
            distractors: vec![],
        }
    }

    #[test]
    fn leds_show_their_colours_where_the_camera_puts_them() {
        let grid = Grid::new(20, 16);
        let cam =
            CameraModel::overhead(1.0, 0.8, (320, 240), View::phone(), RenderParams::default())
                .unwrap();
        let s = scene(&grid);
        let im = render_frame(&s, &cam, &mut Rng::seed_from_u64(1));
        // The cores saturate toward white; the halo carries the hue, centred on the LED.
        let cs = ["red", "green"].map(|n| crate::vision::Colour::by_name(n).unwrap());
        let blobs = detect(&im, &cs, Rect::full(&im), 4);
        assert_eq!(blobs.len(), 2, "{blobs:?}");
        for (k, truth) in cam.led_pixels(&s.robots[0]).iter().enumerate() {
            let b = blobs.iter().find(|b| b.colour == k).unwrap();
            let err = (b.cx - truth.0).hypot(b.cy - truth.1);
            assert!(
                err < 0.5,
                "LED {k}: blob at ({}, {}), truth {truth:?}",
                b.cx,
                b.cy
            );
        }
        // The floor far from the car is unsaturated.
        let (_, s0, v0) = rgb_to_hsv(im.pixel(20, 20));
        assert!(s0 < 0.3 && v0 > 0.2, "{s0} {v0}");
    }

    #[test]
    fn obstacle_cells_are_dark_and_frames_are_deterministic() {
        let mut grid = Grid::new(20, 16);
        grid.set_blocked(Cell::new(3, 3), true);
        let cam =
            CameraModel::overhead(1.0, 0.8, (200, 160), View::down(), RenderParams::default())
                .unwrap();
        let s = scene(&grid);
        let a = render_frame(&s, &cam, &mut Rng::seed_from_u64(5));
        let b = render_frame(&s, &cam, &mut Rng::seed_from_u64(5));
        assert_eq!(a, b);
        let c = render_frame(&s, &cam, &mut Rng::seed_from_u64(6));
        assert_ne!(a, c, "sensor noise follows the generator");
        let dark = cam.to_pixels((3.5 * 0.05, 3.5 * 0.05));
        let light = cam.to_pixels((6.5 * 0.05, 3.5 * 0.05));
        let v = |p: (f64, f64)| rgb_to_hsv(a.pixel(p.0 as u32, p.1 as u32)).2;
        assert!(v(dark) < 0.3 && v(light) > 0.5, "{} {}", v(dark), v(light));
    }

    #[test]
    fn motion_blur_smears_a_moving_led() {
        let grid = Grid::new(20, 16);
        let params = RenderParams {
            noise_sigma: 0.0,
            exposure_s: 0.1,
            ..RenderParams::default()
        };
        let cam = CameraModel::overhead(1.0, 0.8, (320, 240), View::down(), params).unwrap();
        let mut s = scene(&grid);
        let still = render_frame(&s, &cam, &mut Rng::seed_from_u64(1));
        s.robots[0].v_m_s = 0.5;
        let moving = render_frame(&s, &cam, &mut Rng::seed_from_u64(1));
        let [f, _] = cam.led_pixels(&s.robots[0]);
        let peak = |im: &Image| im.pixel(f.0 as u32, f.1 as u32)[0];
        assert!(
            peak(&moving) < peak(&still),
            "{} {}",
            peak(&moving),
            peak(&still)
        );
        // 0.5 m/s x 0.1 s = 5 cm: light reaches 2 cm ahead along the heading.
        let ahead = cam.at_height(
            (
                s.robots[0].x_m + 0.05 * 0.3f64.cos(),
                s.robots[0].y_m + 0.05 * 0.3f64.sin(),
            ),
            cam.params.led_height_m,
        );
        let r = |im: &Image| im.pixel(ahead.0 as u32, ahead.1 as u32)[0];
        assert!(r(&moving) > r(&still) + 20, "{} {}", r(&moving), r(&still));
    }
}
