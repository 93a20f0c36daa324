//! HSV conversion, the marker histograms and the Bhattacharyya distance of seed Eq. 7.
//!
//! CHOICE (the seed says only "HSV histogram"): a pixel falls into one of [`BINS`] bins.
//! A chromatic pixel (S >= [`S_MIN`] and V >= [`V_MIN`]) goes to a joint hue x saturation
//! bin, [`H_BINS`] hues of 22.5 degrees times [`S_BINS`] saturation bands over
//! [S_MIN, 1]. Any other pixel has no meaningful hue (floor, shadow, a blown-out LED
//! core), so it goes to one of [`V_BINS`] value bands instead. Why not plain H and S: the
//! grey floor around a marker would land in random hue bins with its sensor noise, and
//! white (a seed marker colour) would be indistinguishable from grey.

use super::Image;

pub const H_BINS: usize = 16;
pub const S_BINS: usize = 3;
pub const V_BINS: usize = 4;
/// Total bins N of Eq. 7.
pub const BINS: usize = H_BINS * S_BINS + V_BINS;
/// Saturation below which a pixel counts as achromatic.
pub const S_MIN: f32 = 0.25;
/// Value below which a pixel counts as achromatic (too dark for its hue to be trusted).
pub const V_MIN: f32 = 0.15;

/// (hue in degrees [0, 360), saturation [0, 1], value [0, 1]) of an RGB8 pixel.
pub fn rgb_to_hsv(rgb: [u8; 3]) -> (f32, f32, f32) {
    let [r, g, b] = rgb.map(|c| c as f32 / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let s = if max > 0.0 { d / max } else { 0.0 };
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h.rem_euclid(360.0), s, max)
}

/// The histogram bin of a pixel (the CHOICE above).
#[inline]
pub fn bin_of(rgb: [u8; 3]) -> u8 {
    let (h, s, v) = rgb_to_hsv(rgb);
    if s < S_MIN || v < V_MIN {
        let vb = ((v * V_BINS as f32) as usize).min(V_BINS - 1);
        return (H_BINS * S_BINS + vb) as u8;
    }
    let hb = ((h / 360.0 * H_BINS as f32) as usize).min(H_BINS - 1);
    let sb = (((s - S_MIN) / (1.0 - S_MIN) * S_BINS as f32) as usize).min(S_BINS - 1);
    (hb * S_BINS + sb) as u8
}

/// Pixel counts per bin.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    pub counts: [u32; BINS],
}

impl Histogram {
    pub fn new() -> Histogram {
        Histogram { counts: [0; BINS] }
    }

    /// The histogram of the `w` x `h` crop centred on (cx, cy) (left/top of centre when
    /// even, as a 10-pixel crop has no middle pixel); pixels off the image are skipped.
    pub fn of_crop(image: &Image, cx: i32, cy: i32, w: u32, h: u32) -> Histogram {
        let mut hist = Histogram::new();
        let (x0, y0) = (cx - w as i32 / 2, cy - h as i32 / 2);
        for y in y0.max(0)..(y0 + h as i32).min(image.height() as i32) {
            for x in x0.max(0)..(x0 + w as i32).min(image.width() as i32) {
                hist.counts[bin_of(image.pixel(x as u32, y as u32)) as usize] += 1;
            }
        }
        hist
    }

    pub fn total(&self) -> u32 {
        self.counts.iter().sum()
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram::new()
    }
}

/// Seed Eq. 7 as written: sqrt(1 - sum_n sqrt(H_i(n) H_t(n)) / sqrt(mean(H_i) mean(H_t)
/// N^2)), N the number of bins. 0 for identical shapes, 1 for disjoint ones; an empty
/// histogram is at distance 1 from everything. Rounding can push 1 - x below zero for
/// equal histograms, so it is clamped.
pub fn bhattacharyya(hi: &[f64], ht: &[f64]) -> f64 {
    assert_eq!(hi.len(), ht.len(), "histograms of different bin counts");
    let n = hi.len() as f64;
    let mean_i = hi.iter().sum::<f64>() / n;
    let mean_t = ht.iter().sum::<f64>() / n;
    if mean_i <= 0.0 || mean_t <= 0.0 {
        return 1.0;
    }
    let s: f64 = hi.iter().zip(ht).map(|(a, b)| (a * b).sqrt()).sum();
    (1.0 - s / (mean_i * mean_t * n * n).sqrt()).max(0.0).sqrt()
}

/// A target histogram prepared for many comparisons: Eq. 7 with the target's square
/// roots and sum taken once (sqrt(mean_i mean_t N^2) = sqrt(sum_i sum_t)).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    sqrt_counts: [f64; BINS],
    total: f64,
}

impl Target {
    pub fn new(h: &Histogram) -> Target {
        Target {
            sqrt_counts: h.counts.map(|c| (c as f64).sqrt()),
            total: h.total() as f64,
        }
    }

