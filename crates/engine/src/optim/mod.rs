//! Small seeded minimisers over a box of f64 variables, shared by DOQL's optimization mode,
//! FPA-initialised QL and the camera tracker (seed sec. 3.4, 4.3; ../docs/algorithms.md).
//!
//! Both take the bounds `[(lo, hi); n]`, an objective to minimise and the run's RNG, and
//! return the best point with its value. They are deterministic given the RNG.

pub mod fpa;
pub mod pso;

pub use fpa::{Fpa, FpaParams};
pub use pso::{Pso, PsoParams};

use crate::Rng;
use rand::RngExt;

/// A uniformly random point in the box.
pub(crate) fn random_point(bounds: &[(f64, f64)], rng: &mut Rng) -> Vec<f64> {
    bounds
        .iter()
        .map(|&(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
        .collect()
}

/// Pull every coordinate back into the box; an optimiser that leaves it would evaluate
/// the objective where the caller gave no meaning.
pub(crate) fn clamp_into(x: &mut [f64], bounds: &[(f64, f64)]) {
    for (v, &(lo, hi)) in x.iter_mut().zip(bounds) {
        *v = v.clamp(lo, hi);
    }
}

#[cfg(test)]
pub(crate) mod testfns {
    use std::f64::consts::PI;

    pub fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    pub fn rastrigin(x: &[f64]) -> f64 {
        10.0 * x.len() as f64
            + x.iter()
                .map(|v| v * v - 10.0 * (2.0 * PI * v).cos())
                .sum::<f64>()
    }
}
