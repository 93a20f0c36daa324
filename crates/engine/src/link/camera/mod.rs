//! The camera as a [`PoseSource`] (`[tracking] source = "camera"`): frames from a
//! `dir:`, `pipe:` or `http://` source, the marker [`Tracker`] on each, pixels to metres through the
//! [`Calibration`], and each pose predicted forward over the frame's latency.
//!
//! - Time: a live directory ([`live`]) stamps each frame with the world time it shows; a
//!   pipe or an MJPEG stream stamps it when its last byte is read; a recorded directory at `fps`.
//! - Every frame since the last call is tracked, oldest first (at most the newest
//!   [`live::BACKLOG`]), so the tracker follows fast turns when the control loop runs
//!   slower than the camera; the newest gives the pose.
//! - Latency (CHOICE, kept simple): the frame's age (a pipe's frame: since its last byte
//!   arrived, read by a background thread that keeps only the newest frames, so no backlog
//!   builds up; a live directory's in real time: since its `wall_us`, which needs host and
//!   emulator on one machine; 0 in lockstep, whose frames arrive in the world's present,
//!   and for recorded frames) plus `[tracking] latency_ms`, the camera's own delay (what a
//!   frame shows is that much older than its arrival; `amrlab rig latency` measures it
//!   and writes it into the calibration file, read when `[tracking]` names none).
//!   Each call carries each car's last tracked pose forward over both along the arc its
//!   last commanded wheel speeds give ([`integrate`]); the observation's clock is the
//!   frame's arrival stamp plus its age.
//! - Lost markers: a lost car keeps its last pose and the frame counts as lost; after
//!   `max_lost_frames` lost frames in a row the run stops with an error naming the car.
//! - Truth: when the live directory has a `truth.csv`, the tracked positions (at capture,
//!   before prediction) are compared with it for [`TrackingStats`], never used to drive.

pub mod live;
pub(crate) mod newest;
mod spec;

pub use spec::{
    DEFAULT_MARKERS, FramesSpec, PoseSourceKind, REPEATS_FROZEN, TrackingSpec, default_markers,
};

use std::collections::VecDeque;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::robot::PoseSource;
use crate::robot::kinematics::{DriveParams, integrate};
use crate::robot::{BackendError, MotorCommand, Observation, Pose, TrackingStats};
use crate::vision::{
    Calibration, DirSource, FrameSource, HttpSource, Image, MarkerPair, PipeSource, Tracker,
    TrackerParams,
};
use live::{FrameIndex, TruthReader};
use newest::NewestFrame;

/// Where the frames come from.
enum Feed {
    /// `amrlab emulate --camera-dir` (or anything writing its format).
    Live(FrameIndex),
    /// A live pipe or MJPEG stream: its newest frames.
    Stream(NewestFrame),
    /// A recorded directory, played once in name order.
    Recorded(Box<dyn FrameSource + Send>),
}

/// How far back commands are kept beyond the latency, s: a frame can be this late.
const HISTORY_S: f64 = 2.0;

/// Real time: how long `poses` waits for a first frame from a pipe.
const FIRST_FRAME_WAIT: Duration = Duration::from_secs(2);

