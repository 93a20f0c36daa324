//! The Q-table of seed Eq. 1: one row of 8 action values per grid cell.

use crate::Rng;
use rand::RngExt;

#[derive(Debug, Clone, PartialEq)]
pub struct QTable {
    /// One row of 8 action values per state: a row is one bounds check, not eight.
    q: Vec<[f64; 8]>,
}

impl QTable {
    pub fn new(states: usize) -> Self {
        QTable {
            q: vec![[0.0; 8]; states],
        }
    }

    #[inline]
    pub fn row(&self, s: usize) -> &[f64; 8] {
        &self.q[s]
    }

    #[inline]
    pub fn get(&self, s: usize, a: usize) -> f64 {
        self.q[s][a]
    }

    #[inline]
    pub fn set(&mut self, s: usize, a: usize, v: f64) {
        self.q[s][a] = v;
    }

    #[inline]
    pub fn max(&self, s: usize) -> f64 {
        self.q[s].iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The first action with the highest value (ties go to the fixed move order).
    #[inline]
    pub fn argmax_first(&self, s: usize) -> usize {
        let row = &self.q[s];
        let mut best = 0;
        for a in 1..8 {
            if row[a] > row[best] {
                best = a;
            }
        }
        best
    }

    /// The highest-valued action, ties broken uniformly at random (docs/algorithms.md, QL: else a
    /// zero table never moves). The RNG is touched only when there is a tie: then it
    /// draws k in 0..ties and the k-th tied action (in the move order) is taken.
    #[inline]
    pub fn argmax_random(&self, s: usize, rng: &mut Rng) -> usize {
        let row = &self.q[s];
        let mut best = row[0];
        let mut mask = 1u32;
        for (a, &v) in row.iter().enumerate().skip(1) {
            if v > best {
                best = v;
                mask = 1 << a;
            } else if v == best {
                mask |= 1 << a;
            }
        }
        let ties = mask.count_ones();
        if ties > 1 {
            // Drop the k lowest tied actions.
            for _ in 0..rng.random_range(0..ties) {
                mask &= mask - 1;
            }
        }
        mask.trailing_zeros() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn random_ties_cover_all_best_actions() {
        let mut t = QTable::new(1);
        t.set(0, 2, 1.0);
        t.set(0, 5, 1.0);
        let mut rng = Rng::seed_from_u64(7);
        let mut seen = [0; 8];
        for _ in 0..200 {
            seen[t.argmax_random(0, &mut rng)] += 1;
        }
        assert!(seen[2] > 50 && seen[5] > 50);
        assert_eq!(seen.iter().sum::<i32>(), seen[2] + seen[5]);
        assert_eq!(t.argmax_first(0), 2);
        assert_eq!(t.max(0), 1.0);
    }
}
