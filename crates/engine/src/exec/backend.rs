//! Which robots execute: the `[robot]` table, one variant per backend, each opened for a
//! run through one trait ([`RobotBackend`]). The same planners and controllers drive every
//! backend.
//!
//! ```toml
//! [robot]
//! backend = "microbit"   # or "sim" (the default when the table is absent)
//! port = "/dev/ttyACM0"  # absent = found by the micro:bit's USB id
//! lockstep = true        # drive `amrlab emulate --lockstep`
//! ```

use super::params::ExecutionParams;
use super::world::{ExecWorld, sim_backend_at};
use crate::link::camera::TrackingSpec;
use crate::link::{CameraPoses, MicrobitBackend, MicrobitOptions, PortChoice, Rgb};
use crate::ranges::RangeTable;
use crate::robot::kinematics::DriveParams;
use crate::robot::sim::SimParams;
use crate::robot::{Backend, BackendError, Pose};
use std::path::PathBuf;

/// Everything a backend needs to set up one run.
pub struct RunSetup<'a> {
    pub world: &'a ExecWorld<'a>,
    pub params: &'a ExecutionParams,
    /// Where every robot starts, AMR first.
    pub start: &'a [Pose],
    /// The run's world seed (the simulator's noise).
    pub seed: u64,
    /// Where the micro:bit backend's poses come from (`[tracking]`).
    pub tracking: &'a TrackingSpec,
}

/// A backend opened for one run, with what the user should know about it.
pub struct Opened {
    pub backend: Box<dyn Backend>,
    /// Warnings (e.g. robots that must be placed by hand); the runner reports each once.
    pub warnings: Vec<String>,
}

/// How a kind of backend is opened and what the runner must respect about it.
pub trait RobotBackend {
    /// "sim", "microbit /dev/ttyACM0", ... for the status bar and messages.
    fn label(&self) -> String;
    /// Whether runs must take turns on it (one serial link, one set of cars): the runner
    /// then runs one job at a time.
    fn exclusive(&self) -> bool;
    /// A fresh backend for one run, the robots at their start.
    fn open(&self, run: &RunSetup<'_>) -> Result<Opened, BackendError>;
    /// Make signals and panics stop the robots at once (called before the first run).
    fn arm_emergency_stop(&self) {}
    /// Stop every robot now, from any thread (the console's quit); safe to repeat.
    fn emergency_stop(&self) {}
}

/// `[robot] backend = "sim"`: simulated Tiny:bits (`robot::sim`), with the simulator's
/// noise and the cars' drive train.
pub type SimSpec = SimParams;

impl RobotBackend for SimParams {
    fn label(&self) -> String {
        "sim".into()
    }
    fn exclusive(&self) -> bool {
        false
    }
    fn open(&self, run: &RunSetup<'_>) -> Result<Opened, BackendError> {
        Ok(Opened {
            backend: Box::new(sim_backend_at(
                run.world, run.params, self, run.seed, run.start,
            )),
            warnings: Vec::new(),
        })
    }
}

/// `[robot] backend = "microbit"`: real robots through a micro:bit relay on a serial port
/// (`link::microbit`).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MicrobitSpec {
    /// Serial port of the relay; absent = found by its USB id (0D28:0204).
    pub port: Option<PathBuf>,
    /// Serial speed, baud (115200, the relay firmware's).
    pub baud: u32,
    /// Radio group the relay must report; absent = not checked.
    pub radio_group: Option<u8>,
    /// Drive an emulator in lockstep (`amrlab emulate --lockstep`): the world advances
    /// only when the host says, so runs are reproducible. Never for real hardware.
    pub lockstep: bool,
    /// The micro:bit radio band, 0..=83 (2400 + band MHz); the relay is told at start
    /// (default 76, outside Wi-Fi channels 1, 6 and 11: docs/protocol.md).
    pub radio_band: u8,
    /// The cars' drive train (`[robot.drive]`).
    pub drive: DriveParams,
    /// Car k's micro:bit serial number, 8 hex digits (`amrlab cars` lists them); the
    /// ready check refuses a car of another serial under id k. Empty: any.
    pub cars: Vec<String>,
    /// The robot firmware version the ready check asks for (default: this amrlab's).
    pub firmware_version: u8,
    /// How long the ready check waits for every car, s (default 3).
    pub ready_timeout_s: f64,
    /// A car silent this long during a run stops every car, s (default 0.5).
    pub silence_limit_s: f64,
}

impl Default for MicrobitSpec {
    fn default() -> Self {
        MicrobitSpec {
            port: None,
            baud: crate::link::microbit::DEFAULT_BAUD,
            radio_group: None,
            lockstep: false,
            radio_band: crate::link::DEFAULT_RADIO_BAND,
            drive: DriveParams::default(),
            cars: Vec::new(),
            firmware_version: crate::link::emulator::ROBOT_FIRMWARE_VERSION,
            ready_timeout_s: 3.0,
            silence_limit_s: 0.5,
        }
    }
}