/// The camera pose source of one run.
pub struct CameraPoses {
    feed: Feed,
    markers: Vec<MarkerPair>,
    calibration: Calibration,
    tracker: Tracker,
    /// Each robot's drive train ([`CameraPoses::with_drives`]), else `drive`.
    drive: DriveParams,
    drives: Vec<DriveParams>,
    /// Per robot, the (left, right) commands of the last [`HISTORY_S`] with the clock
    /// ([`CameraPoses::clock`]) they were given at, oldest first.
    wheels: Vec<VecDeque<(f64, (i16, i16))>>,
    /// Real time: the zero of the clock.
    epoch: Instant,
    latency_s: f64,
    /// Lockstep: frames show the world's present; their wall clock is not used.
    lockstep: bool,
    max_lost: u32,
    lost_in_row: u32,
    /// The last tracked poses (at capture), and when a pipe frame arrived.
    last: Option<(Observation, Option<Instant>)>,
    truth: Option<TruthReader>,
    /// Real time: a stall is no new frame for this long.
    stall: Duration,
    /// Per robot: distance driven on dead reckoning since its markers were lost, m.
    blind_m: Vec<f64>,
    /// A lost car's commands are scaled to stop it within this, m.
    blind_limit_m: f64,
    /// When the last new frame came (real time), and polls without one (lockstep).
    last_new: Instant,
    polls_without: u32,
    /// The last frame's content hash and how many frames in a row had it.
    last_hash: Option<(u64, u32)>,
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
    /// `drive` predicts the poses forward; in `lockstep` frames have no age.
    pub fn open(
        spec: &TrackingSpec,
        drive: &DriveParams,
        lockstep: bool,
    ) -> Result<CameraPoses, BackendError> {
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
            FramesSpec::Dir(d) => (Feed::Recorded(Box::new(dir_source(d, spec.fps)?)), None),
            FramesSpec::Pipe {
                command,
                width,
                height,
            } => (
                Feed::Stream(NewestFrame::spawn(Box::new(
                    PipeSource::spawn(command, *width, *height).map_err(|e| err(e.to_string()))?,
                ))),
                None,
            ),
            FramesSpec::Http(url) => (
                Feed::Stream(NewestFrame::spawn(Box::new(
                    HttpSource::open(url).map_err(|e| err(e.to_string()))?,
                ))),
                None,
            ),
        };
        let latency_ms = spec
            .latency_ms
            .or(calibration.latency_ms)
            .unwrap_or_default();
        let tracker = new_tracker(&spec.markers, &calibration)?;
        let mut c = CameraPoses {
            feed,
            wheels: vec![VecDeque::new(); spec.markers.len()],
            epoch: Instant::now(),
            markers: spec.markers.clone(),
            calibration,
            tracker,
            drive: drive.clone(),
            drives: Vec::new(),
            latency_s: latency_ms * 1e-3,
            lockstep,
            max_lost: spec.max_lost_frames.max(1),
            lost_in_row: 0,
            last: None,
            truth,
            stall: Duration::from_secs_f64(spec.stall_ms.max(1.0) * 1e-3),
            blind_m: vec![0.0; spec.markers.len()],
            blind_limit_m: spec.blind_distance_m,
            last_new: Instant::now(),
            polls_without: 0,
            last_hash: None,
            frames: 0,
            lost_frames: 0,
            error_sum_m: 0.0,
            error_n: 0,
            error_max_m: 0.0,
        };
        c.forget()?;
        Ok(c)
    }

    /// Carry car k's poses with `drives[k]` (its `[[robot.car_drive]]`) instead of the
    /// drive given to [`CameraPoses::open`].
    pub fn with_drives(mut self, drives: Vec<DriveParams>) -> Self {
        self.drives = drives;
        self
    }

    fn drive_of(&self, k: usize) -> &DriveParams {
        self.drives.get(k).unwrap_or(&self.drive)
    }

    /// Drop the last pose and every frame written so far: the next pose comes from a
    /// frame taken after this call.
    fn forget(&mut self) -> Result<(), BackendError> {
        self.last = None;
        self.lost_in_row = 0;
        self.last_new = Instant::now();
        self.polls_without = 0;
        self.last_hash = None;
        if let Feed::Live(index) = &mut self.feed {
            index.fresh().map_err(err)?;
        }
        Ok(())
    }

    /// The frames since the last call, oldest first: (index, capture time s, arrival,
    /// image); empty when there is nothing new.
    #[allow(clippy::type_complexity)]
    fn next_frames(&mut self) -> Result<Vec<(u64, f64, Option<Instant>, Image)>, BackendError> {
        let lockstep = self.lockstep;
        match &mut self.feed {
            Feed::Live(index) => index
                .fresh()
                .map_err(err)?
                .into_iter()
                .map(|e| {
                    let image = Image::load(&e.path).map_err(|x| err(x.to_string()))?;
                    let captured = e.wall_us.filter(|_| !lockstep).and_then(|w| {
                        let age = Duration::from_micros(live::wall_us().saturating_sub(w));
                        Instant::now().checked_sub(age)
                    });
                    Ok((e.index, e.time_us as f64 * 1e-6, captured, image))
                })
                .collect(),
            Feed::Stream(p) => {
                let wait = if self.last.is_some() {
                    Duration::ZERO
                } else {
                    FIRST_FRAME_WAIT
                };
                Ok(p.take(wait)
                    .map_err(err)?
                    .into_iter()
                    .map(|(f, at)| (f.index, f.t_s, Some(at), f.image))
                    .collect())
            }
            Feed::Recorded(s) => {
                let f = s
                    .next_frame()
                    .map_err(|e| err(e.to_string()))?
                    .ok_or_else(|| err("the recorded frames ended".into()))?;
                Ok(vec![(f.index, f.t_s, None, f.image)])
            }
        }
    }

    /// The clock commands and frames are placed on, s: world time in lockstep and for
    /// recorded frames (the last frame's stamp: commands follow the observation they
    /// answer), real time since the source opened otherwise.
    fn clock(&self) -> f64 {
        match (&self.last, self.lockstep) {
            (_, false) if !matches!(self.feed, Feed::Recorded(_)) => {
                self.epoch.elapsed().as_secs_f64()
            }
            (Some((obs, _)), _) => obs.time_s,
            (None, _) => 0.0,
        }
    }

    /// The last tracked poses carried forward over their age and the camera's latency,
    /// along the commands given over that span, each from when it was given.
    fn predicted(&self) -> Option<Observation> {
        let (obs, arrived) = self.last.as_ref()?;
        let age = arrived.map_or(0.0, |a| a.elapsed().as_secs_f64());
        let now = self.clock();
        let shown = now - age - self.latency_s;
        let mut out = obs.clone();
        out.time_s += age;
        for (k, (p, history)) in out.poses.iter_mut().zip(&self.wheels).enumerate() {
            let mut t = shown;
            while t < now - 1e-12 {
                let (l, r) = history
                    .iter()
                    .rev()
                    .find(|(at, _)| *at <= t + 1e-9)
                    .map_or((0, 0), |e| e.1);
                let next = history
                    .iter()
                    .map(|e| e.0)
                    .find(|at| *at > t + 1e-9)
                    .unwrap_or(now)
                    .min(now);
                let d = self.drive_of(k);
                let (v, w) = d.body_velocity(d.wheel_speed_mps(l), d.wheel_speed_mps(r));
                *p = integrate(*p, v, w, next - t);
                t = next;
            }
        }
        Some(out)
    }

    /// Track one frame into an observation.
    fn take(
        &mut self,
        index: u64,
        t_s: f64,
        arrived: Option<Instant>,
        image: &Image,
    ) -> Result<(), BackendError> {
        let c = &self.calibration;
        if (image.width(), image.height()) != (c.image_width, c.image_height) {
            return Err(err(format!(
                "link fault: frame {index} is {}x{}, but the calibration is of a {}x{} camera \
                 (a camera that changed its resolution, or frames of another camera)",
                image.width(),
                image.height(),
                c.image_width,
                c.image_height
            )));
        }
        let hash = {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            image.as_raw().hash(&mut h);
            h.finish()
        };
        let repeats = match self.last_hash {
            Some((h, n)) if h == hash => n + 1,
            _ => 1,
        };
        self.last_hash = Some((hash, repeats));
        if repeats >= REPEATS_FROZEN {
            return Err(err(format!(
                "link fault: camera frozen, the same frame {repeats} times in a row (up to \
                 frame {index}): every car was stopped"
            )));
        }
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
        let prev = self.last.as_ref().map(|(o, _)| o.clone());
        for (k, c) in cars.iter().enumerate() {
            // Lost: its last pose carried along its latest command (dead reckoning), so
            // it neither freezes nor drives blind unnoticed ([`PoseSource::speed_scale`]).
            if let (true, Some(p)) = (c.lost, prev.as_ref().and_then(|o| o.poses.get(k))) {
                let dt = (t_s - prev.as_ref().map_or(t_s, |o| o.time_s)).max(0.0);
                let (l, r) = self.wheels[k].back().map_or((0, 0), |e| e.1);
                let d = self.drive_of(k);
                let (v, w) = d.body_velocity(d.wheel_speed_mps(l), d.wheel_speed_mps(r));
                let carried = integrate(*p, v, w, dt);
                self.blind_m[k] += (carried.x_m - p.x_m).hypot(carried.y_m - p.y_m);
                poses.push(carried);
                continue;
            }
            self.blind_m[k] = 0.0;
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
        self.last = Some((Observation { time_s: t_s, poses }, arrived));
        Ok(())
    }
}

