//! Camera tracking of the cars' marker LEDs (seed sec. 4.2-4.3, Table 2), camera
//! calibration, maps from photos of the arena, frame sources and a ceiling-camera
//! renderer for tests and the emulator.
//!
//! - [`Image`]: RGB8 frames, PNG/JPEG in, PNG out.
//! - [`hsv`]: HSV conversion, the marker histograms and the Bhattacharyya distance (Eq. 7).
//! - [`seed_tracker`]: the seed's tracker, an FPA search per marker per frame (Table 2).
//! - [`blob`]: colour-blob detection (threshold + connected components) by [`colour`] name.
//! - [`Tracker`]: both together, cars of two LEDs (front, rear): pose and a lost flag.
//! - [`Calibration`]: a [`Lens`] (distortion, pose over the floor) fitted to known floor
//!   points, and the marker LEDs' height: pixels to metres in the LEDs' plane.
//! - [`map_from_image`]: a Moving AI grid from a photo of the arena (seed sec. 4.2).
//! - [`FrameSource`]: `dir:PATH`, `pipe:COMMAND` and `http://` MJPEG frame streams.
//! - [`render_frame`]: what a ceiling camera would see of a scene, deterministic by seed.
//!
//! Every choice the seed leaves open is listed under "Camera tracking" in
//! docs/algorithms.md.

pub mod blob;
pub mod calib;
pub mod camera_model;
pub mod colour;
pub mod frames;
mod gate;
pub mod homography;
pub mod hsv;
pub mod image;
pub mod lens;
pub mod lens_fit;
pub mod mapimg;
pub mod mjpeg;
mod pairing;
pub mod rawsize;
pub mod render;
mod render_fx;
pub mod scene;
pub mod seed_tracker;
pub mod tracker;

pub use calib::{Calibration, Homography};
pub use camera_model::{CameraModel, View};
pub use colour::{Colour, MarkerPair};
pub use frames::{CapturedFrame, DirSource, FrameSource, PipeSource, open_source};
pub use image::Image;
pub use lens::Lens;
pub use mapimg::{MapFromImage, map_from_image};
pub use mjpeg::HttpSource;
pub use render::{
    CameraScene, Distractor, FrameRenderer, RenderParams, RobotMarkers, render_frame,
};
pub use seed_tracker::{SeedTracker, TrackParams};
pub use tracker::{TrackedCar, Tracker, TrackerParams};

use std::path::{Path, PathBuf};

/// What can go wrong in this module; every variant names its input.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    #[error("{0}")]
    Decode(String),
    #[error("{0}")]
    Invalid(String),
    #[error("frame source: {0}")]
    Source(String),
}

impl VisionError {
    pub(crate) fn io(path: &Path, e: std::io::Error) -> VisionError {
        VisionError::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}
