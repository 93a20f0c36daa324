//! Planning updates while exploring: prioritized sweeping (Moore & Atkeson 1993; Sutton &
//! Barto 2018, sec. 8.4). The moves are known from the grid (the distance metric reads
//! them too), so when an update changes a state's value V(n), the Eq. 1 update is applied
//! to the moves that lead into n, states with the largest change first, up to
//! `planning_updates` states per real step. A pocket the robot has learned as bad is
//! thereby learned as bad from its entrance too, without walking there again.
//!
//! The states wait in a bucket queue by the size of their change (`queue.rs`).

use super::learner::{Learner, Phase};
use crate::grid::Transitions;

/// A change of V smaller than this (relative; about 0.01 cells of length at gamma 0.9) is
/// not propagated: it could not change a route.
const MIN_CHANGE: f64 = 1e-3;

impl Learner<'_> {
    /// V(n) changed from `before`: queue n, so the moves into it are updated.
    pub(super) fn queue_state(&mut self, n: usize, before: f64) {
        if self.p.planning_updates == 0 || self.phase != Phase::Explore {
            return;
        }
        let now = self.q.max(n);
        if now == before {
            return;
        }
        let change = (now - before).abs() / now.abs().max(before.abs());
        if change > MIN_CHANGE {
            self.queue.push(n, change);
        }
    }

    /// Up to `budget` queued states: update every move into each (largest change first).
    pub(super) fn sweep(&mut self, budget: u32) {
        for _ in 0..budget {
            let Some(n) = self.queue.pop() else {
                break;
            };
            let vn = self.q.max(n);
            for b in 0..8 {
                let s = self.world.transitions.get(n, b);
                if s == Transitions::BLOCKED || s as usize == self.goal_i {
                    continue;
                }
                // Moves are symmetric: the opposite of b leads from s back into n.
                let (s, a) = (s as usize, (b + 4) % 8);
                self.touch(s);
                let before = self.q.max(s);
                let old = self.q.get(s, a);
                // Eq. 1 on a known move, as in `update`, bootstrapping on V(n).
                let new = old + self.p.alpha * (self.discount[a] * vn - old);
                self.q.set(s, a, new);
                // V(s) can only have changed if this entry was or now is its maximum.
                if new > before || old == before {
                    self.queue_state(s, before);
                }
            }
        }
    }
}
