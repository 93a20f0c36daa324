//! What a rendered camera frame shows, without how it is drawn: each car's pose and LED
//! colours, the look of the frames, and where a car's LEDs are. The renderer and the
//! camera model both read it.

use crate::grid::Grid;

/// A car as the camera sees it: its pose (world frame, metres; the middle of the
/// exposure), its speeds (for motion blur) and its LEDs' colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotMarkers {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    /// Forward speed, m/s.
    pub v_m_s: f64,
    /// Turn rate, rad/s.
    pub omega_rad_s: f64,
    pub front: [u8; 3],
    pub rear: [u8; 3],
    /// The digit the car's micro:bit shows in red on its 5 x 5 LED matrix (its id,
    /// before a run), or `None` with the matrix dark.
    pub digit: Option<u8>,
}

/// A coloured disc on the floor that is not a marker: a sticker, or with `glow` a light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distractor {
    pub x_m: f64,
    pub y_m: f64,
    pub radius_m: f64,
    pub rgb: [u8; 3],
    pub glow: bool,
}

/// What is in front of the camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraScene<'a> {
    pub grid: &'a Grid,
    pub cell_size_m: f64,
    pub robots: Vec<RobotMarkers>,
    pub distractors: Vec<Distractor>,
}

/// The camera's look; every effect can be switched off with 0.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderParams {
    /// Sensor noise, standard deviation in 8-bit levels. Default 6.
    pub noise_sigma: f64,
    /// Exposure time for motion blur, s. Default 1/60.
    pub exposure_s: f64,
    /// Relative light loss from the brightest spot to the far corners. Default 0.35.
    pub light_falloff: f64,
    /// Relative amplitude of the floor texture. Default 0.12.
    pub texture_amp: f64,
    /// Seed of the floor texture and the light field (fixed for a scene, unlike noise).
    pub floor_seed: u64,
    /// Distance between the front and the rear LED, m. Default 0.06.
    pub led_spacing_m: f64,
    /// Glow radius (Gaussian sigma) of an LED on the floor plane, m. Default 0.006.
    pub led_sigma_m: f64,
    /// LED brightness (1 = its colour at full scale in the centre). Default 1.6.
    pub led_gain: f64,
    /// Car body, m. Defaults 0.10 x 0.08 (a Tiny:bit).
    pub body_length_m: f64,
    pub body_width_m: f64,
    /// Height of the LEDs above the floor, m. Default 0.04 (a Tiny:bit's RGB lights).
    pub led_height_m: f64,
    /// Height of the car body's top, m. Default 0.035.
    pub body_height_m: f64,
}

impl Default for RenderParams {
    fn default() -> Self {
        RenderParams {
            noise_sigma: 6.0,
            exposure_s: 1.0 / 60.0,
            light_falloff: 0.35,
            texture_amp: 0.12,
            floor_seed: 1,
            led_spacing_m: 0.06,
            led_sigma_m: 0.006,
            led_gain: 1.6,
            body_length_m: 0.10,
            body_width_m: 0.08,
            led_height_m: 0.04,
            body_height_m: 0.035,
        }
    }
}

/// The front and rear LED positions of a car, metres.
pub(crate) fn led_positions(r: &RobotMarkers, p: &RenderParams) -> [(f64, f64); 2] {
    let (c, s) = (r.heading_rad.cos(), r.heading_rad.sin());
    let h = p.led_spacing_m / 2.0;
    [
        (r.x_m + h * c, r.y_m + h * s),
        (r.x_m - h * c, r.y_m - h * s),
    ]
}
