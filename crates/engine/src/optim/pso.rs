//! Particle swarm optimisation (Kennedy & Eberhart 1995) with the constriction
//! coefficients of Clerc & Kennedy (2002): w = 0.7298, c1 = c2 = 1.49618. DOQL's
//! optimization mode runs it over the heading (docs/algorithms.md, DOQL; CHOICE: 20 particles,
//! 30 iterations).
//!
//! ```
//! use amrlab_engine::optim::{Pso, PsoParams};
//! use rand::SeedableRng;
//! let pso = Pso::new(PsoParams::default());
//! let (x, f) = pso.minimize(&[(-5.0, 5.0)], |x| (x[0] - 1.0).powi(2), &mut amrlab_engine::Rng::seed_from_u64(1));
//! assert!(f < 1e-6 && (x[0] - 1.0).abs() < 1e-3);
//! ```

use super::{clamp_into, random_point};
use crate::Rng;
use rand::RngExt;

/// PSO parameters; the defaults are docs/algorithms.md's (PSO; DOQL's optimization mode).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PsoParams {
    /// Swarm size (particles). Default 20.
    pub particles: u32,
    /// Iterations after the initial swarm. Default 30.
    pub iterations: u32,
    /// Inertia weight w. Default 0.7298.
    pub inertia: f64,
    /// Cognitive coefficient c1 (pull to the particle's own best). Default 1.49618.
    pub c1: f64,
    /// Social coefficient c2 (pull to the swarm's best). Default 1.49618.
    pub c2: f64,
    /// Largest velocity per coordinate as a fraction of the box width. Default 0.5; keeps
    /// early particles from flying to the walls of the box and sticking there.
    pub max_velocity: f64,
}

/// The valid range of each `[planner.pso]` key (see [`crate::ranges`]).
pub(crate) const PSO_RANGES: crate::ranges::RangeTable = crate::ranges::RangeTable {
    keys: &[
        crate::ranges::KeyRange::whole("particles", 1, 10_000, ""),
        crate::ranges::KeyRange::whole("iterations", 0, 100_000, ""),
        crate::ranges::KeyRange::real("inertia", 0.0, 10.0, ""),
        crate::ranges::KeyRange::real("c1", 0.0, 10.0, ""),
        crate::ranges::KeyRange::real("c2", 0.0, 10.0, ""),
        crate::ranges::KeyRange::above("max_velocity", 0.0, 1.0, "fraction of the box"),
    ],
    tables: &[],
};

impl Default for PsoParams {
    fn default() -> Self {
        PsoParams {
            particles: 20,
            iterations: 30,
            inertia: 0.7298,
            c1: 1.49618,
            c2: 1.49618,
            max_velocity: 0.5,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Pso {
    pub params: PsoParams,
}

impl Pso {
    pub fn new(params: PsoParams) -> Self {
        Pso { params }
    }

    /// Minimise `f` over the box `bounds` (lo <= hi per coordinate). Returns the best point
    /// seen and its value; evaluates `f` exactly particles * (iterations + 1) times.
    pub fn minimize(
        &self,
        bounds: &[(f64, f64)],
        mut f: impl FnMut(&[f64]) -> f64,
        rng: &mut Rng,
    ) -> (Vec<f64>, f64) {
        let p = &self.params;
        let n = p.particles.max(1) as usize;
        let dim = bounds.len();
        let vmax: Vec<f64> = bounds
            .iter()
            .map(|&(lo, hi)| (hi - lo) * p.max_velocity)
            .collect();
        let mut x: Vec<Vec<f64>> = (0..n).map(|_| random_point(bounds, rng)).collect();
        let mut v: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                vmax.iter()
                    .map(|&m| m * (2.0 * rng.random::<f64>() - 1.0))
                    .collect()
            })
            .collect();
        let mut best_x = x.clone();
        let mut best_f: Vec<f64> = x.iter().map(|xi| f(xi)).collect();
        let mut g = 0;
        for i in 1..n {
            if best_f[i] < best_f[g] {
                g = i;
            }
        }
        let (mut gx, mut gf) = (best_x[g].clone(), best_f[g]);
        for _ in 0..p.iterations {
            for i in 0..n {
                for d in 0..dim {
                    let r1 = rng.random::<f64>();
                    let r2 = rng.random::<f64>();
                    let vel = p.inertia * v[i][d]
                        + p.c1 * r1 * (best_x[i][d] - x[i][d])
                        + p.c2 * r2 * (gx[d] - x[i][d]);
                    v[i][d] = vel.clamp(-vmax[d], vmax[d]);
                    x[i][d] += v[i][d];
                }
                clamp_into(&mut x[i], bounds);
                let fx = f(&x[i]);
                if fx < best_f[i] {
                    best_f[i] = fx;
                    best_x[i].clone_from(&x[i]);
                    if fx < gf {
                        gf = fx;
                        gx.clone_from(&x[i]);
                    }
                }
            }
        }
        (gx, gf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testfns::{rastrigin, sphere};
    use rand::SeedableRng;

    #[test]
    fn sphere_reaches_the_origin() {
        let pso = Pso::new(PsoParams {
            iterations: 200,
            ..PsoParams::default()
        });
        let bounds = vec![(-5.12, 5.12); 5];
        for seed in 0..5 {
            let (x, fx) = pso.minimize(&bounds, sphere, &mut Rng::seed_from_u64(seed));
            assert!(fx < 1e-6, "seed {seed}: f = {fx}");
            assert!(x.iter().all(|v| v.abs() < 1e-3));
        }
    }

    #[test]
    fn rastrigin_2d_finds_the_global_minimum() {
        let pso = Pso::new(PsoParams {
            particles: 30,
            iterations: 150,
            ..PsoParams::default()
        });
        let bounds = vec![(-5.12, 5.12); 2];
        // Rastrigin has a local minimum near every integer point, each worth about 1 per
        // displaced coordinate; count the seeds that land in the global basin.
        let mut hits = 0;
        for seed in 0..10 {
            let (_, fx) = pso.minimize(&bounds, rastrigin, &mut Rng::seed_from_u64(seed));
            assert!(
                fx < 2.5,
                "seed {seed}: stuck far from any good basin, f = {fx}"
            );
            if fx < 1e-4 {
                hits += 1;
            }
        }
        assert!(hits >= 8, "global minimum in {hits} of 10 seeds");
    }

    #[test]
    fn deterministic_and_counts_evaluations() {
        let pso = Pso::new(PsoParams::default());
        let mut calls = 0;
        let a = pso.minimize(
            &[(-1.0, 1.0), (0.0, 2.0)],
            |x| {
                calls += 1;
                sphere(x)
            },
            &mut Rng::seed_from_u64(9),
        );
        assert_eq!(calls, 20 * 31);
        let b = pso.minimize(
            &[(-1.0, 1.0), (0.0, 2.0)],
            sphere,
            &mut Rng::seed_from_u64(9),
        );
        assert_eq!(a, b);
        assert!(a.0[1] >= 0.0, "stays in the box");
    }
}
