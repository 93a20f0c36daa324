//! The seed's marker tracker (sec. 4.3, Fig. 5, Table 2): each marker is pinpointed once;
//! the HSV histogram of the 10 x 10 crop around it is its target. In every frame an FPA
//! (20 flowers, 15 iterations, p = 0.6, 2 variables: x and y) searches a window of
//! 0.05 x image width by 0.05 x image height around the last position for the crop whose
//! histogram has the smallest Bhattacharyya distance (Eq. 7) to the target.
//!
//! CHOICE: the window is centred on the last position (half its size each side) and cut
//! to the image; a candidate (x, y) is rounded to the nearest pixel, so the crop centred
//! there covers [x - 5, x + 5) (see [`Histogram::of_crop`]); the last position is one of
//! the initial flowers ("seeded from the last pose"), the other 19 uniform in the window;
//! the target is never updated. Each distinct pixel is evaluated once a frame (a cache),
//! which changes no result, only the time.

use super::Image;
use super::hsv::{BINS, Histogram, Target, bin_of};
use crate::Rng;
use crate::optim::{Fpa, FpaParams};
use rand::SeedableRng;

/// The tracking parameters of Table 2.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackParams {
    /// Search window width as a fraction of the image width. Default 0.05 (Table 2).
    pub window_frac_x: f64,
    /// Search window height as a fraction of the image height. Default 0.05 (Table 2).
    pub window_frac_y: f64,
    /// Crop side in pixels. Default 10 (Table 2).
    pub crop_px: u32,
    /// The FPA; the defaults are Table 2's (20 flowers, 15 iterations, p 0.6).
    pub fpa: FpaParams,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            window_frac_x: 0.05,
            window_frac_y: 0.05,
            crop_px: 10,
            fpa: FpaParams::default(),
        }
    }
}

/// Where a search put a marker, and how far its crop is from the target (Eq. 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    pub x: f64,
    pub y: f64,
    pub distance: f64,
}

/// The target histogram of the crop around (x, y), rounded to the nearest pixel.
pub(crate) fn target_at(image: &Image, x: f64, y: f64, crop_px: u32) -> Target {
    let h = Histogram::of_crop(image, x.round() as i32, y.round() as i32, crop_px, crop_px);
    Target::new(&h)
}

/// Buffers one search reuses for the next: the bins of the window's pixels and the
/// distance of each candidate pixel already evaluated.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    bins: Vec<u8>,
    cache: Vec<f64>,
}

const OFF_IMAGE: u8 = u8::MAX;

