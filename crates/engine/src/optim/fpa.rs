//! Flower pollination algorithm (Yang 2012), seed sec. 4.3 and Table 2 (tracker: 20
//! flowers, 15 iterations, switch probability 0.6). CHOICE: global pollination when
//! rand < p, as a Levy flight toward the best flower with Mantegna's algorithm
//! (beta 1.5); local pollination x + eps (x_j - x_k) with eps ~ U(0, 1); a flower moves
//! only when the new point is better (greedy selection).
//!
//! ```
//! use amrlab_engine::optim::{Fpa, FpaParams};
//! use rand::SeedableRng;
//! let fpa = Fpa::new(FpaParams { iterations: 200, ..FpaParams::default() });
//! let (_, f) = fpa.minimize(&[(-5.0, 5.0); 2], |x| x[0] * x[0] + x[1] * x[1], &mut amrlab_engine::Rng::seed_from_u64(1));
//! assert!(f < 1e-6);
//! ```

use super::{clamp_into, random_point};
use crate::Rng;
use rand::RngExt;
use std::f64::consts::PI;

/// FPA parameters; the defaults are the seed's Table 2 and docs/algorithms.md (FPA).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct FpaParams {
    /// Population (flowers). Default 20 (Table 2).
    pub flowers: u32,
    /// Iterations after the initial population. Default 15 (Table 2).
    pub iterations: u32,
    /// Switch probability p: global pollination when rand < p. Default 0.6 (Table 2).
    pub switch_probability: f64,
    /// Levy exponent beta of Mantegna's algorithm. Default 1.5.
    pub beta: f64,
    /// Scale of a Levy step relative to the distance to the best flower. Default 0.1
    /// (Yang's reference code uses 0.01; with only 15 iterations that barely moves).
    pub levy_scale: f64,
}

