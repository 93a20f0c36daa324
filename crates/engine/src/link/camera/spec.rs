//! Where the micro:bit backend's poses come from: the `[tracking]` table (`exec` hands it
//! to the backend; the camera pose source of this module reads it).
//!
//! ```toml
//! [tracking]
//! source = "camera"            # or "telemetry" (the default: the relay's `D` frames)
//! frames = "dir:camera"        # or "pipe:ffmpeg ... -f rawvideo -pix_fmt rgb24 -",
//!                              # or "http://PHONE:4747/video" (an MJPEG stream)
//! width = 640                  # frame size, for pipe: only
//! height = 480
//! markers = [["red", "green"]] # front, rear LED of each car, the AMR first
//! calibration = "camera.toml"  # `amrlab calibrate`'s file; dir: default DIR/camera.toml
//! ```
//!
//! Relative paths (`dir:PATH`, `calibration`) are resolved against the experiment file's
//! folder when the experiment is loaded; the frames and the calibration are opened only
//! when a run starts, because a live directory (`amrlab emulate --camera-dir`) may not
//! exist before its emulator does.

use crate::ranges::{KeyRange, RangeTable};
use crate::vision::MarkerPair;
use std::path::{Path, PathBuf};

/// Which pose source drives the micro:bit backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseSourceKind {
    /// The relay's telemetry frames (only the emulator sends them).
    #[default]
    Telemetry,
    /// A camera and the marker tracker (`crate::link::camera`).
    Camera,
}

/// A camera that sends the very same frame this many times in a row is frozen (a
/// sensor's noise makes every real frame differ).
pub const REPEATS_FROZEN: u32 = 3;

/// The `[tracking]` table as written.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingSpec {
    pub source: PoseSourceKind,
    /// `dir:PATH`, `pipe:COMMAND` or `http://HOST:PORT/PATH` (MJPEG); after loading, a
    /// `dir:` path is absolute or relative to the working directory.
    pub frames: Option<String>,
    /// Frame size of a `pipe:` source, pixels.
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// One (front, rear) pair per robot, the AMR first; empty = [`DEFAULT_MARKERS`].
    pub markers: Vec<MarkerPair>,
    /// The calibration file (`amrlab calibrate`); absent = `DIR/camera.toml` of a `dir:`.
    pub calibration: Option<PathBuf>,
    /// Consecutive frames with a car lost after which the run stops (default 15).
    pub max_lost_frames: u32,
    /// Fixed delay of the camera itself (exposure to arrival), added to the measured age
    /// of each frame before the pose is predicted forward, ms. Absent: the calibration
    /// file's `latency_ms` (`amrlab rig latency` measures it), else 0.
    pub latency_ms: Option<f64>,
    /// Real time: a camera that delivers no new frame for this long has stalled, and the
    /// run stops, ms (default 500). The same frame [`REPEATS_FROZEN`] times in a row is a
    /// frozen camera.
    pub stall_ms: f64,
    /// A car whose markers are lost drives on dead reckoning, its commands scaled down to
    /// stand within this distance, m (default 0.025: half a 5 cm cell).
    pub blind_distance_m: f64,
    /// Frame rate stamped on the files of a recorded `dir:` (no `frames.csv`), 1/s.
    pub fps: f64,
}

impl Default for TrackingSpec {
    fn default() -> Self {
        TrackingSpec {
            source: PoseSourceKind::Telemetry,
            frames: None,
            width: None,
            height: None,
            markers: Vec::new(),
            calibration: None,
            max_lost_frames: 15,
            latency_ms: None,
            stall_ms: 500.0,
            blind_distance_m: 0.025,
            fps: 30.0,
        }
    }
}

/// Marker pairs for experiments that name none: distinct colours for up to three cars.
pub const DEFAULT_MARKERS: [(&str, &str); 3] =
    [("red", "green"), ("blue", "yellow"), ("magenta", "cyan")];

/// Where a camera's frames come from, resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum FramesSpec {
    Dir(PathBuf),
    Pipe {
        command: String,
        width: u32,
        height: u32,
    },
    /// An MJPEG stream's address.
    Http(String),
}

