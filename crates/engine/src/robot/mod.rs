//! Robots in continuous space: the execution level of the paper (seed sec. 4.1, 4.4).
//!
//! World frame: metres, x to the right and y downward (the grid's and the camera image's
//! orientation), heading in radians from +x toward +y. Robot 0 is the AMR; robots 1.. are
//! the dynamic obstacles.

pub mod kinematics;
pub mod sim;

use crate::grid::Cell;

/// A robot's pose in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Pose {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}

/// What a backend reports: the clock and every robot's pose, robot 0 first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Observation {
    pub time_s: f64,
    pub poses: Vec<Pose>,
}

/// Motor command for one robot, in the Tiny:bit's own units (-255..=255 per wheel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotorCommand {
    pub robot: u8,
    pub left: i16,
    pub right: i16,
}

/// The state of the link to the robots, for the status bar.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinkStatus {
    /// "sim", "microbit /dev/ttyACM0", ...
    pub name: String,
    pub connected: bool,
    pub round_trip_ms: Option<f64>,
    pub frames_dropped: u64,
    /// What each car last said of itself (real robots' heartbeats); empty for the sim.
    pub cars: Vec<CarHealth>,
}

/// One car's heartbeat, for the status bar: a car that went quiet, lags behind its
/// commands or runs flat shows here before it spoils a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CarHealth {
    pub robot: u8,
    /// Since its last heartbeat, s; `None` = never heard.
    pub heard_s_ago: Option<f64>,
    /// Host frames between the latest command for it and the one its heartbeat confirms
    /// (0 = up to date); `None` = never heard.
    pub lag: Option<u16>,
    /// Battery, mV, where the car measures it.
    pub battery_mv: Option<u16>,
}

/// How a camera pose source did over one execution (`tracking` in the results): frames
/// tracked, frames in which a car's markers were lost, and the position error against
/// the emulator's truth when it writes one (`None` otherwise: not measured).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrackingStats {
    pub frames: u64,
    pub lost_frames: u64,
    pub mean_error_m: Option<f64>,
    pub max_error_m: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    #[error("link lost: {0}")]
    LinkLost(String),
    #[error("serial port: {0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Other(String),
}

/// What a robot's disc touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Contact {
    /// A blocked cell of the static grid.
    Static(Cell),
    /// The edge of the map.
    Boundary,
    /// Another robot (its index).
    Robot(u8),
}

/// A contact that began at `time_s` (a backend reports each contact once, when it starts).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Collision {
    pub time_s: f64,
    pub robot: u8,
    pub with: Contact,
}

/// Where robots live: the simulated world or the micro:bit link. The same planners and
/// controllers drive both.
pub trait Backend: Send {
    /// Current clock and poses.
    fn observe(&mut self) -> Result<Observation, BackendError>;
    /// Set the wheel commands that hold until the next call.
    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError>;
    /// Let `dt_s` seconds of the world pass (the simulator integrates; a real link waits).
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError>;
    /// Stop every motor now. Must be safe to call more than once, and after a failure.
    fn stop_all(&mut self);
    fn status(&self) -> LinkStatus;
    /// How long, in world time, a pose is old when the command computed from it takes
    /// effect, s: 0 for the simulator and a lockstep link (the world waits for the host);
    /// the measured round-trip time for a real-time link. The executor predicts poses
    /// over it and slows down when it is long (`exec::latency`).
    fn latency_s(&self) -> f64 {
        0.0
    }
    /// Put robots `0..poses.len()` at `poses`, stopped (the start of a run); robots beyond
    /// stay where they are. The simulator and the emulator can; real robots are put at
    /// their start by hand, so the default refuses.
    fn place(&mut self, poses: &[Pose]) -> Result<(), BackendError> {
        let _ = poses;
        Err(BackendError::Other(
            "this backend cannot place robots; put them at their start by hand".into(),
        ))
    }
    /// Every collision the backend itself detected so far, or `None` when it cannot detect
    /// collisions (a real link): the executor then checks the observed poses instead.
    fn collisions(&self) -> Option<&[Collision]> {
        None
    }
    /// The camera tracking's counters so far, when poses come from a camera.
    fn tracking(&self) -> Option<TrackingStats> {
        None
    }
}

/// Where a real link's robot poses come from (in the lab: a camera and a colour tracker;
/// the relay's telemetry without one). It lives beside [`Backend`], whose `observe` it
/// feeds: the link's backend reads one, the camera and the rig's tools provide one.
pub trait PoseSource: Send {
    /// The latest poses, robot 0 first, with their clock.
    fn poses(&mut self) -> Result<Observation, BackendError>;
    /// The wheel commands just sent (a camera predicts poses forward with them).
    fn commanded(&mut self, cmds: &[MotorCommand]) {
        let _ = cmds;
    }
    /// The robots were put somewhere else ([`Backend::place`]): poses from
    /// before are void.
    fn placed(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
    /// Counters of a camera tracker; `None` for other sources.
    fn tracking(&self) -> Option<TrackingStats> {
        None
    }
    /// How much of its commanded speed robot `robot` may drive now, 0..=1: a camera
    /// whose markers of it are lost slows it to a stop within its blind distance.
    fn speed_scale(&self, robot: usize) -> f64 {
        let _ = robot;
        1.0
    }
}
