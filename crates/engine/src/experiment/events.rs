//! What the runner tells its observers, and how it is told to run: the events, the
//! observer trait, the options and the cancel flag.

use super::results::RunRecord;
use crate::exec::TickRecord;
use crate::plan::{Episode, Plan, TraceStep};
use crate::robot::LinkStatus;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// What the runner tells its observers, in order per (planner, run). Every `run` counts
/// from 1, as in every output.
#[derive(Debug, Clone)]
pub enum RunEvent {
    Started {
        planners: Vec<String>,
        runs: u32,
    },
    Episode {
        planner: usize,
        run: u32,
        episode: Episode,
    },
    /// The plan of `learn`; on a dynamic map `RunFinished`'s record holds the cells
    /// walked. `trace` is filled only with [`RunOptions::trace`].
    PlanReady {
        planner: usize,
        run: u32,
        plan: Plan,
        trace: Vec<TraceStep>,
    },
    /// One control tick of the execution (only with [`RunOptions::tick_events`]).
    Tick {
        planner: usize,
        run: u32,
        tick: TickRecord,
    },
    /// The state of the robot link of the execution in progress: sent after the backend
    /// opened (or failed to), every [`LINK_EVENT_TICKS`] control ticks, and at the end of
    /// the execution. The console's status bar shows it.
    Link(LinkStatus),
    /// Something the user should know (each distinct text once per experiment run).
    Warning(String),
    /// Boxed: a record with its series is far larger than the other events.
    RunFinished {
        record: Box<RunRecord>,
    },
    Finished,
}

/// Control ticks between two [`RunEvent::Link`] events (1 s at the default 20 Hz).
pub const LINK_EVENT_TICKS: u64 = 20;

/// Receives events, possibly from several worker threads at once.
pub trait Observer: Sync {
    fn on_event(&self, event: RunEvent);
}

/// An observer that ignores everything.
pub struct Quiet;

impl Observer for Quiet {
    fn on_event(&self, _: RunEvent) {}
}

/// A flag that stops a run: the runner checks it between episodes and control ticks, the
/// planners inside their long loops (episodes, swarms, searches), stops the robots, and
/// returns the runs that finished.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl From<Arc<AtomicBool>> for Cancel {
    /// A cancel flag that something else sets too (a signal handler).
    fn from(flag: Arc<AtomicBool>) -> Self {
        Cancel(flag)
    }
}

impl Cancel {
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    /// Make this the cancel flag of the calling thread's long loops while the scope lives
    /// (see `crate::cancel`).
    pub(crate) fn scope(&self) -> crate::cancel::Scope {
        crate::cancel::scope(Arc::clone(&self.0))
    }
}

#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads; 1 runs the jobs in order on the calling thread. A backend that
    /// needs exclusive access (the micro:bit link) always runs one job at a time.
    pub threads: usize,
    /// Send an `Episode` event per learning episode (the console's learning curve).
    pub episode_events: bool,
    /// Record per-step traces (modes, distortions, virtual targets) for `PlanReady`.
    pub trace: bool,
    /// Send a `Tick` event per control tick of the execution (`--trace`, the console).
    pub tick_events: bool,
    pub cancel: Cancel,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            episode_events: false,
            trace: false,
            tick_events: false,
            cancel: Cancel::default(),
        }
    }
}
