//! Measuring the real rig (`amrlab rig`): the camera's delay ([`latency`]) and each
//! car's drive train ([`identify`]), through the same relay and camera a run uses.
//!
//! A [`Rig`] holds the link to the relay, a live camera and the marker tracker, on one
//! clock: world time (s) against `amrlab emulate --lockstep`, whose frames are stamped
//! with the world time they were written at; otherwise seconds since the rig opened,
//! each frame stamped when it arrived (a pipe's or a stream's last byte; a live
//! directory's `wall_us`). Poses never come from the relay: the rig reads the camera
//! itself.

pub mod fit;
pub mod identify;
pub mod latency;

use std::time::{Duration, Instant};

use super::camera::live::{self, FrameIndex};
use super::camera::newest::NewestFrame;
use super::camera::{FramesSpec, TrackingSpec};
use super::microbit::{MicrobitBackend, MicrobitOptions};
use super::protocol::Rgb;
use crate::robot::PoseSource;
use crate::robot::{Backend, BackendError, MotorCommand, Observation, Pose};
use crate::vision::{
    Calibration, HttpSource, Image, MarkerPair, PipeSource, TrackedCar, Tracker, TrackerParams,
};

/// What a rig measurement could not do; the message says what to check.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The relay link failed (a failed run).
    #[error("{0}")]
    Link(#[from] BackendError),
    /// The camera or what it shows failed.
    #[error("camera: {0}")]
    Camera(String),
}

/// A frame on the rig's clock.
pub struct RigFrame {
    /// Arrival, s (world time in lockstep).
    pub t_s: f64,
    pub image: Image,
}

/// Where the rig's frames come from.
enum Feed {
    /// A live directory (`amrlab emulate --camera-dir`).
    Live(FrameIndex),
    /// A pipe or an MJPEG stream: its newest frames.
    Stream(NewestFrame),
}

/// The rig takes no poses from the relay (a camera host's `T` needs only its ack).
struct CameraOnly;

impl PoseSource for CameraOnly {
    fn poses(&mut self) -> Result<Observation, BackendError> {
        Err(BackendError::Other(
            "the rig reads the camera itself".into(),
        ))
    }
}

/// The relay, the camera and the tracker of one measurement.
pub struct Rig {
    backend: MicrobitBackend,
    feed: Feed,
    calibration: Calibration,
    markers: Vec<MarkerPair>,
    tracker: Tracker,
    lockstep: bool,
    /// Lockstep: world time advanced so far, s.
    world_s: f64,
    epoch: Instant,
}

/// How long to wait for a camera's first frame, s of the rig's clock.
pub const FIRST_FRAME_S: f64 = 5.0;

impl Rig {
    /// Open the relay (`link`) and the camera (`frames`: a live `dir:`, `pipe:` or
    /// `http://`) for cars lit in `markers` (car k's pair k).
    pub fn open(
        link: MicrobitOptions,
        frames: &str,
        calibration: Calibration,
        markers: Vec<MarkerPair>,
    ) -> Result<Rig, RigError> {
        let feed = open_feed(frames, &calibration)?;
        let lockstep = link.lockstep;
        let backend = MicrobitBackend::open(link)?.with_pose_source(Box::new(CameraOnly));
        let tracker = new_tracker(&markers, &calibration)?;
        let mut rig = Rig {
            backend,
            feed,
            calibration,
            markers,
            tracker,
            lockstep,
            world_s: 0.0,
            epoch: Instant::now(),
        };
        for k in 0..rig.markers.len() {
            rig.light(k, false)?;
        }
        Ok(rig)
    }

    pub fn cars(&self) -> usize {
        self.markers.len()
    }

    pub fn markers(&self) -> &[MarkerPair] {
        &self.markers
    }

    pub fn lockstep(&self) -> bool {
        self.lockstep
    }

    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// The rig's clock, s.
    pub fn now(&self) -> f64 {
        if self.lockstep {
            self.world_s
        } else {
            self.epoch.elapsed().as_secs_f64()
        }
    }

    /// Light car `k`'s markers: its own pair, or the pair swapped (`swapped`, the
    /// latency's flash).
    pub fn light(&mut self, k: usize, swapped: bool) -> Result<(), RigError> {
        let m = self.markers[k];
        let rgb = |c: [u8; 3]| Rgb::new(c[0], c[1], c[2]);
        let (front, rear) = if swapped {
            (m.rear.rgb, m.front.rgb)
        } else {
            (m.front.rgb, m.rear.rgb)
        };
        self.backend.set_markers(k as u8, rgb(front), rgb(rear))?;
        Ok(())
    }

    /// Hold car `k`'s wheel commands (the relay refreshes them until changed).
    pub fn drive(&mut self, k: usize, left: i16, right: i16) -> Result<(), RigError> {
        let c = MotorCommand {
            robot: k as u8,
            left,
            right,
        };
        self.backend.command(&[c])?;
        Ok(())
    }

    /// Put the cars at `poses` (the emulator does; a real relay refuses, and the cars
    /// stay where they were put by hand: `false`).
    pub fn place(&mut self, poses: &[Pose]) -> Result<bool, RigError> {
        match self.backend.place(poses) {
            Ok(()) => {
                self.tracker = new_tracker(&self.markers, &self.calibration)?;
                Ok(true)
            }
            Err(e @ BackendError::LinkLost(_)) => Err(e.into()),
            Err(_) => Ok(false),
        }
    }

