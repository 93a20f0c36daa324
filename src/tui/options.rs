//! How the console was started: the options tests and scripts change, and the smallest
//! terminal it draws in.

use std::path::PathBuf;

/// The smallest terminal the console draws in.
pub const MIN_SIZE: (u16, u16) = (80, 24);

/// How the console was started; tests and scripts change these.
#[derive(Clone)]
pub struct Options {
    /// Scripted console: the runner is stepped in lock-step (each release is waited for),
    /// and nothing depends on the wall clock.
    pub sync: bool,
    /// Hide time-dependent numbers (elapsed, CPU seconds) so screens are reproducible.
    pub frozen_clock: bool,
    /// Where `s` writes (`<save_root>/<name>-<seed>/`).
    pub save_root: PathBuf,
    /// micro:bit serial ports (paths), most likely first.
    pub find_ports: fn() -> Vec<String>,
    /// The serial port `b` switches to (`amrlab tui --port PATH`); else the first found.
    pub port: Option<PathBuf>,
    /// Drive the link `b` opens in lockstep with an emulator (`amrlab tui --lockstep`).
    pub lockstep: bool,
    /// Record the planners' traces to show on the map (`amrlab tui --plan-trace`): DOQL's
    /// strongest distortion on the grid walk, DMMTQL's virtual target. Off, the CPU times
    /// are those of a headless run; on, they include the recording.
    pub plan_trace: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            sync: false,
            frozen_clock: false,
            save_root: PathBuf::from("results"),
            find_ports: microbit_ports,
            port: None,
            lockstep: false,
            plan_trace: false,
        }
    }
}

/// The micro:bits among [`amrlab_engine::link::list_ports`] (USB 0D28:0204).
pub fn microbit_ports() -> Vec<String> {
    amrlab_engine::link::list_ports()
        .into_iter()
        .filter(|p| p.is_microbit)
        .map(|p| p.path)
        .collect()
}
