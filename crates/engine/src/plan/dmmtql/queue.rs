//! The priority queue of prioritized sweeping (`sweep.rs`): a bucket queue on the binary
//! exponent of the relative change. A push and a pop cost O(1), "largest first" holds to
//! within a factor of 2, and within a bucket the state queued first goes first (spreading
//! like a breadth-first search; last in, first out sent the values of the zero table down
//! long winding chains).

use std::collections::VecDeque;

/// Buckets by binary exponent of the change: 2^-10 (just under MIN_CHANGE) .. 2^1.
const BUCKETS: usize = 12;
const LOWEST_EXPONENT: i64 = -10;

/// States waiting for their predecessors to be updated, by size of their change.
#[derive(Debug, Default)]
pub(super) struct Queue {
    buckets: [VecDeque<u32>; BUCKETS],
    /// Per state: 1 + the bucket it waits in, 0 when not queued.
    queued: Vec<u8>,
}

impl Queue {
    pub fn new(states: usize) -> Self {
        Queue {
            buckets: Default::default(),
            queued: vec![0; states],
        }
    }

    pub fn clear(&mut self) {
        for b in &mut self.buckets {
            b.clear();
        }
        self.queued.fill(0);
    }

    /// Queue `n` with `change`, or move it up if it waits with a smaller one (the old
    /// entry is skipped when popped).
    pub(super) fn push(&mut self, n: usize, change: f64) {
        let exponent = ((change.to_bits() >> 52) & 0x7ff) as i64 - 1023;
        let b = (exponent - LOWEST_EXPONENT).clamp(0, BUCKETS as i64 - 1) as usize;
        if usize::from(self.queued[n]) < b + 1 {
            self.queued[n] = b as u8 + 1;
            self.buckets[b].push_back(n as u32);
        }
    }

    /// The state with the largest change.
    pub(super) fn pop(&mut self) -> Option<usize> {
        for b in (0..BUCKETS).rev() {
            while let Some(n) = self.buckets[b].pop_front() {
                let n = n as usize;
                if usize::from(self.queued[n]) == b + 1 {
                    self.queued[n] = 0;
                    return Some(n);
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_change_comes_first_and_a_state_waits_once() {
        let mut q = Queue::new(4);
        q.push(0, 0.004);
        q.push(1, 0.5);
        q.push(2, 0.02);
        q.push(0, 0.3); // moves 0 up; its old entry is skipped
        q.push(1, 0.01); // smaller than what 1 waits with: ignored
        let order: Vec<usize> = std::iter::from_fn(|| q.pop()).collect();
        assert_eq!(order, [1, 0, 2]);
        assert_eq!(q.pop(), None);
    }
}
