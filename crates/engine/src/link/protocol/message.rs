//! What frames say: the message types of `docs/protocol.md`, and poses in wire units.

use super::HEADING_MAX_URAD;

/// An error code carried by an `E` reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ErrorCode(pub u8);

impl ErrorCode {
    /// A line that failed the checksum or the syntax (its seq cannot be trusted: sent as 0).
    pub const BAD_FRAME: ErrorCode = ErrorCode(1);
    /// A well-formed frame of an unknown type.
    pub const UNKNOWN_TYPE: ErrorCode = ErrorCode(2);
    /// A known type with wrong arguments (count or range).
    pub const BAD_ARGUMENT: ErrorCode = ErrorCode(3);
    /// A robot number the relay does not serve.
    pub const UNKNOWN_ROBOT: ErrorCode = ErrorCode(4);
    /// A command this end does not implement (`T` outside lockstep emulation, `T` and `W`
    /// on a real relay).
    pub const UNSUPPORTED: ErrorCode = ErrorCode(5);

    pub fn describe(self) -> &'static str {
        match self.0 {
            1 => "bad frame (checksum or syntax)",
            2 => "unknown frame type",
            3 => "bad argument",
            4 => "unknown robot",
            5 => "unsupported command",
            _ => "unknown error code",
        }
    }
}

impl std::fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "E{} ({})", self.0, self.describe())
    }
}

/// One robot's pose in a telemetry frame: micrometres, micro-radians, microseconds, so the
/// emulator's quantisation (0.5 um, 0.5 urad) stays far below any camera's precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Telemetry {
    /// Which robot (0 = the AMR).
    pub robot: u8,
    /// How many robots the sender tracks (so the host knows when it has them all).
    pub robots: u8,
    pub x_um: i32,
    pub y_um: i32,
    /// -[`HEADING_MAX_URAD`]..=[`HEADING_MAX_URAD`].
    pub heading_urad: i32,
    /// World clock of the pose.
    pub time_us: u64,
}

impl Telemetry {
    /// Quantise a pose (metres, radians) for the wire. Positions saturate at +-2147 m.
    pub fn from_pose(robot: u8, robots: u8, pose: &crate::robot::Pose, time_s: f64) -> Self {
        let (x_um, y_um, heading_urad) = quantise_pose(pose);
        Telemetry {
            robot,
            robots,
            x_um,
            y_um,
            heading_urad,
            time_us: (time_s.max(0.0) * 1e6).round() as u64,
        }
    }

    pub fn pose(&self) -> crate::robot::Pose {
        pose_of(self.x_um, self.y_um, self.heading_urad)
    }

    pub fn time_s(&self) -> f64 {
        self.time_us as f64 * 1e-6
    }
}

/// Quantise a pose for the wire: micrometres and micro-radians (heading wrapped to
/// -pi..=pi). Positions saturate at +-2147 m.
pub fn quantise_pose(pose: &crate::robot::Pose) -> (i32, i32, i32) {
    let wrapped = (pose.heading_rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    let h = (wrapped * 1e6)
        .round()
        .clamp(-(HEADING_MAX_URAD as f64), HEADING_MAX_URAD as f64);
    (
        (pose.x_m * 1e6).round() as i32,
        (pose.y_m * 1e6).round() as i32,
        h as i32,
    )
}

/// A pose from its wire form (see [`quantise_pose`]).
pub fn pose_of(x_um: i32, y_um: i32, heading_urad: i32) -> crate::robot::Pose {
    crate::robot::Pose {
        x_m: x_um as f64 * 1e-6,
        y_m: y_um as f64 * 1e-6,
        heading_rad: heading_urad as f64 * 1e-6,
    }
}

/// A marker LED colour, 0..=255 per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rgb {
    pub r: u8,
    pub g: u8,
    pub b: u8,
}

impl Rgb {
    pub const fn new(r: u8, g: u8, b: u8) -> Self {
        Rgb { r, g, b }
    }
}

