//! The real robot link (seed sec. 4.1, Fig. 4): the laptop talks to a micro:bit relay on USB
//! serial, which forwards commands by radio to the micro:bits on the Tiny:bit cars.
//!
//! - [`protocol`]: the line frames (`docs/protocol.md`).
//! - [`microbit`]: [`MicrobitBackend`], a [`crate::robot::Backend`] over a serial port
//!   (with the cars' heartbeats, marker colours and radio band as inherent methods), and
//!   [`list_ports`] for `amrlab ports`.
//! - [`emulator`]: an emulated relay and robots behind a pseudo-terminal, serving any
//!   simulated world, with fault injection.
//! - [`rig`]: measuring the camera's delay and each car's drive train (`amrlab rig`).

pub mod camera;
pub mod emulator;
pub mod microbit;
pub mod protocol;
pub mod rig;

/// The radio group of `firmware/microbit/relay/main.ts` and `robot/main.ts` as shipped.
pub const DEFAULT_RADIO_GROUP: u8 = 42;

/// The radio band relay and cars start on: 2476 MHz (the micro:bit tunes 2400 + band
/// MHz). Wi-Fi channels 1, 6 and 11, the usual non-overlapping set, span 2401-2423,
/// 2426-2448 and 2451-2473 MHz; 2476 is clear of all three and has only one Wi-Fi
/// neighbour (the gaps at 2424-2425 and 2449-2450 have two, and 2450 is where microwave
/// ovens radiate), and it keeps 4 MHz from Bluetooth advertising channel 39 (2480) and 7
/// MHz below the band's 2483.5 MHz edge. Where channels 12 and 13 are used, pick another
/// band (`MicrobitOptions::radio_band`). docs/protocol.md, "Radio band".
pub const DEFAULT_RADIO_BAND: u8 = 76;

pub use camera::CameraPoses;
pub use emulator::{
    CameraOptions, CameraRealism, EmulatedCars, Emulator, EmulatorError, EmulatorOptions,
    EmulatorReport, Faults, run_emulator,
};
pub use microbit::{
    CarStatus, LinkStats, MicrobitBackend, MicrobitOptions, PortChoice, PortInfo, ReadyCheck,
    TelemetryFault, TelemetryFeed, TelemetryLimits, emergency_stop, halt, halted,
    install_signal_stop, keep_running_on_signals, list_ports,
};
pub use protocol::Rgb;