impl MicrobitSpec {
    /// The valid range of each numeric key of `[robot]` (see [`crate::ranges`]).
    pub const RANGES: crate::ranges::RangeTable = crate::ranges::RangeTable {
        keys: &[
            crate::ranges::KeyRange::whole("baud", 1, 4_000_000, "baud"),
            crate::ranges::KeyRange::whole("radio_group", 0, 255, ""),
            crate::ranges::KeyRange::whole("radio_band", 0, 83, "2400 + band MHz"),
            crate::ranges::KeyRange::whole("firmware_version", 1, 255, ""),
            crate::ranges::KeyRange::above("ready_timeout_s", 0.0, 600.0, "s"),
            crate::ranges::KeyRange::above("silence_limit_s", 0.0, 60.0, "s"),
        ],
        tables: &[("drive", &DriveParams::RANGES)],
    };

    pub fn options(&self) -> MicrobitOptions {
        let mut o = MicrobitOptions::new(match &self.port {
            Some(p) => PortChoice::Path(p.clone()),
            None => PortChoice::Auto,
        });
        o.baud = self.baud;
        o.radio_group = self.radio_group;
        o.lockstep = self.lockstep;
        o.radio_band = self.radio_band;
        o
    }
}

impl MicrobitSpec {
    /// `cars` as numbers.
    pub fn serials(&self) -> Result<Vec<u32>, String> {
        self.cars
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let t = s.trim();
                (t.len() == 8)
                    .then(|| u32::from_str_radix(t, 16).ok())
                    .flatten()
                    .ok_or_else(|| {
                        format!(
                            "robot.cars[{k}] is `{s}`: a micro:bit serial number is 8 hex digits \
                             (like \"9E370000\"; `amrlab cars --port P` lists them)"
                        )
                    })
            })
            .collect()
    }

    /// The ready check of a run with `robots` cars.
    fn ready_check(&self, run: &RunSetup<'_>, robots: usize) -> crate::link::ReadyCheck {
        let mut c = crate::link::ReadyCheck::new(robots, self.firmware_version);
        c.serials = self.serials().unwrap_or_default();
        c.timeout = std::time::Duration::from_secs_f64(self.ready_timeout_s);
        c.silence_limit = std::time::Duration::from_secs_f64(self.silence_limit_s);
        if run.tracking.is_camera() {
            let rgb = |c: [u8; 3]| Rgb::new(c[0], c[1], c[2]);
            c.markers = run
                .tracking
                .markers
                .iter()
                .map(|m| (rgb(m.front.rgb), rgb(m.rear.rgb)))
                .collect();
            // In lockstep the camera films only as the world moves: the run's first
            // frames show whether the tracker finds the cars.
            c.camera = !self.lockstep;
        }
        c
    }
}

impl RobotBackend for MicrobitSpec {
    fn label(&self) -> String {
        match &self.port {
            Some(p) => format!("microbit {}", p.display()),
            None => "microbit".into(),
        }
    }
    fn exclusive(&self) -> bool {
        true
    }
    /// The link is opened anew for each run (and stopped when dropped) and the robots
    /// placed at their start (`W` frames, which only the emulator carries out: on real
    /// hardware the refusal is a warning, and the cars start wherever they were put by
    /// hand). A link lost while placing fails.
    fn open(&self, run: &RunSetup<'_>) -> Result<Opened, BackendError> {
        let mut o = self.options();
        // Telemetry off the map is a link fault, not a pose.
        let cs = run.world.cell_size_m;
        o.telemetry_limits.map_size_m = Some((
            run.world.grid.width() as f64 * cs,
            run.world.grid.height() as f64 * cs,
        ));
        // Every pose is checked against the motion its commands predict.
        o.plausibility = Some(crate::link::microbit::Plausibility::new(self.drive.clone()));
        let mut b = MicrobitBackend::open(o)?;
        let mut warnings = Vec::new();
        if run.tracking.is_camera() {
            let camera = CameraPoses::open(run.tracking, &self.drive, self.lockstep)?;
            b = b.with_pose_source(Box::new(camera));
            // Each car shows its own two colours, so the tracker tells them and their
            // heading apart.
            for (k, m) in run.tracking.markers.iter().enumerate() {
                let rgb = |c: [u8; 3]| Rgb::new(c[0], c[1], c[2]);
                match b.set_markers(k as u8, rgb(m.front.rgb), rgb(m.rear.rgb)) {
                    Ok(()) => {}
                    Err(e @ BackendError::LinkLost(_)) => return Err(e),
                    Err(e) => warnings.push(format!(
                        "cannot light robot {k}'s marker LEDs: {e}; set them to {} (front) \
                         and {} (rear) by hand",
                        m.front.name, m.rear.name
                    )),
                }
            }
        }
        // Before anything moves: every car heard, of the right firmware and serial, its
        // markers confirmed, in view of the camera.
        b.ready(&self.ready_check(run, run.start.len()))?;
        match b.place(run.start) {
            Ok(()) => {}
            Err(e @ BackendError::LinkLost(_)) => return Err(e),
            Err(e) => warnings.push(format!("{e}; put the robots at each run's start by hand")),
        }
        Ok(Opened {
            backend: Box::new(b),
            warnings,
        })
    }
    fn arm_emergency_stop(&self) {
        crate::link::install_signal_stop();
    }
    fn emergency_stop(&self) {
        crate::link::emergency_stop();
    }
}