impl Default for FpaParams {
    fn default() -> Self {
        FpaParams {
            flowers: 20,
            iterations: 15,
            switch_probability: 0.6,
            beta: 1.5,
            levy_scale: 0.1,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Fpa {
    pub params: FpaParams,
}

/// Gamma function by the Lanczos approximation (g = 7, 9 terms); Mantegna's sigma needs it
/// at non-integer points and std has no gamma.
fn gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return PI / ((PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// A standard normal sample (Box-Muller); rand 0.10 without rand_distr has none.
fn normal(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1], so ln is finite
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// Mantegna's sigma_u for exponent beta.
fn mantegna_sigma(beta: f64) -> f64 {
    let num = gamma(1.0 + beta) * (PI * beta / 2.0).sin();
    let den = gamma((1.0 + beta) / 2.0) * beta * 2f64.powf((beta - 1.0) / 2.0);
    (num / den).powf(1.0 / beta)
}

impl Fpa {
    pub fn new(params: FpaParams) -> Self {
        Fpa { params }
    }

    /// One Levy-distributed step length (Mantegna 1994): u / |v|^(1/beta).
    pub fn levy(beta: f64, sigma: f64, rng: &mut Rng) -> f64 {
        let u = normal(rng) * sigma;
        let v = normal(rng);
        u / v.abs().max(1e-300).powf(1.0 / beta)
    }

    /// Minimise `f` over the box `bounds`. Returns the best point and its value; evaluates
    /// `f` exactly flowers * (iterations + 1) times.
    pub fn minimize(
        &self,
        bounds: &[(f64, f64)],
        f: impl FnMut(&[f64]) -> f64,
        rng: &mut Rng,
    ) -> (Vec<f64>, f64) {
        self.minimize_from(bounds, &[], f, rng)
    }

    /// [`Fpa::minimize`] with the first flowers placed at `initial` (clamped into the box;
    /// at most `flowers` of them are used) and the rest drawn at random, as the camera
    /// tracker starts from the marker's last position (seed sec. 4.3). With no initial
    /// points it is `minimize`, draw for draw.
    pub fn minimize_from(
        &self,
        bounds: &[(f64, f64)],
        initial: &[&[f64]],
        mut f: impl FnMut(&[f64]) -> f64,
        rng: &mut Rng,
    ) -> (Vec<f64>, f64) {
        let p = &self.params;
        let n = p.flowers.max(1) as usize;
        let sigma = mantegna_sigma(p.beta);
        let mut x: Vec<Vec<f64>> = (0..n)
            .map(|i| match initial.get(i) {
                Some(x0) => {
                    let mut v = x0.to_vec();
                    clamp_into(&mut v, bounds);
                    v
                }
                None => random_point(bounds, rng),
            })
            .collect();
        let mut fx: Vec<f64> = x.iter().map(|xi| f(xi)).collect();
        let g = (0..n).fold(0, |b, i| if fx[i] < fx[b] { i } else { b });
        let (mut gx, mut gf) = (x[g].clone(), fx[g]);
        let mut cand = vec![0.0; bounds.len()];
        for _ in 0..p.iterations {
            for i in 0..n {
                if rng.random::<f64>() < p.switch_probability {
                    for d in 0..bounds.len() {
                        let l = Self::levy(p.beta, sigma, rng);
                        cand[d] = x[i][d] + p.levy_scale * l * (gx[d] - x[i][d]);
                    }
                } else {
                    let j = rng.random_range(0..n);
                    let k = rng.random_range(0..n);
                    let eps = rng.random::<f64>();
                    for d in 0..bounds.len() {
                        cand[d] = x[i][d] + eps * (x[j][d] - x[k][d]);
                    }
                }
                clamp_into(&mut cand, bounds);
                let fc = f(&cand);
                if fc < fx[i] {
                    fx[i] = fc;
                    x[i].clone_from(&cand);
                    if fc < gf {
                        gf = fc;
                        gx.clone_from(&cand);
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
    fn gamma_and_sigma_match_known_values() {
        assert!((gamma(5.0) - 24.0).abs() < 1e-9);
        assert!((gamma(0.5) - PI.sqrt()).abs() < 1e-12);
        // sigma_u for beta 1.5 is 0.6966 (Mantegna's table, as in Yang's code).
        assert!((mantegna_sigma(1.5) - 0.696_575).abs() < 1e-5);
    }

    #[test]
    fn levy_steps_are_heavy_tailed() {
        let mut rng = Rng::seed_from_u64(3);
        let sigma = mantegna_sigma(1.5);
        let steps: Vec<f64> = (0..20_000)
            .map(|_| Fpa::levy(1.5, sigma, &mut rng))
            .collect();
        let big = steps.iter().filter(|s| s.abs() > 10.0).count();
        // P(|L| > 10) ~ 10^-1.5 ~ 0.03 for a 1.5-stable law; a Gaussian would give ~0.
        assert!(big > 100 && big < 1500, "{big} steps beyond 10");
        let median = {
            let mut a: Vec<f64> = steps.iter().map(|s| s.abs()).collect();
            a.sort_by(f64::total_cmp);
            a[a.len() / 2]
        };
        assert!(median > 0.3 && median < 1.5, "median {median}");
    }

    #[test]
    fn sphere_reaches_the_origin() {
        let fpa = Fpa::new(FpaParams {
            iterations: 300,
            ..FpaParams::default()
        });
        for seed in 0..5 {
            let (x, fx) = fpa.minimize(&[(-5.12, 5.12); 3], sphere, &mut Rng::seed_from_u64(seed));
            assert!(fx < 1e-6, "seed {seed}: f = {fx}");
            assert!(x.iter().all(|v| v.abs() < 1e-3));
        }
    }

    #[test]
    fn rastrigin_2d_finds_the_global_minimum() {
        let fpa = Fpa::new(FpaParams {
            flowers: 30,
            iterations: 300,
            ..FpaParams::default()
        });
        let mut hits = 0;
        for seed in 0..10 {
            let (_, fx) = fpa.minimize(
                &[(-5.12, 5.12); 2],
                rastrigin,
                &mut Rng::seed_from_u64(seed),
            );
            assert!(fx < 2.5, "seed {seed}: f = {fx}");
            if fx < 1e-4 {
                hits += 1;
            }
        }
        assert!(hits >= 8, "global minimum in {hits} of 10 seeds");
    }

    #[test]
    fn an_initial_flower_at_the_optimum_is_kept() {
        let fpa = Fpa::new(FpaParams::default());
        let (x, fx) = fpa.minimize_from(
            &[(-5.0, 5.0); 2],
            &[&[0.0, 0.0]],
            sphere,
            &mut Rng::seed_from_u64(9),
        );
        assert_eq!((x, fx), (vec![0.0, 0.0], 0.0));
        // Out-of-box initial points are pulled in, not evaluated outside.
        let (_, fx) = fpa.minimize_from(
            &[(1.0, 2.0); 2],
            &[&[-9.0, 9.0]],
            |v| {
                assert!(v.iter().all(|c| (1.0..=2.0).contains(c)));
                sphere(v)
            },
            &mut Rng::seed_from_u64(9),
        );
        assert!(fx >= 2.0);
        let a = fpa.minimize(&[(-1.0, 1.0); 2], sphere, &mut Rng::seed_from_u64(4));
        let b = fpa.minimize_from(&[(-1.0, 1.0); 2], &[], sphere, &mut Rng::seed_from_u64(4));
        assert_eq!(a, b);
    }

    #[test]
    fn deterministic_with_the_seed() {
        let fpa = Fpa::new(FpaParams::default());
        let a = fpa.minimize(&[(-1.0, 1.0); 2], sphere, &mut Rng::seed_from_u64(4));
        let b = fpa.minimize(&[(-1.0, 1.0); 2], sphere, &mut Rng::seed_from_u64(4));
        assert_eq!(a, b);
    }
}
