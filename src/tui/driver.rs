//! The runner on its own named thread, and the pace at which the console shows it.
//!
//! Learning runs free: a planner learning on the grid moves no robot, so it never waits
//! for the console, and its CPU time is what a headless run measures. The console keeps
//! what arrived in a queue and shows it at the chosen pace: every event up to the next
//! *step* ([`is_step`]: an episode or a control tick), then one step per credit (the
//! speed's credits each frame, one for `n`, none while paused, all at full speed).
//!
//! Execution is gated: after a `Tick` ([`is_gated`]) the runner ([`GateObserver`]) waits
//! until the console has shown it, so the robots never drive ahead of the screen.
//!
//! Determinism: which events are shown after `r` credits is a function of the event
//! stream alone (the runner's own pace does not show); the scripted console waits for
//! that point ([`Runner::settle`]), so a script always sees the same screen.
//!
//! Skipping ([`Runner::skip`]): everything up to the next plan (`PlanReady`) is shown at
//! once, the ticks of an execution in between let through at the gate, and the console
//! stops at the first step after that plan (the first control tick of its execution, or
//! the next run's first episode). The gate counts the plans it passed, so a skip sent
//! while the runner is already past that plan lets nothing more through.
//!
//! Cancelling (restart, quit): the gate sets the run's [`Cancel`] flag and lets every
//! later event pass; the runner sees the flag at its next episode or control tick, stops
//! the robots and returns.

use amrlab_engine::experiment::runner::{self, Cancel, Observer, RunEvent, RunOptions};
use amrlab_engine::experiment::spec::Experiment;
use std::collections::VecDeque;
use std::sync::Mutex;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;

/// Whether the console shows this event one credit at a time.
pub fn is_step(event: &RunEvent) -> bool {
    matches!(event, RunEvent::Episode { .. } | RunEvent::Tick { .. })
}

/// Whether the runner waits, after this event, until the console has shown it: a control
/// tick (the robots drive); learning never waits.
pub fn is_gated(event: &RunEvent) -> bool {
    matches!(event, RunEvent::Tick { .. })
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
    /// The console has shown this many ticks in all: the runner may pass them.
    Allow(u64),
    /// Let every tick pass (full speed) or go back to counted releases.
    Unlimited(bool),
    /// Let every tick pass until the gate has passed this many plans in all.
    SkipTo(u64),
    /// Stop the runner.
    Cancel,
}

