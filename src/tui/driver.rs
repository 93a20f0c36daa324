//! The runner on its own named thread, behind a gate.
//!
//! [`GateObserver`] forwards every [`RunEvent`] over a std mpsc channel to the console and,
//! after a *step* event (an `Episode` now; a `Tick` once execution lands, see
//! [`is_step`]), blocks until the console has released it over the control channel. The
//! console releases steps at the chosen speed (or all of them at full speed), one for
//! `n`, none while paused. So the runner never runs ahead of what the user asked for, and
//! the console never waits for learning.
//!
//! Determinism: after the console has released `r` steps in total, the runner stops
//! inside step event number `r` (0-based), having sent exactly the events before it; the
//! scripted console waits for that point ([`Runner::settle`]), so a script always sees
//! the same events.
//!
//! Skipping ([`Control::Skip`]): the gate lets every step pass until the next plan
//! (`PlanReady`: the rest of an execution and the next learning at full speed), then
//! stops inside the first step after it (the first control tick of that plan's
//! execution, or the next run's first episode), whatever was released before.
//!
//! Cancelling (restart, quit): the gate sets the run's [`Cancel`] flag and lets every
//! later event pass; the runner sees the flag at its next episode or control tick, stops
//! the robots and returns.

use amrlab_engine::experiment::runner::{self, Cancel, Observer, RunEvent, RunOptions};
use amrlab_engine::experiment::spec::Experiment;
use std::sync::Mutex;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;

/// Whether the runner waits for a release after this event. The lead adds `Tick` here.
pub fn is_step(event: &RunEvent) -> bool {
    matches!(event, RunEvent::Episode { .. } | RunEvent::Tick { .. })
}

/// The runner thread's name: the console's panic hook tells it apart by this.
pub const RUNNER_THREAD: &str = "amrlab-runner";

static RUNNER_PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Keep the message of a panic on the runner thread, to show once the console is closed.
pub fn note_runner_panic(message: String) {
    if let Ok(mut slot) = RUNNER_PANIC.lock() {
        slot.get_or_insert(message);
    }
}

/// The runner thread's panic message, if it had one.
pub fn take_runner_panic() -> Option<String> {
    RUNNER_PANIC.lock().ok().and_then(|mut slot| slot.take())
}

/// From the console to the gate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Let this many more step events pass.
    Release(u64),
    /// Let every step pass (full speed) or go back to counted releases.
    Unlimited(bool),
    /// Let every step pass up to the next plan, then stop at the step after it.
    Skip,
    /// Stop the runner.
    Cancel,
}

struct GateState {
    control: Receiver<Control>,
    budget: u64,
    unlimited: bool,
    /// Passing every step until the next plan.
    skipping: bool,
}

/// The observer the console hands to the runner.
pub struct GateObserver {
    events: Mutex<Sender<RunEvent>>,
    gate: Mutex<GateState>,
    cancel: Cancel,
}

impl GateObserver {
    /// Apply a control; false when it cancels.
    fn apply(st: &mut GateState, c: Control) -> bool {
        match c {
            Control::Release(n) => st.budget = st.budget.saturating_add(n),
            Control::Unlimited(u) => st.unlimited = u,
            Control::Skip => {
                st.skipping = true;
                st.budget = 0;
            }
            Control::Cancel => return false,
        }
        true
    }

    /// Wait at the gate until this step is released; false when the run is cancelled (or
    /// the console is gone).
    fn pass(&self) -> bool {
        let Ok(mut st) = self.gate.lock() else {
            return false;
        };
        loop {
            loop {
                match st.control.try_recv() {
                    Ok(c) if Self::apply(&mut st, c) => {}
                    Ok(_) | Err(TryRecvError::Disconnected) => return false,
                    Err(TryRecvError::Empty) => break,
                }
            }
            if st.unlimited || st.skipping {
                return true;
            }
            if st.budget > 0 {
                st.budget -= 1;
                return true;
            }
            match st.control.recv() {
                Ok(c) if Self::apply(&mut st, c) => {}
                _ => return false,
            }
        }
    }
}

impl Observer for GateObserver {
    fn on_event(&self, event: RunEvent) {
        if self.cancel.is_cancelled() {
            return;
        }
        let step = is_step(&event);
        if matches!(event, RunEvent::PlanReady { .. })
            && let Ok(mut st) = self.gate.lock()
        {
            // The skip ends here: the next step waits for a release.
            while let Ok(c) = st.control.try_recv() {
                if !Self::apply(&mut st, c) {
                    self.cancel.cancel();
                    return;
                }
            }
            st.skipping = false;
        }
        let sent = self
            .events
            .lock()
            .map(|tx| tx.send(event).is_ok())
            .unwrap_or(false);
        if !sent || (step && !self.pass()) {
            self.cancel.cancel();
        }
    }
}

/// A runner thread and the console's ends of its two channels.
pub struct Runner {
    events: Receiver<RunEvent>,
    control: Sender<Control>,
    handle: Option<JoinHandle<()>>,
    /// Steps released so far (counted releases only).
    pub released: u64,
    /// Step events received so far.
    pub steps_seen: u64,
    /// Whether `Finished` has arrived.
    pub finished: bool,
    /// Full speed: every step is released.
    unlimited: bool,
    /// A skip was sent and its plan has not arrived yet.
    pub skipping: bool,
    cancel: Cancel,
}