/// A car's heartbeat, forwarded by the relay (about 5 a second per car).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Heartbeat {
    /// The id the car was given with its buttons.
    pub robot: u8,
    /// Host seq of the last motion frame (`M` for it, or `S`) the car carried out.
    pub seq: u16,
    /// Battery voltage; 0 when the car cannot measure it (the Tiny:bit cannot).
    pub battery_mv: u16,
    /// Who the car is, from firmware 2 on (`None` from older firmware).
    pub car: Option<CarIdentity>,
}

/// What a heartbeat of firmware 2 or later says of its car beyond its id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CarIdentity {
    /// The micro:bit's serial number (8 hex digits on the wire).
    pub serial: u32,
    /// The robot firmware's version.
    pub version: u8,
    /// CRC-8 (polynomial 0x07) of the six marker colour bytes the car shows, front r, g,
    /// b then rear: the host confirms its `C` frame by it ([`markers_crc`]).
    pub markers_crc: u8,
}

/// The CRC-8 a car echoes for marker colours `front`, `rear` (robot/main.ts's `crc8`).
pub fn markers_crc(front: Rgb, rear: Rgb) -> u8 {
    let mut crc = 0u8;
    for b in [front.r, front.g, front.b, rear.r, rear.g, rear.b] {
        crc ^= b;
        for _ in 0..8 {
            crc = if crc & 0x80 != 0 {
                (crc << 1) ^ 0x07
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// What a frame says. Host to relay: `M S L C F P T W`; relay to host: `A R D H E`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// `M,robot,left,right`: wheel commands in -255..=255, held until replaced (the robot
    /// stops by itself when none came for 300 ms).
    Motors { robot: u8, left: i16, right: i16 },
    /// `S`: stop every robot now.
    StopAll,
    /// `L,robot,r,g,b`: both marker LEDs one colour.
    Led { robot: u8, r: u8, g: u8, b: u8 },
    /// `C,robot,r,g,b,r,g,b`: the front marker LED (LED 0 on the car's chain) and the rear
    /// one (LED 1) apart, so a camera gets the heading too.
    Markers { robot: u8, front: Rgb, rear: Rgb },
    /// `F,band`: move the relay and the cars to radio band `band` (2400 + band MHz,
    /// 0..=[`super::MAX_RADIO_BAND`]).
    Band { band: u8 },
    /// `P`: ping; answered by `R`.
    Ping,
    /// `T,dt_us`: emulator lockstep only: advance the world by `dt_us` and reply with the
    /// telemetry of every robot, then `A`. A repeated seq is answered again without advancing.
    Tick { dt_us: u32 },
    /// `W,robot,x_um,y_um,heading_urad`: emulator only: put robot `robot` at this pose,
    /// stopped (the start of a run). A real relay answers `E,5`: real robots are put at
    /// their start by hand.
    Place {
        robot: u8,
        x_um: i32,
        y_um: i32,
        heading_urad: i32,
    },
    /// `A`: the frame with this seq was taken.
    Ack,
    /// `R,uptime_ms,radio_group,radio_band`: answer to `P`, with the relay's running time,
    /// the radio group its firmware uses (so the host can check the experiment's) and the
    /// band it is on (or moving to).
    Pong {
        uptime_ms: u32,
        radio_group: u8,
        radio_band: u8,
    },
    /// `D,robot,robots,x_um,y_um,heading_urad,time_us`: a pose.
    Telemetry(Telemetry),
    /// `H,robot,seq,battery_mv`: a car's heartbeat (unsolicited, the relay's own seq).
    Heartbeat(Heartbeat),
    /// `E,code`: the frame with this seq (0 if unreadable) was refused.
    Error { code: ErrorCode },
}

impl Message {
    /// The type letter on the wire.
    pub fn letter(&self) -> u8 {
        match self {
            Message::Motors { .. } => b'M',
            Message::StopAll => b'S',
            Message::Led { .. } => b'L',
            Message::Markers { .. } => b'C',
            Message::Band { .. } => b'F',
            Message::Ping => b'P',
            Message::Tick { .. } => b'T',
            Message::Place { .. } => b'W',
            Message::Ack => b'A',
            Message::Pong { .. } => b'R',
            Message::Telemetry(_) => b'D',
            Message::Heartbeat(_) => b'H',
            Message::Error { .. } => b'E',
        }
    }
}