struct GateState {
    control: Receiver<Control>,
    /// Ticks the runner may pass (the console has shown them), and ticks sent so far.
    allowed: u64,
    ticks: u64,
    unlimited: bool,
    /// Ticks pass freely while fewer plans than this have been passed.
    skip_to: u64,
    plans: u64,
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
            Control::Allow(n) => st.allowed = st.allowed.max(n),
            Control::Unlimited(u) => st.unlimited = u,
            Control::SkipTo(n) => st.skip_to = st.skip_to.max(n),
            Control::Cancel => return false,
        }
        true
    }

    /// Wait at the gate until the console has shown the tick just sent; false when the
    /// run is cancelled (or the console is gone).
    fn pass(&self) -> bool {
        let Ok(mut st) = self.gate.lock() else {
            return false;
        };
        st.ticks += 1;
        loop {
            loop {
                match st.control.try_recv() {
                    Ok(c) if Self::apply(&mut st, c) => {}
                    Ok(_) | Err(TryRecvError::Disconnected) => return false,
                    Err(TryRecvError::Empty) => break,
                }
            }
            if st.unlimited || st.plans < st.skip_to || st.allowed >= st.ticks {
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
        if matches!(event, RunEvent::PlanReady { .. })
            && let Ok(mut st) = self.gate.lock()
        {
            st.plans += 1;
        }
        let gated = is_gated(&event);
        let sent = self
            .events
            .lock()
            .map(|tx| tx.send(event).is_ok())
            .unwrap_or(false);
        if !sent || (gated && !self.pass()) {
            self.cancel.cancel();
        }
    }
}

/// A runner thread, the console's ends of its two channels, and what arrived but is not
/// shown yet.
pub struct Runner {
    events: Receiver<RunEvent>,
    control: Sender<Control>,
    handle: Option<JoinHandle<()>>,
    arrived: VecDeque<RunEvent>,
    /// Steps the console may still show.
    credit: u64,
    /// Full speed: every step is shown as it arrives.
    unlimited: bool,
    /// While a skip is on: the number of plans shown at which it ends.
    skip_to: Option<u64>,
    /// Plans and ticks shown so far.
    plans_shown: u64,
    ticks_shown: u64,
    /// Steps shown so far.
    pub steps_shown: u64,
    /// Whether `Finished` has been shown.
    pub finished: bool,
    /// Whether the runner thread is gone (its channel closed).
    ended: bool,
    cancel: Cancel,
}

impl Runner {
    /// Start `exp` on a thread named `amrlab-runner`, one job at a time and with episode
    /// events; with `plan_trace`, the planners record their traces (what they did at
    /// each step, shown on the map), which their CPU times then include.
    pub fn start(exp: Experiment, plan_trace: bool) -> std::io::Result<Runner> {
        let (etx, erx) = mpsc::channel();
        let (ctx, crx) = mpsc::channel();
        let cancel = Cancel::default();
        let obs = GateObserver {
            events: Mutex::new(etx),
            gate: Mutex::new(GateState {
                control: crx,
                allowed: 0,
                ticks: 0,
                unlimited: false,
                skip_to: 0,
                plans: 0,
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
                    trace: plan_trace,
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
            arrived: VecDeque::new(),
            // The first step shows at once: an experiment opens at its first episode.
            credit: 1,
            unlimited: false,
            skip_to: None,
            plans_shown: 0,
            ticks_shown: 0,
            steps_shown: 0,
            finished: false,
            ended: false,
            cancel,
        })
    }

    /// Let `n` more steps be shown.
    pub fn release(&mut self, n: u64) {
        self.credit = self.credit.saturating_add(n);
    }

    /// Steps the console may still show.
    pub fn credit(&self) -> u64 {
        self.credit
    }

    /// Show every step as it arrives (full speed), or count them again.
    pub fn set_unlimited(&mut self, on: bool) {
        self.unlimited = on;
        let _ = self.control.send(Control::Unlimited(on));
    }

    /// Show everything up to the next plan, and stop at the first step after it.
    pub fn skip(&mut self) {
        self.credit = 0;
        let target = self.plans_shown + 1;
        self.skip_to = Some(target);
        let _ = self.control.send(Control::SkipTo(target));
    }

    fn skipping(&self) -> bool {
        self.skip_to.is_some()
    }

    /// Move what has arrived into the queue; with `wait`, wait for one event if none
    /// has.
    fn receive(&mut self, wait: bool) {
        loop {
            match self.events.try_recv() {
                Ok(e) => self.arrived.push_back(e),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.ended = true;
                    return;
                }
            }
        }
        if wait && self.arrived.is_empty() {
            match self.events.recv() {
                Ok(e) => self.arrived.push_back(e),
                Err(_) => self.ended = true,
            }
        }
    }

    /// Whether the next event waits for a credit.
    fn held(&self) -> bool {
        self.arrived
            .front()
            .is_some_and(|e| is_step(e) && !self.unlimited && !self.skipping() && self.credit == 0)
    }

    /// The queued events the pace allows, at most `max`.
    fn show(&mut self, max: usize) -> Vec<RunEvent> {
        let mut out = Vec::new();
        while out.len() < max && !self.held() {
            let Some(e) = self.arrived.pop_front() else {
                break;
            };
            if is_step(&e) {
                self.steps_shown += 1;
                if !self.unlimited && !self.skipping() {
                    self.credit -= 1;
                }
            }
            if is_gated(&e) {
                // The runner waits in this tick until it is shown.
                self.ticks_shown += 1;
                let _ = self.control.send(Control::Allow(self.ticks_shown));
            }
            match &e {
                RunEvent::PlanReady { .. } => {
                    self.plans_shown += 1;
                    if self.skip_to.is_some_and(|t| self.plans_shown >= t) {
                        // The skip ends showing the step after its plan.
                        self.skip_to = None;
                        self.credit = 1;
                    }
                }
                RunEvent::Finished => {
                    self.finished = true;
                    self.skip_to = None;
                }
                _ => {}
            }
            out.push(e);
        }
        out
    }

    /// What may be shown of what has arrived, without waiting (at most `max` events).
    pub fn drain(&mut self, max: usize) -> Vec<RunEvent> {
        self.receive(false);
        self.show(max)
    }

    /// Wait until the next event waits for a credit (or the run finished), and return
    /// every event shown up to there. Used by the scripted console only: only it may
    /// wait for the runner.
    pub fn settle(&mut self) -> Vec<RunEvent> {
        let mut out = Vec::new();
        loop {
            self.receive(false);
            out.extend(self.show(usize::MAX));
            if self.finished || self.held() {
                return out;
            }
            if self.ended {
                self.finished = true;
                return out;
            }
            self.receive(true);
        }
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
        let mut r = Runner::start(fig1(1), false).expect("thread");
        let first = r.settle();
        assert!(matches!(first[0], RunEvent::Started { .. }));
        assert_eq!(first.iter().filter(|e| is_step(e)).count(), 1);
        r.release(5);
        let more = r.settle();
        assert_eq!(more.iter().filter(|e| is_step(e)).count(), 5);
        assert_eq!(r.steps_shown, 6);
        r.set_unlimited(true);
        let rest = r.settle();
        assert!(r.finished);
        assert!(matches!(rest.last(), Some(RunEvent::Finished)));
    }

    #[test]
    fn a_skip_stops_at_the_first_step_after_the_next_plan() {
        let mut r = Runner::start(fig1(2), false).expect("thread");
        r.settle();
        r.release(3);
        r.skip();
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
        assert_eq!(r.credit(), 0);
        r.release(2);
        let more = r.settle();
        assert_eq!(more.iter().filter(|e| is_step(e)).count(), 2);
    }

    #[test]
    fn dropping_cancels_the_thread() {
        let mut r = Runner::start(fig1(3), false).expect("thread");
        r.settle();
        let handle = r.handle.take().expect("handle");
        drop(r);
        handle
            .join()
            .expect("cancelled thread ends without a panic");
    }
}