    /// Eq. 7 between `h` and this target.
    pub fn distance(&self, h: &Histogram) -> f64 {
        let total = h.total() as f64;
        if total <= 0.0 || self.total <= 0.0 {
            return 1.0;
        }
        let s: f64 = h
            .counts
            .iter()
            .zip(&self.sqrt_counts)
            .filter(|(c, _)| **c > 0)
            .map(|(&c, t)| (c as f64).sqrt() * t)
            .sum();
        (1.0 - s / (total * self.total).sqrt()).max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_of_primaries_and_greys() {
        let close = |a: (f32, f32, f32), b: (f32, f32, f32)| {
            (a.0 - b.0).abs() < 1e-3 && (a.1 - b.1).abs() < 1e-3 && (a.2 - b.2).abs() < 1e-3
        };
        assert!(close(rgb_to_hsv([255, 0, 0]), (0.0, 1.0, 1.0)));
        assert!(close(rgb_to_hsv([0, 255, 0]), (120.0, 1.0, 1.0)));
        assert!(close(rgb_to_hsv([0, 0, 255]), (240.0, 1.0, 1.0)));
        assert!(close(rgb_to_hsv([255, 255, 0]), (60.0, 1.0, 1.0)));
        assert!(close(rgb_to_hsv([255, 0, 255]), (300.0, 1.0, 1.0)));
        assert!(close(
            rgb_to_hsv([128, 128, 128]),
            (0.0, 0.0, 128.0 / 255.0)
        ));
        assert!(close(rgb_to_hsv([0, 0, 0]), (0.0, 0.0, 0.0)));
        // Just below red on the wheel: hue near 360, wrapped into [0, 360).
        let (h, _, _) = rgb_to_hsv([255, 0, 10]);
        assert!(h > 357.0 && h < 360.0, "{h}");
    }

    #[test]
    fn bins_split_hues_and_keep_greys_apart() {
        let red = bin_of([250, 10, 10]) as usize;
        let green = bin_of([10, 250, 10]) as usize;
        assert!(red < H_BINS * S_BINS && green < H_BINS * S_BINS);
        assert_ne!(red, green);
        let grey = bin_of([120, 118, 122]) as usize;
        let white = bin_of([250, 250, 250]) as usize;
        assert!(grey >= H_BINS * S_BINS && white >= H_BINS * S_BINS);
        assert_ne!(grey, white);
        assert_eq!(
            bin_of([20, 0, 0]) as usize,
            H_BINS * S_BINS,
            "too dark for a hue"
        );
    }

    #[test]
    fn eq7_known_values() {
        let a = [1.0, 2.0, 3.0, 0.0];
        assert!(bhattacharyya(&a, &a) < 1e-7);
        // Scale does not matter: Eq. 7 normalises by the means.
        let b = a.map(|v| v * 10.0);
        assert!(bhattacharyya(&a, &b) < 1e-7);
        assert!((bhattacharyya(&[1.0, 0.0], &[0.0, 1.0]) - 1.0).abs() < 1e-12);
        // Two bins, [1,1] vs [1,0]: BC = 1/sqrt(2), d = sqrt(1 - 0.7071) = 0.5412.
        let d = bhattacharyya(&[1.0, 1.0], &[1.0, 0.0]);
        assert!((d - (1.0 - 0.5f64.sqrt()).sqrt()).abs() < 1e-12, "{d}");
        assert_eq!(bhattacharyya(&[0.0, 0.0], &[1.0, 0.0]), 1.0);
    }

    #[test]
    fn prepared_target_equals_eq7() {
        let mut h1 = Histogram::new();
        let mut h2 = Histogram::new();
        for i in 0..BINS {
            h1.counts[i] = (i * 7 % 5) as u32;
            h2.counts[i] = (i * 3 % 4) as u32;
        }
        let f = |h: &Histogram| h.counts.map(|c| c as f64);
        let want = bhattacharyya(&f(&h1), &f(&h2));
        assert!((Target::new(&h2).distance(&h1) - want).abs() < 1e-12);
        assert!(Target::new(&h1).distance(&h1) < 1e-7);
    }

    #[test]
    fn crop_histogram_counts_its_pixels() {
        let mut im = Image::new(20, 20);
        for y in 8..12 {
            for x in 8..12 {
                im.put(x, y, [255, 0, 0]);
            }
        }
        let h = Histogram::of_crop(&im, 10, 10, 10, 10);
        assert_eq!(h.total(), 100);
        assert_eq!(h.counts[bin_of([255, 0, 0]) as usize], 16);
        assert_eq!(h.counts[bin_of([0, 0, 0]) as usize], 84);
        // At the corner only the part on the image counts.
        assert_eq!(Histogram::of_crop(&im, 0, 0, 10, 10).total(), 25);
    }
}