/// One FPA search for one marker (Table 2) around `last`.
pub(crate) fn search(
    image: &Image,
    target: &Target,
    last: (f64, f64),
    params: &TrackParams,
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> Fix {
    let (w, h) = (image.width() as f64, image.height() as f64);
    let (hw, hh) = (
        params.window_frac_x * w / 2.0,
        params.window_frac_y * h / 2.0,
    );
    let lx = last.0.clamp(0.0, w - 1.0);
    let ly = last.1.clamp(0.0, h - 1.0);
    let bounds = [
        ((lx - hw).max(0.0), (lx + hw).min(w - 1.0)),
        ((ly - hh).max(0.0), (ly + hh).min(h - 1.0)),
    ];
    // Integer crop centres the rounded candidates can take.
    let (ix0, ix1) = (bounds[0].0.round() as i32, bounds[0].1.round() as i32);
    let (iy0, iy1) = (bounds[1].0.round() as i32, bounds[1].1.round() as i32);
    let c = params.crop_px.max(1) as i32;
    let (rx0, ry0) = (ix0 - c / 2, iy0 - c / 2);
    let (rw, rh) = ((ix1 - ix0 + c) as usize, (iy1 - iy0 + c) as usize);
    scratch.bins.clear();
    scratch.bins.reserve(rw * rh);
    for y in ry0..ry0 + rh as i32 {
        for x in rx0..rx0 + rw as i32 {
            let inside = x >= 0 && y >= 0 && x < w as i32 && y < h as i32;
            scratch.bins.push(if inside {
                bin_of(image.pixel(x as u32, y as u32))
            } else {
                OFF_IMAGE
            });
        }
    }
    let (cw, ch) = ((ix1 - ix0 + 1) as usize, (iy1 - iy0 + 1) as usize);
    scratch.cache.clear();
    scratch.cache.resize(cw * ch, f64::NAN);
    let bins = &scratch.bins;
    let cache = &mut scratch.cache;
    let mut eval = |ix: i32, iy: i32| -> f64 {
        let k = (iy - iy0) as usize * cw + (ix - ix0) as usize;
        if cache[k].is_nan() {
            let mut hist = Histogram { counts: [0; BINS] };
            let (ox, oy) = ((ix - ix0) as usize, (iy - iy0) as usize);
            for row in bins[oy * rw..].chunks(rw).take(c as usize) {
                for &b in &row[ox..ox + c as usize] {
                    if b != OFF_IMAGE {
                        hist.counts[b as usize] += 1;
                    }
                }
            }
            cache[k] = target.distance(&hist);
        }
        cache[k]
    };
    let snap = |v: f64, lo: i32, hi: i32| (v.round() as i32).clamp(lo, hi);
    let fpa = Fpa::new(params.fpa.clone());
    let start = [lx, ly];
    let (best, d) = fpa.minimize_from(
        &bounds,
        &[&start],
        |p| eval(snap(p[0], ix0, ix1), snap(p[1], iy0, iy1)),
        rng,
    );
    Fix {
        x: snap(best[0], ix0, ix1) as f64,
        y: snap(best[1], iy0, iy1) as f64,
        distance: d,
    }
}

/// The seed's tracker on its own: markers pinpointed by hand, then FPA every frame.
pub struct SeedTracker {
    params: TrackParams,
    rng: Rng,
    markers: Vec<(Target, Fix)>,
    scratch: Scratch,
}

impl SeedTracker {
    /// A tracker whose searches draw from a generator seeded with `seed`.
    pub fn new(params: TrackParams, seed: u64) -> SeedTracker {
        SeedTracker {
            params,
            rng: Rng::seed_from_u64(seed),
            markers: Vec::new(),
            scratch: Scratch::default(),
        }
    }

    /// Pinpoint a marker at `at` in `image` (the seed's manual initialisation); returns
    /// its index.
    pub fn pinpoint(&mut self, image: &Image, at: (f64, f64)) -> usize {
        let t = target_at(image, at.0, at.1, self.params.crop_px);
        let fix = Fix {
            x: at.0,
            y: at.1,
            distance: 0.0,
        };
        self.markers.push((t, fix));
        self.markers.len() - 1
    }

    /// Search every marker in the next frame; the fixes come in pinpointing order.
    pub fn step(&mut self, image: &Image) -> Vec<Fix> {
        let mut out = Vec::with_capacity(self.markers.len());
        for (target, last) in &mut self.markers {
            let fix = search(
                image,
                target,
                (last.x, last.y),
                &self.params,
                &mut self.rng,
                &mut self.scratch,
            );
            *last = fix;
            out.push(fix);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grey frame with a red 6x6 square whose top-left pixel is at (x, y).
    fn frame(x: u32, y: u32) -> Image {
        Image::from_fn(400, 300, |xx, yy| {
            let inside = (x..x + 6).contains(&xx) && (y..y + 6).contains(&yy);
            if inside { [230, 30, 30] } else { [100; 3] }
        })
    }

    #[test]
    fn follows_a_moving_square() {
        let mut t = SeedTracker::new(TrackParams::default(), 1);
        // Square centre at (103, 103): pixels 100..106.
        t.pinpoint(&frame(100, 100), (103.0, 103.0));
        for k in 1..=20u32 {
            let (x, y) = (100 + 3 * k, 100 + 2 * k);
            let f = t.step(&frame(x, y))[0];
            let (tx, ty) = (x as f64 + 3.0, y as f64 + 3.0);
            assert!(
                (f.x - tx).abs() <= 2.0 && (f.y - ty).abs() <= 2.0,
                "frame {k}: at ({}, {}), truth ({tx}, {ty}), d {}",
                f.x,
                f.y,
                f.distance
            );
            assert!(f.distance < 0.3, "frame {k}: d {}", f.distance);
        }
    }

    #[test]
    fn window_is_table2_sized() {
        // A square 30 px away is outside the 0.05 x 400 = 20 px wide window: not found.
        let mut t = SeedTracker::new(TrackParams::default(), 2);
        t.pinpoint(&frame(100, 100), (103.0, 103.0));
        let f = t.step(&frame(130, 100))[0];
        assert!((f.x - 103.0).abs() <= 10.0, "x {}", f.x);
        assert!(f.distance > 0.4, "only floor in reach, d {}", f.distance);
    }

    #[test]
    fn same_seed_same_fixes() {
        let run = |seed| {
            let mut t = SeedTracker::new(TrackParams::default(), seed);
            t.pinpoint(&frame(100, 100), (103.0, 103.0));
            (1..8u32)
                .map(|k| t.step(&frame(100 + 4 * k, 100))[0])
                .collect::<Vec<_>>()
        };
        assert_eq!(run(5), run(5));
    }

    #[test]
    fn near_the_edge_the_window_is_cut_not_a_panic() {
        let mut t = SeedTracker::new(TrackParams::default(), 3);
        t.pinpoint(&frame(0, 0), (3.0, 3.0));
        let f = t.step(&frame(0, 0))[0];
        assert!(
            f.x >= 0.0 && f.y >= 0.0 && f.x <= 8.0 && f.y <= 8.0,
            "{f:?}"
        );
    }
}
