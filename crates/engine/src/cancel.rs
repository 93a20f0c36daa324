//! The cancel flag of the run this thread works for, as the long loops deep inside the
//! planners see it: a QL or DMMTQL episode, the swarm of a DOQL decision, a search over a
//! big map. Threading the flag through every planner's and optimizer's signature would put
//! a run's concern into the library's algorithms; instead `experiment::job` sets it for
//! the job it runs on this thread ([`scope`]), and the loops poll [`requested`] every
//! [`EVERY`] passes or so. Outside a job nothing is ever cancelled. A loop that stops early
//! returns what it has: the job sees the flag and discards the run.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Passes of an inner loop between two polls (a power of two: `i % EVERY` is a mask). A
/// pass is at most a microsecond or so, so a poll comes every few milliseconds at most.
pub(crate) const EVERY: u64 = 4096;

thread_local! {
    static FLAG: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
}

/// The flag of the job this thread runs, until dropped (then the one before it, if any).
pub(crate) struct Scope {
    before: Option<Arc<AtomicBool>>,
}

/// Make `flag` this thread's cancel flag while the returned scope lives.
pub(crate) fn scope(flag: Arc<AtomicBool>) -> Scope {
    Scope {
        before: FLAG.with(|f| f.replace(Some(flag))),
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        let before = self.before.take();
        FLAG.with(|f| *f.borrow_mut() = before);
    }
}

/// Whether this thread's run was cancelled.
pub(crate) fn requested() -> bool {
    FLAG.with(|f| {
        f.borrow()
            .as_ref()
            .is_some_and(|a| a.load(Ordering::Relaxed))
    })
}

/// [`requested`] on every [`EVERY`]-th pass `i` of a loop (cheap on the others).
pub(crate) fn polled(i: u64) -> bool {
    i.is_multiple_of(EVERY) && requested()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scope_sets_the_flag_of_its_thread_only_while_it_lives() {
        let flag = Arc::new(AtomicBool::new(true));
        assert!(!requested());
        {
            let _s = scope(Arc::clone(&flag));
            assert!(requested() && polled(0) && !polled(1));
            let other = std::thread::spawn(requested).join().unwrap();
            assert!(!other, "another thread has no scope");
        }
        assert!(!requested());
    }
}
