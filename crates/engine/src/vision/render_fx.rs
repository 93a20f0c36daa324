//! The renderer's noise sources: a seeded value-noise floor texture, the uneven light
//! field and Gaussian sensor noise. Pure functions of their inputs and the seed.

use crate::Rng;
use rand::RngExt;

/// A 64-bit mix (SplitMix64's finaliser): the texture's hash of a lattice point.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn lattice(seed: u64, ix: i64, iy: i64) -> f64 {
    let h = mix(seed ^ mix(ix as u64 ^ mix(iy as u64)));
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1] with features of `scale` (same units as x, y).
pub(crate) fn value_noise(seed: u64, x: f64, y: f64, scale: f64) -> f64 {
    let (u, v) = (x / scale, y / scale);
    let (ix, iy) = (u.floor(), v.floor());
    let (fx, fy) = (u - ix, v - iy);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let (ix, iy) = (ix as i64, iy as i64);
    let a = lattice(seed, ix, iy);
    let b = lattice(seed, ix + 1, iy);
    let c = lattice(seed, ix, iy + 1);
    let d = lattice(seed, ix + 1, iy + 1);
    (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy
}

/// Floor texture factor around 1: two octaves of value noise of relative amplitude `amp`.
pub(crate) fn texture(seed: u64, x_m: f64, y_m: f64, amp: f64) -> f64 {
    let n =
        0.65 * value_noise(seed, x_m, y_m, 0.02) + 0.35 * value_noise(seed ^ 1, x_m, y_m, 0.006);
    1.0 + amp * (2.0 * n - 1.0)
}

/// A smooth light field over the image: a bright spot at (cx, cy) (fractions of the
/// image) falling off by `falloff` at the far corners, plus a gentle gradient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Light {
    cx: f64,
    cy: f64,
    falloff: f64,
    gx: f64,
    gy: f64,
}

impl Light {
    pub(crate) fn new(falloff: f64, rng: &mut Rng) -> Light {
        Light {
            cx: 0.3 + 0.4 * rng.random::<f64>(),
            cy: 0.3 + 0.4 * rng.random::<f64>(),
            falloff,
            gx: falloff * 0.3 * (rng.random::<f64>() - 0.5),
            gy: falloff * 0.3 * (rng.random::<f64>() - 0.5),
        }
    }

    /// The light factor at (u, v), fractions of the image width and height.
    pub(crate) fn at(&self, u: f64, v: f64) -> f64 {
        let r2 = ((u - self.cx).powi(2) + (v - self.cy).powi(2)) / 0.5;
        (1.0 - self.falloff * r2.min(1.5) + self.gx * (u - 0.5) + self.gy * (v - 0.5)).max(0.05)
    }
}

/// Four sensor-noise samples of mean 0 and variance 1 from one draw: each the sum of four
/// 4-bit uniforms, centred and scaled (Irwin-Hall, close to Gaussian within +-3.3 sigma).
/// Why not Box-Muller: a 640 x 480 frame needs 921,600 samples, and the logarithm and
/// cosine per sample made the noise cost more than the rest of the frame.
pub(crate) fn noise4(rng: &mut Rng) -> [f32; 4] {
    let bits: u64 = rng.random();
    // A 4-bit uniform on {0..15} + 0.5 has mean 8 and variance (16^2 - 1) / 12 = 21.25.
    let scale = 1.0 / (4.0f32 * 21.25).sqrt();
    std::array::from_fn(|k| {
        let b = bits >> (16 * k);
        let s: u32 = (0..4).map(|j| ((b >> (4 * j)) & 15) as u32).sum();
        (s as f32 + 2.0 - 32.0) * scale
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn value_noise_is_bounded_continuous_and_seeded() {
        let mut prev = value_noise(7, 0.0, 0.3, 0.02);
        for i in 1..2000 {
            let x = i as f64 * 1e-4;
            let n = value_noise(7, x, 0.3, 0.02);
            assert!((0.0..=1.0).contains(&n));
            assert!((n - prev).abs() < 0.05, "jump at {x}");
            prev = n;
        }
        assert_ne!(
            value_noise(7, 0.011, 0.3, 0.02),
            value_noise(8, 0.011, 0.3, 0.02)
        );
        assert_eq!(
            value_noise(7, 0.011, 0.3, 0.02),
            value_noise(7, 0.011, 0.3, 0.02)
        );
    }

    #[test]
    fn noise_has_unit_variance_and_zero_mean() {
        let mut rng = Rng::seed_from_u64(4);
        let xs: Vec<f32> = (0..20_000).flat_map(|_| noise4(&mut rng)).collect();
        let n = xs.len() as f32;
        let mean = xs.iter().sum::<f32>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / n;
        assert!(
            mean.abs() < 0.02 && (var - 1.0).abs() < 0.03,
            "{mean} {var}"
        );
    }

    #[test]
    fn light_is_brightest_near_its_centre() {
        let l = Light::new(0.4, &mut Rng::seed_from_u64(2));
        let centre = l.at(l.cx, l.cy);
        assert!(centre > l.at(0.0, 0.0) && centre > l.at(1.0, 1.0));
        assert!(l.at(0.0, 1.0) > 0.0);
    }
}