impl PoseSource for CameraPoses {
    fn poses(&mut self) -> Result<Observation, BackendError> {
        let fresh = self.next_frames()?;
        if fresh.is_empty() && self.last.is_some() {
            self.polls_without += 1;
            let stalled = if self.lockstep {
                // Every tick films a frame: three ticks without one is no camera.
                self.polls_without >= 3
            } else {
                self.last_new.elapsed() >= self.stall
            };
            if stalled {
                return Err(err(format!(
                    "link fault: camera stalled, no new frame for {:.2} s ({} polls): every \
                     car was stopped",
                    self.last_new.elapsed().as_secs_f64(),
                    self.polls_without
                )));
            }
        } else if !fresh.is_empty() {
            self.polls_without = 0;
            self.last_new = Instant::now();
        }
        for (index, t_s, arrived, image) in fresh {
            self.take(index, t_s, arrived, &image)?;
        }
        self.predicted()
            .ok_or_else(|| err("no frame since the robots were placed".into()))
    }

    fn commanded(&mut self, cmds: &[MotorCommand]) {
        let now = self.clock();
        let keep = now - self.latency_s - HISTORY_S;
        for c in cmds {
            if let Some(h) = self.wheels.get_mut(c.robot as usize) {
                h.push_back((now, (c.left, c.right)));
                while h.len() > 1 && h[1].0 <= keep {
                    h.pop_front();
                }
            }
        }
    }

    fn speed_scale(&self, robot: usize) -> f64 {
        // The car slows as it drives blind and stands once it used the blind distance,
        // the distance the camera's latency adds counted in.
        let Some(&blind) = self.blind_m.get(robot) else {
            return 1.0;
        };
        if blind == 0.0 {
            return 1.0;
        }
        let (l, r) = self.wheels[robot].back().map_or((0, 0), |e| e.1);
        let d = self.drive_of(robot);
        let (v, _) = d.body_velocity(d.wheel_speed_mps(l), d.wheel_speed_mps(r));
        let ahead = blind + v.abs() * self.latency_s;
        (1.0 - ahead / self.blind_limit_m.max(1e-6)).clamp(0.0, 1.0)
    }

    fn placed(&mut self) -> Result<(), BackendError> {
        self.blind_m.fill(0.0);
        self.wheels.iter_mut().for_each(VecDeque::clear);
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

#[cfg(test)]
mod tests;
