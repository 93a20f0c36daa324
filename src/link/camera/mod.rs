//! The camera as a [`PoseSource`] (`[tracking] source = "camera"`): frames from a
//! `dir:` or `pipe:` source, the marker [`Tracker`] on each, pixels to metres through the
//! [`Calibration`], and each pose predicted forward over the frame's latency.
//!
//! - Time: a live directory ([`live`]) stamps each frame with the world time it shows; a
//!   pipe stamps it when its last byte is read; a recorded directory at `fps`.
//! - Latency (CHOICE, kept simple): the frame's age when it is tracked (0 for a live
//!   directory, whose frames are the world's present in lockstep) plus `[tracking]
//!   latency_ms`. Each car's pose is carried forward over it along the arc its last
//!   commanded wheel speeds give ([`integrate`]); the observation's clock is the capture
//!   time plus the latency.
//! - Lost markers: a lost car keeps its last pose and the frame counts as lost; after
//!   `max_lost_frames` lost frames in a row the run stops with an error naming the car.
//! - Truth: when the live directory has a `truth.csv`, the tracked positions (at capture,
//!   before prediction) are compared with it for [`TrackingStats`], never used to drive.

pub mod live;

use std::path::Path;
use std::time::Instant;

use crate::exec::{FramesSpec, TrackingSpec};
use crate::link::PoseSource;
use crate::robot::kinematics::{DriveParams, integrate};
use crate::robot::{BackendError, MotorCommand, Observation, Pose, TrackingStats};
use crate::vision::{
    Calibration, DirSource, FrameSource, Image, MarkerPair, PipeSource, Tracker, TrackerParams,
};
use live::{FrameIndex, TruthReader};

/// Where the frames come from.
enum Feed {
    /// `amrlab emulate --camera-dir` (or anything writing its format).
    Live(FrameIndex),
    /// A pipe, or a recorded directory played once in name order.
    Stream(Box<dyn FrameSource + Send>),
}

/// The camera pose source of one run.
pub struct CameraPoses {
    feed: Feed,
    opened: Instant,
    markers: Vec<MarkerPair>,
    calibration: Calibration,
    tracker: Tracker,
    drive: DriveParams,
    /// Last commanded (left, right) per robot.
    wheels: Vec<(i16, i16)>,
    latency_s: f64,
    max_lost: u32,
    lost_in_row: u32,
    last: Option<Observation>,
    truth: Option<TruthReader>,
    frames: u64,
    lost_frames: u64,
    error_sum_m: f64,
    error_n: u64,
    error_max_m: f64,
}

fn err(m: String) -> BackendError {
    BackendError::Other(format!("camera: {m}"))
}

impl CameraPoses {
    /// Open the frames and the calibration of a resolved camera `[tracking]` table;
    /// `drive` predicts the poses forward.
    pub fn open(spec: &TrackingSpec, drive: &DriveParams) -> Result<CameraPoses, BackendError> {
        let frames = spec
            .frames_spec()
            .ok_or_else(|| err("[tracking] has no frames".into()))?;
        let cal_path = spec
            .calibration_path()
            .ok_or_else(|| err("[tracking] has no calibration".into()))?;
        let calibration = Calibration::load(&cal_path).map_err(|e| {
            err(format!(
                "{e} (write it with `amrlab calibrate`, or start `amrlab emulate \
                 --camera-dir` first; [tracking] calibration names the file)"
            ))
        })?;
        let (feed, truth) = match &frames {
            FramesSpec::Dir(d) if FrameIndex::is_live(d) => {
                (Feed::Live(FrameIndex::open(d)), TruthReader::open(d))
            }
            FramesSpec::Dir(d) => (Feed::Stream(Box::new(dir_source(d, spec.fps)?)), None),
            FramesSpec::Pipe {
                command,
                width,
                height,
            } => (
                Feed::Stream(Box::new(
                    PipeSource::spawn(command, *width, *height).map_err(|e| err(e.to_string()))?,
                )),
                None,
            ),
        };
        let tracker = new_tracker(&spec.markers, &calibration)?;
        let mut c = CameraPoses {
            feed,
            opened: Instant::now(),
            wheels: vec![(0, 0); spec.markers.len()],
            markers: spec.markers.clone(),
            calibration,
            tracker,
            drive: drive.clone(),
            latency_s: spec.latency_ms * 1e-3,
            max_lost: spec.max_lost_frames.max(1),
            lost_in_row: 0,
            last: None,
            truth,
            frames: 0,
            lost_frames: 0,
            error_sum_m: 0.0,
            error_n: 0,
            error_max_m: 0.0,
        };
        c.forget()?;
        Ok(c)
    }

    /// Drop the last pose and every frame written so far: the next pose comes from a
    /// frame taken after this call.
    fn forget(&mut self) -> Result<(), BackendError> {
        self.last = None;
        self.lost_in_row = 0;
        if let Feed::Live(index) = &mut self.feed {
            index.newest().map_err(err)?;
        }
        Ok(())
    }

