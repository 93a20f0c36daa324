//! The plan field's search frontier (`rejoin::PlanField::new`): a bucket queue that pops
//! in exactly a binary heap's order, cheapest first and ties by the lower cell index, so
//! that every settled cell and its next cell are the same as a heap's search gives.
//!
//! Every move costs at least [`UNIT`] (Eq. 5 on the grid: 1 or sqrt 2), so a cell taken
//! from bucket b (costs in [b, b + 1) units) pushes only into later buckets: a bucket is
//! complete when the search reaches it, and one sort orders it. A heap pays a sift of
//! some log2 n comparisons at every push and pop; on a map of a thousand cells the field
//! was a fifth of an execution's online decisions.

use std::cmp::Ordering;

/// The cheapest move, and the width of a bucket.
const UNIT: f64 = 1.0;

/// A frontier entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Entry {
    pub cost: f64,
    pub cell: usize,
}

impl Entry {
    /// The order entries are taken in: cheaper first, then the lower cell.
    fn first(&self, o: &Self) -> Ordering {
        self.cost
            .total_cmp(&o.cost)
            .then_with(|| self.cell.cmp(&o.cell))
    }
}

#[derive(Debug, Default)]
pub(super) struct Frontier {
    /// Entries by bucket (whole units of cost) not yet reached.
    buckets: Vec<Vec<Entry>>,
    /// The next bucket to sort.
    next: usize,
    /// The bucket being taken, in order, and how far.
    current: Vec<Entry>,
    taken: usize,
    /// Emptied buckets' vectors, for buckets not yet started: a search fills some hundred
    /// buckets, each would grow its own vector from nothing.
    spare: Vec<Vec<Entry>>,
}

impl Frontier {
    fn bucket(cost: f64) -> usize {
        // Costs are finite and not negative: a cast is the floor.
        (cost / UNIT) as usize
    }

    /// Add an entry: one of the search's seeds, or a cell relaxed from the entry last
    /// taken (then at least [`UNIT`] dearer, so in a later bucket).
    pub(super) fn push(&mut self, e: Entry) {
        let b = Self::bucket(e.cost);
        if b < self.next {
            // Not a move's relaxation (a seed pushed late): keep the order anyway.
            let rest = &mut self.current[self.taken..];
            let at = rest.partition_point(|x| x.first(&e) == Ordering::Less);
            self.current.insert(self.taken + at, e);
            return;
        }
        if b >= self.buckets.len() {
            self.buckets.resize_with(b + 1, Vec::new);
        }
        let bucket = &mut self.buckets[b];
        if bucket.capacity() == 0 {
            *bucket = self.spare.pop().unwrap_or_else(|| Vec::with_capacity(16));
        }
        bucket.push(e);
    }

    /// The cheapest entry left (ties: the lower cell).
    pub(super) fn pop(&mut self) -> Option<Entry> {
        while self.taken == self.current.len() {
            let b = self.next;
            if b >= self.buckets.len() {
                return None;
            }
            self.next += 1;
            let taken = std::mem::take(&mut self.buckets[b]);
            let mut done = std::mem::replace(&mut self.current, taken);
            if done.capacity() > 0 {
                done.clear();
                self.spare.push(done);
            }
            self.current.sort_unstable_by(Entry::first);
            self.taken = 0;
        }
        self.taken += 1;
        Some(self.current[self.taken - 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use std::collections::BinaryHeap;

    /// The heap order it replaces, written out on its own: the greatest pops first, so
    /// the cheaper is the greater, and of equal costs the lower cell.
    #[derive(PartialEq)]
    struct Heaped(Entry);
    impl Eq for Heaped {}
    impl Ord for Heaped {
        fn cmp(&self, o: &Self) -> Ordering {
            o.0.cost
                .total_cmp(&self.0.cost)
                .then_with(|| o.0.cell.cmp(&self.0.cell))
        }
    }
    impl PartialOrd for Heaped {
        fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
            Some(self.cmp(o))
        }
    }

    /// A Dijkstra-like run: seeds, then each popped entry pushes a few dearer ones (by 1
    /// or sqrt 2, with ties and equal costs): both queues pop the same sequence.
    #[test]
    fn pops_in_a_binary_heaps_order() {
        let mut rng = crate::Rng::seed_from_u64(3);
        let mut total = 0;
        for _ in 0..50 {
            let (mut f, mut h) = (Frontier::default(), BinaryHeap::new());
            for cell in 0..rng.random_range(1..20) {
                let e = Entry {
                    cost: f64::from(rng.random_range(0..30u32)) * 0.5,
                    cell,
                };
                f.push(e);
                h.push(Heaped(e));
            }
            let mut popped = 0;
            while let Some(a) = f.pop() {
                let b = h.pop().expect("the heap has as many").0;
                assert_eq!(a, b);
                popped += 1;
                if popped < 300 {
                    for _ in 0..rng.random_range(0..4) {
                        let step = [1.0, std::f64::consts::SQRT_2][rng.random_range(0..2)];
                        let e = Entry {
                            cost: a.cost + step,
                            cell: rng.random_range(0..40),
                        };
                        f.push(e);
                        h.push(Heaped(e));
                    }
                }
            }
            assert!(h.pop().is_none());
            total += popped;
        }
        assert!(total > 2000, "{total} entries popped");
    }

    #[test]
    fn a_seed_below_the_bucket_being_taken_is_still_taken_in_order() {
        let mut f = Frontier::default();
        f.push(Entry { cost: 0.2, cell: 0 });
        f.push(Entry { cost: 0.8, cell: 1 });
        assert_eq!(f.pop().map(|e| e.cell), Some(0));
        f.push(Entry { cost: 0.5, cell: 2 });
        let order: Vec<usize> = std::iter::from_fn(|| f.pop()).map(|e| e.cell).collect();
        assert_eq!(order, [2, 1]);
    }
}
