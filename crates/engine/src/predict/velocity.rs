//! Velocities from tracked poses: what a camera gives the host is positions; the collision
//! cone (seed Eq. 15-16) needs velocities. Each robot's velocity is the least-squares slope
//! of its positions over the last `window_s` (the last two poses with a window of 0).

use nalgebra::Vector2;
use std::collections::VecDeque;

/// How far back the fastest recent velocity is remembered, s (CHOICE 1: longer than a
/// patrol's turn at a line's end, about 0.3 s at the defaults).
pub const PEAK_WINDOW_S: f64 = 1.0;

/// Recent positions of each tracked robot, and their velocity estimates.
#[derive(Debug, Clone)]
pub struct VelocityEstimator {
    window_s: f64,
    history: Vec<VecDeque<(f64, Vector2<f64>)>>,
    /// Each robot's estimates over the last [`PEAK_WINDOW_S`].
    estimates: Vec<VecDeque<(f64, Vector2<f64>)>>,
}

impl VelocityEstimator {
    pub fn new(robots: usize, window_s: f64) -> Self {
        VelocityEstimator {
            window_s: window_s.max(0.0),
            history: vec![VecDeque::new(); robots],
            estimates: vec![VecDeque::new(); robots],
        }
    }

    /// Take the positions observed at `time_s` (robot k at `positions[k]`). A time that does
    /// not advance replaces nothing: the same frame seen twice adds no information.
    pub fn observe(&mut self, time_s: f64, positions: impl IntoIterator<Item = Vector2<f64>>) {
        for (k, p) in positions.into_iter().enumerate().take(self.history.len()) {
            let h = &mut self.history[k];
            if h.back().is_some_and(|&(t, _)| time_s <= t) {
                continue;
            }
            h.push_back((time_s, p));
            // Keep what the window needs, and always the two newest poses.
            while h.len() > 2
                && h.front()
                    .is_some_and(|&(t, _)| time_s - t > self.window_s + 1e-9)
            {
                h.pop_front();
            }
            let v = self.velocity(k);
            let e = &mut self.estimates[k];
            e.push_back((time_s, v));
            while e
                .front()
                .is_some_and(|&(t, _)| time_s - t > PEAK_WINDOW_S + 1e-9)
            {
                e.pop_front();
            }
        }
    }

    /// Robot `k`'s fastest velocity estimate over the last [`PEAK_WINDOW_S`], per second.
    pub fn peak(&self, k: usize) -> Vector2<f64> {
        self.estimates
            .get(k)
            .into_iter()
            .flatten()
            .map(|&(_, v)| v)
            .fold(Vector2::zeros(), |m, v| {
                if v.norm_squared() > m.norm_squared() {
                    v
                } else {
                    m
                }
            })
    }

    /// Robot `k`'s velocity, per second (zero until it was seen twice).
    pub fn velocity(&self, k: usize) -> Vector2<f64> {
        let Some(h) = self.history.get(k) else {
            return Vector2::zeros();
        };
        if h.len() < 2 {
            return Vector2::zeros();
        }
        // The slope of x(t) and y(t) by least squares (times relative to their mean, so the
        // sums stay well conditioned after minutes of driving).
        let n = h.len() as f64;
        let t_mean = h.iter().map(|(t, _)| t).sum::<f64>() / n;
        let p_mean = h.iter().map(|(_, p)| p).sum::<Vector2<f64>>() / n;
        let (mut stt, mut stp) = (0.0, Vector2::zeros());
        for (t, p) in h {
            let dt = t - t_mean;
            stt += dt * dt;
            stp += (p - p_mean) * dt;
        }
        if stt <= 1e-18 {
            Vector2::zeros()
        } else {
            stp / stt
        }
    }

    /// Robot `k`'s newest position.
    pub fn position(&self, k: usize) -> Option<Vector2<f64>> {
        self.history.get(k).and_then(|h| h.back()).map(|&(_, p)| p)
    }
}
