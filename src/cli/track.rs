//! `amrlab track`: the camera tracker over recorded or piped frames, offline.

use super::{Failure, bad_input, failed};
use amrlab_engine::vision::mapimg::parse_size;
use amrlab_engine::vision::{
    Calibration, FrameSource, MarkerPair, TrackedCar, Tracker, TrackerParams, VisionError,
    open_source,
};
use clap::ValueEnum;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Clone, Copy, ValueEnum)]
pub enum TrackFormat {
    /// One row per frame and car.
    Csv,
    /// A summary of the whole sequence.
    Json,
}

#[derive(clap::Args)]
pub struct TrackArgs {
    /// A directory of PNG/JPEG frames (name order), `dir:PATH`, or `pipe:COMMAND` (raw
    /// RGB24 frames of --size on the command's stdout).
    #[arg(value_name = "FRAMES")]
    pub frames: String,
    /// Each car's LED colours, front then rear: FRONT,REAR[;FRONT,REAR...]
    /// (red, orange, yellow, green, cyan, blue, magenta, white).
    #[arg(long)]
    pub markers: String,
    /// Calibration TOML (`amrlab calibrate`) for poses in metres.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Output form: CSV rows per frame and car, or a JSON summary.
    #[arg(long, value_enum, default_value_t = TrackFormat::Csv)]
    pub format: TrackFormat,
    /// Frame size WIDTHxHEIGHT of `pipe:` frames (default: the calibration's).
    #[arg(long)]
    pub size: Option<String>,
    /// Frame rate: stamps directory frames, and spaces `pipe:` frames that come faster
    /// (a recorded file piped through `cat`) at least one period apart.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// The seed's tracker only: no blob refinement, no re-acquisition.
    #[arg(long)]
    pub seed_only: bool,
    /// Seed of the FPA's generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(serde::Serialize)]
struct Row {
    frame: u64,
    robot: usize,
    x_px: f64,
    y_px: f64,
    heading_rad: f64,
    x_m: Option<f64>,
    y_m: Option<f64>,
    lost: bool,
}

#[derive(serde::Serialize)]
struct Summary {
    frames: u64,
    robots: usize,
    /// Frames in which at least one car was lost.
    lost_frames: u64,
    lost_frames_per_robot: Vec<u64>,
    /// Times a lost car was found again by the blob detector.
    reacquisitions: u64,
    /// Frames tracked per second of tracking time (decoding excluded).
    frames_per_s: f64,
}

fn vision_input(e: VisionError) -> Failure {
    bad_input(e)
}

pub fn cmd_track(args: &TrackArgs) -> Result<(), Failure> {
    let markers =
        MarkerPair::parse_list(&args.markers).map_err(|e| bad_input(format!("--markers: {e}")))?;
    let calibration = match &args.calibration {
        Some(p) => Some(Calibration::load(p).map_err(vision_input)?),
        None => None,
    };
    let size = match &args.size {
        Some(s) => Some(
            parse_size(s, 16_384, "--size (pixels)")
                .map(|(w, h)| (w as u32, h as u32))
                .map_err(bad_input)?,
        ),
        None => calibration
            .as_ref()
            .map(|c| (c.image_width, c.image_height)),
    };
    if !(args.fps > 0.0 && args.fps.is_finite()) {
        return Err(bad_input(format!(
            "--fps must be positive, found {}",
            args.fps
        )));
    }
    let mut source = open_source(&args.frames, size, args.fps).map_err(vision_input)?;
    let params = TrackerParams {
        seed: args.seed,
        ..if args.seed_only {
            TrackerParams::seed()
        } else {
            TrackerParams::default()
        }
    };
    let robots = markers.len();
    let mut tracker = Tracker::new(markers, calibration.clone(), params).map_err(vision_input)?;
    let stdout = std::io::stdout();
    let mut csv =
        matches!(args.format, TrackFormat::Csv).then(|| csv::Writer::from_writer(stdout.lock()));
    let mut summary = Summary {
        frames: 0,
        robots,
        lost_frames: 0,
        lost_frames_per_robot: vec![0; robots],
        reacquisitions: 0,
        frames_per_s: 0.0,
    };
    let mut busy = Duration::ZERO;
    while let Some(frame) = next(&mut *source)? {
        if let Some(c) = &calibration {
            let got = (frame.image.width(), frame.image.height());
            if got != (c.image_width, c.image_height) {
                return Err(bad_input(format!(
                    "frame {} is {}x{} but the calibration is for {}x{} images: calibrate on a \
                     frame of this camera",
                    frame.index + 1,
                    got.0,
                    got.1,
                    c.image_width,
                    c.image_height
                )));
            }
        }
        let t0 = Instant::now();
        let cars = tracker.track(&frame.image, frame.t_s);
        busy += t0.elapsed();
        summary.frames += 1;
        summary.lost_frames += cars.iter().any(|c| c.lost) as u64;
        for c in &cars {
            summary.lost_frames_per_robot[c.robot] += c.lost as u64;
            summary.reacquisitions += c.reacquired as u64;
        }
        if let Some(w) = &mut csv {
            for c in &cars {
                // Frames count from 1, as the emulator's frames.csv and truth.csv do.
                w.serialize(row(frame.index + 1, c))
                    .map_err(|e| failed(format!("writing CSV: {e}")))?;
            }
        }
    }
    if let Some(mut w) = csv {
        w.flush().map_err(|e| failed(format!("writing CSV: {e}")))?;
        return Ok(());
    }
    summary.frames_per_s = summary.frames as f64 / busy.as_secs_f64().max(1e-9);
    let json = serde_json::to_string_pretty(&summary).map_err(|e| failed(e.to_string()))?;
    writeln!(std::io::stdout(), "{json}").map_err(|e| failed(e.to_string()))
}

/// The next frame; a frame that cannot be read is the user's file (exit 2), a pipe that
/// breaks is a failed run (exit 1).
fn next(
    source: &mut dyn FrameSource,
) -> Result<Option<amrlab_engine::vision::CapturedFrame>, Failure> {
    source.next_frame().map_err(|e| match e {
        VisionError::Source(_) => failed(e),
        other => bad_input(other),
    })
}

fn row(frame: u64, c: &TrackedCar) -> Row {
    Row {
        frame,
        robot: c.robot,
        x_px: c.x_px,
        y_px: c.y_px,
        heading_rad: c.heading_rad,
        x_m: c.metres.map(|m| m.x_m),
        y_m: c.metres.map(|m| m.y_m),
        lost: c.lost,
    }
}