impl TrackingSpec {
    /// The valid range of each numeric key of `[tracking]` (see [`crate::ranges`]).
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::whole("width", 8, 8192, "pixels"),
            KeyRange::whole("height", 8, 8192, "pixels"),
            KeyRange::whole("max_lost_frames", 1, 100_000, "frames in a row"),
            KeyRange::real("latency_ms", 0.0, 5000.0, "ms"),
            KeyRange::above("stall_ms", 0.0, 60_000.0, "ms"),
            KeyRange::above("blind_distance_m", 0.0, 1.0, "m"),
            KeyRange::above("fps", 0.0, 1000.0, "frames/s"),
        ],
        tables: &[],
    };

    pub fn is_camera(&self) -> bool {
        self.source == PoseSourceKind::Camera
    }

    /// Check the table for `robots` robots and resolve its paths against `dir` (the
    /// experiment file's folder). The message names the key and what to write.
    pub fn resolve(mut self, dir: &Path, robots: usize) -> Result<TrackingSpec, String> {
        if !self.is_camera() {
            let set = self.frames.is_some() || self.calibration.is_some();
            if set || !self.markers.is_empty() {
                return Err("tracking.frames, markers and calibration need \
                            source = \"camera\" (the default, \"telemetry\", ignores them)"
                    .into());
            }
            return Ok(self);
        }
        if self.markers.is_empty() {
            if robots > DEFAULT_MARKERS.len() {
                return Err(format!(
                    "tracking.markers: {robots} robots need a [front, rear] colour pair each \
                     (only {} have defaults)",
                    DEFAULT_MARKERS.len()
                ));
            }
            self.markers = default_markers(robots);
        }
        if self.markers.len() != robots {
            return Err(format!(
                "tracking.markers has {} pairs but the experiment has {robots} robots \
                 (the AMR, then each dynamic obstacle): give one [front, rear] pair each",
                self.markers.len()
            ));
        }
        crate::vision::colour::check_distinct(&self.markers)
            .map_err(|e| format!("tracking.markers: {e}"))?;
        let Some(frames) = self.frames.clone() else {
            return Err("tracking.frames is missing: write frames = \"dir:PATH\" \
                        or frames = \"pipe:COMMAND\""
                .into());
        };
        if let Some(p) = frames.strip_prefix("dir:") {
            if p.trim().is_empty() {
                return Err("tracking.frames: `dir:` needs a folder, e.g. \"dir:camera\"".into());
            }
            self.frames = Some(format!("dir:{}", dir.join(p).display()));
        } else if let Some(c) = frames.strip_prefix("pipe:") {
            if c.trim().is_empty() {
                return Err("tracking.frames: `pipe:` needs a command".into());
            }
            if self.width.is_none() || self.height.is_none() {
                return Err(
                    "tracking.width and tracking.height are needed for a `pipe:` \
                            source (the size of the raw RGB24 frames the command writes)"
                        .into(),
                );
            }
            if self.calibration.is_none() {
                return Err("tracking.calibration is needed for a `pipe:` source: \
                            write one with `amrlab calibrate IMAGE --corners ...`"
                    .into());
            }
        } else if frames.starts_with("http://") || frames.starts_with("https://") {
            crate::vision::mjpeg::check_address(&frames)
                .map_err(|e| format!("tracking.frames: {e}"))?;
            if self.calibration.is_none() {
                return Err("tracking.calibration is needed for an `http://` source: \
                            write one with `amrlab calibrate`"
                    .into());
            }
        } else {
            return Err(format!(
                "tracking.frames must start with `dir:`, `pipe:` or `http://`, found \"{frames}\""
            ));
        }
        self.calibration = self.calibration.map(|c| dir.join(c));
        Ok(self)
    }

    /// The frames of a resolved camera table.
    pub fn frames_spec(&self) -> Option<FramesSpec> {
        let f = self.frames.as_deref()?;
        if let Some(p) = f.strip_prefix("dir:") {
            return Some(FramesSpec::Dir(PathBuf::from(p)));
        }
        if f.starts_with("http://") {
            return Some(FramesSpec::Http(f.to_string()));
        }
        Some(FramesSpec::Pipe {
            command: f.strip_prefix("pipe:")?.to_string(),
            width: self.width?,
            height: self.height?,
        })
    }

    /// The calibration file of a resolved camera table: the one named, else a `dir:`'s
    /// `camera.toml`.
    pub fn calibration_path(&self) -> Option<PathBuf> {
        match (&self.calibration, self.frames_spec()?) {
            (Some(c), _) => Some(c.clone()),
            (None, FramesSpec::Dir(d)) => Some(d.join("camera.toml")),
            (None, FramesSpec::Pipe { .. } | FramesSpec::Http(_)) => None,
        }
    }
}

