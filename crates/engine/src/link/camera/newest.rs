//! The newest frames of a live camera stream, read in the background.
//!
//! A camera command writes frames at its own rate whether or not the host keeps up; read
//! one frame per control tick and the pipe's backlog would grow into seconds of latency.
//! A thread reads every frame as it comes and keeps the newest [`BACKLOG`], each stamped
//! with the instant its last byte arrived; the host takes them all when it wants a pose,
//! so the tracker still sees the cars move frame by frame.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use super::live::BACKLOG;
use crate::vision::{CapturedFrame, FrameSource};

#[derive(Default)]
struct Slot {
    frames: VecDeque<(CapturedFrame, Instant)>,
    /// Why the stream ended, once it did.
    end: Option<String>,
}

/// A stream read by a background thread; only its newest frames are kept.
pub struct NewestFrame {
    shared: Arc<(Mutex<Slot>, Condvar)>,
    stop: Arc<AtomicBool>,
}

impl NewestFrame {
    pub fn spawn(mut source: Box<dyn FrameSource + Send>) -> NewestFrame {
        let shared = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (s, halt) = (shared.clone(), stop.clone());
        std::thread::spawn(move || {
            while !halt.load(Ordering::Relaxed) {
                let next = source.next_frame();
                let (lock, ready) = &*s;
                let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
                match next {
                    Ok(Some(f)) => {
                        if slot.frames.len() == BACKLOG {
                            slot.frames.pop_front();
                        }
                        slot.frames.push_back((f, Instant::now()));
                    }
                    Ok(None) => slot.end = Some("the frame source ended".into()),
                    Err(e) => slot.end = Some(e.to_string()),
                }
                let ended = slot.end.is_some();
                ready.notify_all();
                if ended {
                    break;
                }
            }
            // Dropping the source here stops the camera command.
        });
        NewestFrame { shared, stop }
    }

    /// The frames not taken yet, oldest first, and when each arrived, waiting up to
    /// `wait` for one; empty when none came, an error once the stream ended.
    pub fn take(&self, wait: Duration) -> Result<Vec<(CapturedFrame, Instant)>, String> {
        let (lock, ready) = &*self.shared;
        let slot = lock.lock().unwrap_or_else(|p| p.into_inner());
        let (mut slot, _) = ready
            .wait_timeout_while(slot, wait, |s| s.frames.is_empty() && s.end.is_none())
            .unwrap_or_else(|p| p.into_inner());
        if slot.frames.is_empty()
            && let Some(e) = &slot.end
        {
            return Err(e.clone());
        }
        Ok(slot.frames.drain(..).collect())
    }
}

impl Drop for NewestFrame {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::{Image, PipeSource};

    #[test]
    fn hands_over_the_last_frame_then_reports_the_end() {
        let d = tempfile::tempdir().unwrap();
        let raw = d.path().join("three.rgb");
        let mut bytes = Vec::new();
        for v in [1u8, 2, 3] {
            bytes.extend(std::iter::repeat_n(v, 4 * 3 * 3));
        }
        std::fs::write(&raw, &bytes).unwrap();
        let pipe = PipeSource::spawn(&format!("cat '{}'", raw.display()), 4, 3).unwrap();
        let newest = NewestFrame::spawn(Box::new(pipe));
        // Whatever was skipped on the way, the last frame taken is the stream's last.
        let mut last: Option<Image> = None;
        loop {
            match newest.take(Duration::from_secs(5)) {
                Ok(frames) if frames.is_empty() => panic!("no frame in 5 s"),
                Ok(frames) => last = frames.into_iter().last().map(|(f, _)| f.image),
                Err(e) => {
                    assert!(e.contains("ended"), "{e}");
                    break;
                }
            }
        }
        assert_eq!(last.unwrap().pixel(0, 0), [3, 3, 3]);
    }
}