    /// Let `dt_s` pass (in lockstep in steps of at most `step_s`), and the frames that
    /// came meanwhile, oldest first.
    pub fn wait(&mut self, dt_s: f64, step_s: f64) -> Result<Vec<RigFrame>, RigError> {
        self.pass(dt_s, step_s, true)
    }

    /// Let `dt_s` pass as [`Rig::wait`] does, the frames that came meanwhile unread.
    pub fn wait_unseen(&mut self, dt_s: f64, step_s: f64) -> Result<(), RigError> {
        self.pass(dt_s, step_s, false).map(|_| ())
    }

    fn pass(&mut self, dt_s: f64, step_s: f64, read: bool) -> Result<Vec<RigFrame>, RigError> {
        let mut out = Vec::new();
        let mut left = dt_s;
        while left > 1e-9 {
            let dt = if self.lockstep {
                left.min(step_s)
            } else {
                left
            };
            self.backend.advance(dt)?;
            if self.lockstep {
                self.world_s += dt;
            }
            left -= dt;
            out.extend(self.fresh(read)?);
        }
        Ok(out)
    }

    /// The frames that arrived since the last look (none when not `read`: skipped).
    fn fresh(&mut self, read: bool) -> Result<Vec<RigFrame>, RigError> {
        let lockstep = self.lockstep;
        let epoch = self.epoch;
        match &mut self.feed {
            Feed::Live(index) => {
                let mut out = Vec::new();
                let entries = index.fresh().map_err(RigError::Camera)?;
                for e in entries.into_iter().filter(|_| read) {
                    let t_s = if lockstep {
                        e.time_us as f64 * 1e-6
                    } else {
                        let age = live::wall_us().saturating_sub(e.wall_us.unwrap_or(0));
                        let at = Instant::now()
                            .checked_sub(Duration::from_micros(age))
                            .unwrap_or(epoch);
                        at.saturating_duration_since(epoch).as_secs_f64()
                    };
                    let image =
                        Image::load(&e.path).map_err(|x| RigError::Camera(x.to_string()))?;
                    out.push(RigFrame { t_s, image });
                }
                Ok(out)
            }
            Feed::Stream(s) => Ok(s
                .take(Duration::ZERO)
                .map_err(RigError::Camera)?
                .into_iter()
                .filter(|_| read)
                .map(|(f, at)| RigFrame {
                    t_s: at.saturating_duration_since(epoch).as_secs_f64(),
                    image: f.image,
                })
                .collect()),
        }
    }

    /// Track one frame: every car, lost or not.
    pub fn track(&mut self, frame: &RigFrame) -> Result<Vec<TrackedCar>, RigError> {
        let c = &self.calibration;
        let got = (frame.image.width(), frame.image.height());
        if got != (c.image_width, c.image_height) {
            return Err(RigError::Camera(format!(
                "link fault: a frame is {}x{}, but the calibration is of a {}x{} camera",
                got.0, got.1, c.image_width, c.image_height
            )));
        }
        Ok(self.tracker.track(&frame.image, frame.t_s))
    }

    /// Forget where the cars were: the next frames acquire them afresh.
    pub fn reacquire(&mut self) -> Result<(), RigError> {
        self.tracker = new_tracker(&self.markers, &self.calibration)?;
        Ok(())
    }

    /// Stop every car.
    pub fn stop(&mut self) {
        self.backend.stop_all();
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        self.backend.stop_all();
    }
}

fn new_tracker(markers: &[MarkerPair], cal: &Calibration) -> Result<Tracker, RigError> {
    Tracker::new(
        markers.to_vec(),
        Some(cal.clone()),
        TrackerParams::default(),
    )
    .map_err(|e| RigError::Camera(format!("markers: {e}")))
}

fn open_feed(frames: &str, cal: &Calibration) -> Result<Feed, RigError> {
    let spec = TrackingSpec {
        source: super::camera::PoseSourceKind::Camera,
        frames: Some(frames.to_string()),
        width: Some(cal.image_width),
        height: Some(cal.image_height),
        ..TrackingSpec::default()
    };
    let cam = |e: crate::vision::VisionError| RigError::Camera(e.to_string());
    match spec.frames_spec() {
        Some(FramesSpec::Dir(d)) if FrameIndex::is_live(&d) => Ok(Feed::Live(FrameIndex::open(&d))),
        Some(FramesSpec::Dir(d)) => Err(RigError::Camera(format!(
            "{} has no frames.csv: the rig needs a live camera (a `pipe:` command, an \
             `http://` stream, or the folder `amrlab emulate --camera-dir` writes), not \
             recorded frames",
            d.display()
        ))),
        Some(FramesSpec::Pipe {
            command,
            width,
            height,
        }) => Ok(Feed::Stream(NewestFrame::spawn(Box::new(
            PipeSource::spawn(&command, width, height).map_err(cam)?,
        )))),
        Some(FramesSpec::Http(url)) => Ok(Feed::Stream(NewestFrame::spawn(Box::new(
            HttpSource::open(&url).map_err(cam)?,
        )))),
        None => Err(RigError::Camera(format!(
            "`{frames}`: expected dir:PATH, pipe:COMMAND or http://HOST:PORT/PATH"
        ))),
    }
}

/// The median of `v` (the mean of the middle two for an even count); `None` when empty.
pub fn median(v: &[f64]) -> Option<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}
