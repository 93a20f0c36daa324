//! amrlab: Q-learning path-planning experiments for mobile robots (Low, Ong & Low), from a
//! terminal. See README.md for the tour and DESIGN notes.

pub mod experiment;
pub mod grid;
pub mod plan;
pub mod robot;
pub mod tui;

/// The portable seeded generator every run uses: identical streams on every machine.
pub type Rng = rand_chacha::ChaCha8Rng;
