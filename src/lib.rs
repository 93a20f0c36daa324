//! amrlab: Q-learning path-planning experiments for mobile robots (Low, Ong & Low), from a
//! terminal. This crate is what a user sees: the console ([`tui`]) and the figures
//! ([`plot`]), over the engine crate `amrlab_engine`, which knows no screen. The command
//! line itself is the binary (`src/main.rs`, `src/cli/`).

pub mod plot;
pub mod tui;