/// The `[robot]` table: `backend` (default `"sim"`) and that backend's own keys.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "backend", rename_all = "lowercase")]
pub enum RobotSpec {
    Sim(SimSpec),
    Microbit(MicrobitSpec),
}

impl<'de> serde::Deserialize<'de> for RobotSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let backend = match table.remove("backend") {
            None => "sim".to_string(),
            Some(toml::Value::String(s)) => s,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "`backend` must be a string, found {other}"
                )));
            }
        };
        let rest = toml::Value::Table(table);
        match backend.as_str() {
            "sim" => SimSpec::deserialize(rest).map(RobotSpec::Sim),
            "microbit" => {
                let spec =
                    MicrobitSpec::deserialize(rest).map_err(|e| D::Error::custom(e.message()))?;
                // A serial's form is no range: checked here, where the table is read.
                spec.serials().map_err(D::Error::custom)?;
                return Ok(RobotSpec::Microbit(spec));
            }
            other => {
                let known: Vec<&str> = BACKENDS.iter().map(|(b, _)| *b).collect();
                return Err(D::Error::custom(format!(
                    "unknown backend `{other}`; expected one of {}",
                    known.join(", ")
                )));
            }
        }
        .map_err(|e| D::Error::custom(e.message()))
    }
}

impl Default for RobotSpec {
    fn default() -> Self {
        RobotSpec::Sim(SimSpec::default())
    }
}

/// The backends a `[robot]` table can name, with the ranges of their keys: the one list
/// of backends (`bounds` checks a table against its backend's row).
pub const BACKENDS: &[(&str, &RangeTable)] = &[
    ("sim", &SimParams::RANGES),
    ("microbit", &MicrobitSpec::RANGES),
];

impl RobotSpec {
    /// The backend of this table.
    pub fn backend(&self) -> &dyn RobotBackend {
        match self {
            RobotSpec::Sim(s) => s,
            RobotSpec::Microbit(m) => m,
        }
    }

    /// The cars' drive train.
    pub fn drive(&self) -> &DriveParams {
        match self {
            RobotSpec::Sim(s) => &s.drive,
            RobotSpec::Microbit(m) => &m.drive,
        }
    }

    /// The micro:bit link on `port`, keeping the other link settings when the table
    /// already names the micro:bit.
    pub fn microbit_at(&self, port: Option<PathBuf>) -> RobotSpec {
        let mut m = match self {
            RobotSpec::Microbit(m) => m.clone(),
            RobotSpec::Sim(s) => MicrobitSpec {
                drive: s.drive.clone(),
                ..MicrobitSpec::default()
            },
        };
        m.port = port;
        RobotSpec::Microbit(m)
    }

    /// With the micro:bit link in lockstep with an emulator (no change on the simulator).
    pub fn with_lockstep(mut self, on: bool) -> RobotSpec {
        if let RobotSpec::Microbit(m) = &mut self {
            m.lockstep = on;
        }
        self
    }

    pub fn is_sim(&self) -> bool {
        matches!(self, RobotSpec::Sim(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    struct File {
        robot: Option<RobotSpec>,
    }

    #[test]
    fn the_table_is_tagged_by_backend_and_refuses_unknown_keys() {
        let f: File = toml::from_str("").unwrap();
        assert_eq!(f.robot.unwrap_or_default(), RobotSpec::default());
        let f: File = toml::from_str("[robot]\nbackend = \"microbit\"\nlockstep = true").unwrap();
        let Some(RobotSpec::Microbit(m)) = f.robot else {
            panic!("a micro:bit table")
        };
        assert!(m.lockstep && m.port.is_none() && m.baud == 115_200);
        assert!(toml::from_str::<File>("[robot]\nbackend = \"sim\"\nport = \"x\"").is_err());
        assert!(toml::from_str::<File>("[robot]\nbackend = \"usb\"").is_err());
        let spec = RobotSpec::default().microbit_at(Some("/dev/ttyACM0".into()));
        assert_eq!(spec.backend().label(), "microbit /dev/ttyACM0");
        assert!(spec.backend().exclusive() && !RobotSpec::default().backend().exclusive());
    }
}