impl Runner {
    /// Start `exp` on a thread named `amrlab-runner`, one job at a time and with episode
    /// events, gated (nothing is released yet).
    pub fn start(exp: Experiment) -> std::io::Result<Runner> {
        let (etx, erx) = mpsc::channel();
        let (ctx, crx) = mpsc::channel();
        let cancel = Cancel::default();
        let obs = GateObserver {
            events: Mutex::new(etx),
            gate: Mutex::new(GateState {
                control: crx,
                budget: 0,
                unlimited: false,
                skipping: false,
            }),
            cancel: cancel.clone(),
        };
        let run_cancel = cancel.clone();
        let handle = std::thread::Builder::new()
            .name(RUNNER_THREAD.into())
            .spawn(move || {
                let opts = RunOptions {
                    threads: 1,
                    episode_events: true,
                    trace: true,
                    tick_events: true,
                    cancel: run_cancel,
                };
                let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    runner::run(&exp, &opts, &obs);
                }));
                if let Err(payload) = outcome {
                    // A real panic: the console's hook kept its message (headless, the
                    // default hook printed it); keep one here too, so that the scripted
                    // console fails instead of showing the last screen as a result.
                    let text = payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "a panic".into());
                    note_runner_panic(text);
                    let _ = obs
                        .events
                        .lock()
                        .map(|tx| tx.send(RunEvent::Finished).is_ok());
                }
            })?;
        Ok(Runner {
            events: erx,
            control: ctx,
            handle: Some(handle),
            released: 0,
            steps_seen: 0,
            finished: false,
            unlimited: false,
            skipping: false,
            cancel,
        })
    }

    pub fn send(&mut self, c: Control) {
        match c {
            Control::Release(n) => self.released = self.released.saturating_add(n),
            Control::Unlimited(u) => self.unlimited = u,
            Control::Skip => self.skipping = true,
            Control::Cancel => {}
        }
        let _ = self.control.send(c);
    }

    /// Steps released but not yet seen.
    pub fn outstanding(&self) -> u64 {
        self.released.saturating_sub(self.steps_seen)
    }

    fn note(&mut self, e: &RunEvent) {
        if is_step(e) {
            self.steps_seen += 1;
        }
        match e {
            RunEvent::PlanReady { .. } if self.skipping => {
                // Every step so far passed; the runner stops inside the next one.
                self.skipping = false;
                self.released = self.steps_seen;
            }
            RunEvent::Finished => {
                self.finished = true;
                self.skipping = false;
            }
            _ => {}
        }
    }

    /// Every event that has arrived, without waiting.
    pub fn drain(&mut self, max: usize) -> Vec<RunEvent> {
        let mut out = Vec::new();
        while out.len() < max {
            match self.events.try_recv() {
                Ok(e) => {
                    self.note(&e);
                    out.push(e);
                }
                Err(_) => break,
            }
        }
        out
    }

    /// Wait until the runner has stopped at the gate after the released steps (or has
    /// finished), and return every event up to there. Used by the scripted console only:
    /// only it may wait for the runner.
    pub fn settle(&mut self) -> Vec<RunEvent> {
        let mut out = Vec::new();
        while !self.finished
            && (self.unlimited || self.skipping || self.steps_seen <= self.released)
        {
            match self.events.recv() {
                Ok(e) => {
                    self.note(&e);
                    out.push(e);
                }
                Err(_) => {
                    self.finished = true;
                }
            }
        }
        out.extend(self.drain(usize::MAX));
        out
    }
}

impl Drop for Runner {
    fn drop(&mut self) {
        self.cancel.cancel();
        let _ = self.control.send(Control::Cancel);
        // Do not join: a runner inside a long A* would hold the console up. It ends at
        // its next event.
        let _ = self.handle.take();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use amrlab_engine::experiment::spec;
    use std::path::Path;

    fn fig1(runs: u32) -> Experiment {
        let mut e = spec::load(Path::new("experiments/fig1.toml")).expect("fig1 loads");
        e.runs = runs;
        e
    }

    #[test]
    fn released_steps_are_exact() {
        let mut r = Runner::start(fig1(1)).expect("thread");
        let first = r.settle();
        assert!(matches!(first[0], RunEvent::Started { .. }));
        assert_eq!(first.iter().filter(|e| is_step(e)).count(), 1);
        r.send(Control::Release(5));
        let more = r.settle();
        assert_eq!(more.iter().filter(|e| is_step(e)).count(), 5);
        assert_eq!(r.steps_seen, 6);
        r.send(Control::Unlimited(true));
        let rest = r.settle();
        assert!(r.finished);
        assert!(matches!(rest.last(), Some(RunEvent::Finished)));
    }

    #[test]
    fn a_skip_stops_at_the_first_step_after_the_next_plan() {
        let mut r = Runner::start(fig1(2)).expect("thread");
        r.settle();
        r.send(Control::Release(3));
        r.send(Control::Skip);
        let events = r.settle();
        let plan = events
            .iter()
            .position(|e| matches!(e, RunEvent::PlanReady { run: 1, .. }))
            .expect("the plan of run 1");
        // fig1 has no [execution]: the step after the plan is run 2's first episode.
        let after: Vec<&RunEvent> = events[plan..].iter().filter(|e| is_step(e)).collect();
        assert_eq!(
            after.len(),
            1,
            "stopped inside the first step after the plan"
        );
        assert!(matches!(after[0], RunEvent::Episode { run: 2, .. }));
        assert_eq!(r.outstanding(), 0);
        r.send(Control::Release(2));
        let more = r.settle();
        assert_eq!(more.iter().filter(|e| is_step(e)).count(), 2);
    }

    #[test]
    fn dropping_cancels_the_thread() {
        let mut r = Runner::start(fig1(3)).expect("thread");
        r.settle();
        let handle = r.handle.take().expect("handle");
        drop(r);
        handle
            .join()
            .expect("cancelled thread ends without a panic");
    }
}
