//! amrlab: Q-learning path-planning experiments for mobile robots (Low, Ong & Low), from a
//! terminal. See README.md for the tour and DESIGN notes.

pub mod control;
pub mod experiment;
pub mod grid;
pub mod link;
pub mod optim;
pub mod plan;
pub mod robot;
pub mod tui;

/// The portable seeded generator every run uses: identical streams on every machine.
pub type Rng = rand_chacha::ChaCha8Rng;
