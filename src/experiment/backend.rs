//! Which robots an experiment executes on: the `[robot]` table, and opening that backend
//! for one run. The same planners and controllers drive both kinds (DESIGN.md).

use super::execute::{
    ExecWorld, ExecutionParams, sim_backend, sim_backend_with_phases, start_poses,
};
use super::spec::Experiment;
use crate::grid::Cell;
use crate::link::{MicrobitBackend, MicrobitOptions, PortChoice};
use crate::robot::sim::SimBackend;
use crate::robot::{Backend, BackendError};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether the "cannot place robots" warning was printed (once per process).
static PLACE_WARNED: AtomicBool = AtomicBool::new(false);

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// Simulated Tiny:bits (`robot::sim`).
    #[default]
    Sim,
    /// Real robots through a micro:bit relay on a serial port (`link::microbit`).
    Microbit,
}

impl BackendKind {
    pub fn as_str(self) -> &'static str {
        match self {
            BackendKind::Sim => "sim",
            BackendKind::Microbit => "microbit",
        }
    }
}

/// The `[robot]` table.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSpec {
    /// `"sim"` or `"microbit"`.
    pub backend: BackendKind,
    /// Serial port of the micro:bit relay; absent = found by its USB id (0D28:0204).
    pub port: Option<PathBuf>,
    /// Serial speed, baud (115200, the relay firmware's).
    pub baud: u32,
    /// Radio group the relay must report; absent = not checked.
    pub radio_group: Option<u8>,
    /// Drive an emulator in lockstep (`amrlab emulate --lockstep`): the world advances
    /// only when the host says, so runs are reproducible. Never for real hardware.
    pub lockstep: bool,
}

impl Default for RobotSpec {
    fn default() -> Self {
        RobotSpec {
            backend: BackendKind::Sim,
            port: None,
            baud: crate::link::microbit::DEFAULT_BAUD,
            radio_group: None,
            lockstep: false,
        }
    }
}

impl RobotSpec {
    pub fn microbit_options(&self) -> MicrobitOptions {
        let mut o = MicrobitOptions::new(match &self.port {
            Some(p) => PortChoice::Path(p.clone()),
            None => PortChoice::Auto,
        });
        o.baud = self.baud;
        o.radio_group = self.radio_group;
        o.lockstep = self.lockstep;
        o
    }

    /// A backend for one run of `path`, its robots at the run's [`start_poses`] (patrol k
    /// at `phases[k]` of its cycle). The simulator is built fresh with the run's seed; the
    /// micro:bit link is opened anew (and stopped when dropped) and its robots placed (`W`
    /// frames, which only the emulator carries out: on real hardware the refusal is a
    /// warning on stderr, printed once, and the cars start wherever they were put by hand).
    /// A link lost while placing fails.
    pub fn open(
        &self,
        path: &[Cell],
        world: &ExecWorld,
        params: &ExecutionParams,
        seed: u64,
        phases: &[f64],
    ) -> Result<Box<dyn Backend>, BackendError> {
        match self.backend {
            BackendKind::Sim => Ok(Box::new(sim_backend_with_phases(
                path, world, params, seed, phases,
            ))),
            BackendKind::Microbit => {
                let mut b = MicrobitBackend::open(self.microbit_options())?;
                match b.place(&start_poses(path, world, params, phases)) {
                    Ok(()) => {}
                    Err(e @ BackendError::LinkLost(_)) => return Err(e),
                    Err(e) => {
                        if !PLACE_WARNED.swap(true, Ordering::Relaxed) {
                            eprintln!(
                                "warning: {e}; put the robots at each run's start by hand \
                                 (this warning is shown once)"
                            );
                        }
                    }
                }
                Ok(Box::new(b))
            }
        }
    }
}

/// The world an emulated relay serves for `amrlab emulate`: the experiment's map and
/// robots, the AMR on the start cell facing along the A* route, the patrols at their
/// lines' starts. The host places the robots for each run.
pub fn emulated_world(exp: &Experiment) -> SimBackend {
    let patrols = exp.patrol_lines();
    let world = ExecWorld {
        grid: &exp.world.grid,
        cell_size_m: exp.cell_size_m,
        patrols: &patrols,
    };
    let route = crate::plan::astar::AStar::new(exp.world.grid.len())
        .search(
            &exp.world.transitions,
            &exp.world.grid,
            exp.world.start,
            exp.world.goal,
        )
        .map(|(_, p)| p)
        .unwrap_or_else(|| vec![exp.world.start]);
    let params = exp.execution.clone().unwrap_or_default();
    sim_backend(&route, &world, &params, exp.seed)
}