/// The first `robots` of [`DEFAULT_MARKERS`].
pub fn default_markers(robots: usize) -> Vec<MarkerPair> {
    DEFAULT_MARKERS
        .iter()
        .take(robots)
        .map(|(f, r)| MarkerPair::new(f, r).expect("known colours"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> TrackingSpec {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn a_camera_table_resolves_its_paths_and_defaults() {
        let t = read("source = \"camera\"\nframes = \"dir:cam\"")
            .resolve(Path::new("/exp"), 1)
            .unwrap();
        assert_eq!(t.frames_spec(), Some(FramesSpec::Dir("/exp/cam".into())));
        assert_eq!(
            t.calibration_path(),
            Some(PathBuf::from("/exp/cam/camera.toml"))
        );
        assert_eq!(t.markers, default_markers(1));
        let t = read(
            "source = \"camera\"\nframes = \"pipe:cat x\"\nwidth = 4\nheight = 3\n\
             calibration = \"c.toml\"\nmarkers = [[\"blue\", \"white\"]]",
        )
        .resolve(Path::new("/exp"), 1)
        .unwrap();
        assert_eq!(t.calibration_path(), Some(PathBuf::from("/exp/c.toml")));
        assert_eq!(t.markers[0].rear.name, "white");
        let t = read(
            "source = \"camera\"\nframes = \"http://10.0.0.5:4747/video\"\n\
             calibration = \"c.toml\"",
        )
        .resolve(Path::new("/exp"), 1)
        .unwrap();
        assert_eq!(
            t.frames_spec(),
            Some(FramesSpec::Http("http://10.0.0.5:4747/video".into()))
        );
        assert!(!read("").is_camera() && read("").resolve(Path::new("."), 3).is_ok());
    }

    #[test]
    fn bad_tables_say_which_key_and_what_to_write() {
        let bad = |text: &str, robots: usize, want: &str| {
            let e = read(text).resolve(Path::new("."), robots).unwrap_err();
            assert!(e.contains(want), "{text}: {e}");
        };
        bad("source = \"camera\"", 1, "tracking.frames is missing");
        bad(
            "source = \"camera\"\nframes = \"cam\"",
            1,
            "`dir:`, `pipe:` or `http://`",
        );
        bad(
            "source = \"camera\"\nframes = \"https://cam/video\"\ncalibration = \"c.toml\"",
            1,
            "https is not supported",
        );
        bad(
            "source = \"camera\"\nframes = \"http://cam:4747/video\"",
            1,
            "calibration is needed for an `http://` source",
        );
        bad("source = \"camera\"\nframes = \"pipe:x\"", 1, "width");
        bad(
            "source = \"camera\"\nframes = \"pipe:x\"\nwidth = 8\nheight = 8",
            1,
            "calibration is needed",
        );
        bad("source = \"camera\"\nframes = \"dir:d\"", 4, "4 robots");
        bad(
            "source = \"camera\"\nframes = \"dir:d\"\nmarkers = [[\"red\", \"green\"]]",
            2,
            "1 pairs",
        );
        bad("frames = \"dir:d\"", 1, "need source = \"camera\"");
        assert!(toml::from_str::<TrackingSpec>("source = \"radar\"").is_err());
        assert!(toml::from_str::<TrackingSpec>("markers = [[\"red\", \"puce\"]]").is_err());
        assert!(toml::from_str::<TrackingSpec>("frame = \"dir:d\"").is_err());
    }
}
