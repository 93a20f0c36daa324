//! The headless progress bar: finished runs of the total, and the learning episodes and
//! control ticks of the runs in progress, so it moves between runs too. Also collects the
//! ticks of `--trace`.

use amrlab_engine::exec::TickRecord;
use amrlab_engine::experiment::runner::{Observer, RunEvent};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Steps of the runs so far.
#[derive(Debug, Default)]
pub struct Steps {
    pub episodes: AtomicU64,
    pub ticks: AtomicU64,
}

impl Steps {
    pub fn text(&self) -> String {
        format!(
            "{} episodes, {} ticks",
            self.episodes.load(Ordering::Relaxed),
            self.ticks.load(Ordering::Relaxed)
        )
    }
}

/// The observer of a headless run.
pub struct HeadlessObserver {
    pub bar: Option<indicatif::ProgressBar>,
    pub steps: std::sync::Arc<Steps>,
    /// (planner, run, tick) of every tick, for `--trace`.
    pub ticks: Option<Mutex<Vec<(usize, u32, TickRecord)>>>,
}

impl HeadlessObserver {
    /// A bar over `total` runs on stderr when it is a terminal (a script's log should not
    /// fill with redraws), redrawn every 100 ms.
    pub fn new(total: u64, name: String, trace: bool) -> HeadlessObserver {
        let steps = std::sync::Arc::new(Steps::default());
        let bar = std::io::stderr()
            .is_terminal()
            .then(|| bar(total, name, &steps));
        HeadlessObserver {
            bar,
            steps,
            ticks: trace.then(|| Mutex::new(Vec::new())),
        }
    }

    /// Whether the runner should send the step events the bar counts.
    pub fn wants_steps(&self) -> bool {
        self.bar.is_some()
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

fn bar(total: u64, name: String, steps: &std::sync::Arc<Steps>) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(total);
    let counted = std::sync::Arc::clone(steps);
    let template = "{msg} [{bar:30}] {pos}/{len} runs, {steps}, {elapsed} elapsed, ~{eta} left";
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        b.set_style(
            style
                .with_key(
                    "steps",
                    move |_: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = w.write_str(&counted.text());
                    },
                )
                .progress_chars("=> "),
        );
    }
    b.set_message(name);
    b.enable_steady_tick(Duration::from_millis(100));
    b
}

impl Observer for HeadlessObserver {
    fn on_event(&self, event: RunEvent) {
        match event {
            RunEvent::Tick { planner, run, tick } => {
                self.steps.ticks.fetch_add(1, Ordering::Relaxed);
                if let Some(ticks) = &self.ticks
                    && let Ok(mut v) = ticks.lock()
                {
                    v.push((planner, run, tick));
                }
            }
            RunEvent::Episode { .. } => {
                self.steps.episodes.fetch_add(1, Ordering::Relaxed);
            }
            RunEvent::Warning(text) => match &self.bar {
                Some(bar) => bar.println(format!("warning: {text}")),
                None => eprintln!("warning: {text}"),
            },
            RunEvent::RunFinished { .. } => {
                if let Some(bar) = &self.bar {
                    bar.inc(1);
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use amrlab_engine::plan::Episode;

    #[test]
    fn steps_count_between_finished_runs() {
        let p = HeadlessObserver {
            bar: Some(indicatif::ProgressBar::hidden()),
            steps: Default::default(),
            ticks: None,
        };
        for i in 0..3 {
            p.on_event(RunEvent::Episode {
                planner: 0,
                run: 1,
                episode: Episode {
                    n: i + 1,
                    steps: 10,
                    reached: false,
                },
            });
        }
        assert_eq!(p.steps.text(), "3 episodes, 0 ticks");
        assert_eq!(p.bar.as_ref().unwrap().position(), 0);
    }
}
