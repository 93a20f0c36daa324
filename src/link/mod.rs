//! The real robot link (seed sec. 4.1, Fig. 4): the laptop talks to a micro:bit relay on USB
//! serial, which forwards commands by radio to the micro:bits on the Tiny:bit cars.
//!
//! - [`protocol`]: the line frames (`docs/protocol.md`).
//! - [`microbit`]: [`MicrobitBackend`], a [`crate::robot::Backend`] over a serial port, and
//!   [`list_ports`] for `amrlab ports`.
//! - [`emulator`]: an emulated relay and robots behind a pseudo-terminal, serving any
//!   simulated world, with fault injection.

pub mod emulator;
pub mod microbit;
pub mod protocol;

/// The radio group of `firmware/microbit/relay.ts` and `robot.ts` as shipped.
pub const DEFAULT_RADIO_GROUP: u8 = 42;

pub use emulator::{
    Emulator, EmulatorError, EmulatorOptions, EmulatorReport, Faults, run_emulator,
};
pub use microbit::{
    LinkStats, MicrobitBackend, MicrobitOptions, PortChoice, PortInfo, PoseSource, TelemetryFeed,
    emergency_stop, install_signal_stop, list_ports,
};