    /// The next frame: (index, capture time s, age s, image); `None` when a live
    /// directory has nothing new.
    fn next_frame(&mut self) -> Result<Option<(u64, f64, f64, Image)>, BackendError> {
        match &mut self.feed {
            Feed::Live(index) => {
                let Some(e) = index.newest().map_err(err)? else {
                    return Ok(None);
                };
                let image = Image::load(&e.path).map_err(|x| err(x.to_string()))?;
                Ok(Some((e.index, e.time_us as f64 * 1e-6, 0.0, image)))
            }
            Feed::Stream(s) => {
                let f = s
                    .next_frame()
                    .map_err(|e| err(e.to_string()))?
                    .ok_or_else(|| err("the frame source ended".into()))?;
                let age = (self.opened.elapsed().as_secs_f64() - f.t_s).max(0.0);
                Ok(Some((f.index, f.t_s, age, f.image)))
            }
        }
    }

    /// Track one frame into an observation.
    fn take(
        &mut self,
        index: u64,
        t_s: f64,
        age_s: f64,
        image: &Image,
    ) -> Result<Observation, BackendError> {
        let cars = self.tracker.track(image, t_s);
        self.frames += 1;
        if let Some(k) = cars.iter().position(|c| c.lost) {
            self.lost_frames += 1;
            self.lost_in_row += 1;
            if self.lost_in_row >= self.max_lost {
                let m = self.markers[k];
                return Err(err(format!(
                    "robot {k}'s markers ({} front, {} rear) lost in {} frames in a row \
                     (up to frame {index}); check its LEDs, the light and [tracking] markers",
                    m.front.name, m.rear.name, self.lost_in_row
                )));
            }
        } else {
            self.lost_in_row = 0;
        }
        let mut poses = Vec::with_capacity(cars.len());
        for (k, c) in cars.iter().enumerate() {
            let Some(m) = c.metres else {
                let m = self.markers[k];
                return Err(err(format!(
                    "robot {k} ({} front, {} rear LED) not found in frame {index}",
                    m.front.name, m.rear.name
                )));
            };
            poses.push(Pose {
                x_m: m.x_m,
                y_m: m.y_m,
                heading_rad: m.heading_rad,
            });
        }
        if let Some(truth) = &mut self.truth {
            for (k, x, y) in truth.of_frame(index) {
                if let Some(p) = poses.get(k) {
                    let e = (p.x_m - x).hypot(p.y_m - y);
                    self.error_sum_m += e;
                    self.error_n += 1;
                    self.error_max_m = self.error_max_m.max(e);
                }
            }
        }
        let dt = age_s + self.latency_s;
        if dt > 0.0 {
            for (p, &(l, r)) in poses.iter_mut().zip(&self.wheels) {
                let (v, w) = self
                    .drive
                    .body_velocity(self.drive.wheel_speed_mps(l), self.drive.wheel_speed_mps(r));
                *p = integrate(*p, v, w, dt);
            }
        }
        let obs = Observation {
            time_s: t_s + dt,
            poses,
        };
        self.last = Some(obs.clone());
        Ok(obs)
    }
}

impl PoseSource for CameraPoses {
    fn poses(&mut self) -> Result<Observation, BackendError> {
        match self.next_frame()? {
            Some((index, t_s, age, image)) => self.take(index, t_s, age, &image),
            None => self
                .last
                .clone()
                .ok_or_else(|| err("no frame since the robots were placed".into())),
        }
    }

    fn commanded(&mut self, cmds: &[MotorCommand]) {
        for c in cmds {
            if let Some(w) = self.wheels.get_mut(c.robot as usize) {
                *w = (c.left, c.right);
            }
        }
    }

    fn placed(&mut self) -> Result<(), BackendError> {
        self.wheels.fill((0, 0));
        // The cars were moved: acquire them afresh rather than search where they were.
        self.tracker = new_tracker(&self.markers, &self.calibration)?;
        self.forget()
    }

    fn tracking(&self) -> Option<TrackingStats> {
        let measured = self.error_n > 0;
        Some(TrackingStats {
            frames: self.frames,
            lost_frames: self.lost_frames,
            mean_error_m: measured.then(|| self.error_sum_m / self.error_n as f64),
            max_error_m: measured.then_some(self.error_max_m),
        })
    }
}

fn new_tracker(markers: &[MarkerPair], cal: &Calibration) -> Result<Tracker, BackendError> {
    Tracker::new(
        markers.to_vec(),
        Some(cal.clone()),
        TrackerParams::default(),
    )
    .map_err(|e| err(format!("[tracking] markers: {e}")))
}

fn dir_source(d: &Path, fps: f64) -> Result<DirSource, BackendError> {
    DirSource::new(d, fps).map_err(|e| err(e.to_string()))
}
