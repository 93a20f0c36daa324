//! The frame size of a raw RGB24 stream, read from the bytes themselves: a camera's rows
//! line up (a pixel is most like the one a row below), and so do its frames (a pixel is
//! most like the same pixel a frame later). A stream read with a wrong size has neither
//! at that size; the sizes where they do line up are the stream's own.
//!
//! CHOICE: the sizes tried are the expected one and the usual camera sizes; the score of
//! a lag is the mean absolute difference of the green bytes that many pixels apart, over
//! at most [`SAMPLES`] evenly spread places; the size is the smallest that lines up (a
//! multiple of it lines up as well), and only where some size lines up clearly better
//! than most ([`MARGIN`]: a blank or noisy picture, where every lag scores the same, is
//! never called wrong).

/// Widths cameras deliver (V4L2 and phone-camera apps), pixels.
const WIDTHS: [u32; 17] = [
    160, 176, 320, 352, 424, 480, 640, 720, 800, 848, 960, 1024, 1280, 1600, 1920, 2560, 3840,
];
/// Heights cameras deliver, pixels.
const HEIGHTS: [u32; 17] = [
    120, 144, 180, 240, 288, 360, 480, 576, 600, 720, 768, 960, 1080, 1200, 1440, 1920, 2160,
];
const SAMPLES: usize = 40_000;
/// The bytes can tell only when the best lag scores below the median one's / 1.5 and at
/// least half a level below it.
const MARGIN: (f64, f64) = (1.5, 0.5);
/// A lag lines up when it scores within 15 % (at least 0.5 levels) of the best.
const ALIGNED: (f64, f64) = (0.15, 0.5);

/// The mean absolute difference of green bytes `lag` pixels apart, or `None` when
/// `bytes` holds too few such pairs to judge (fewer than 1,000).
fn score(bytes: &[u8], lag_px: usize) -> Option<f64> {
    let lag = 3 * lag_px;
    let span = bytes.len().checked_sub(lag + 2)?;
    let pixels = span / 3;
    if pixels < 1_000 {
        return None;
    }
    let step = (pixels / SAMPLES).max(1);
    let (mut sum, mut n) = (0u64, 0u64);
    let mut i = 1;
    while i + lag < bytes.len() {
        sum += bytes[i].abs_diff(bytes[i + lag]) as u64;
        n += 1;
        i += 3 * step;
    }
    Some(sum as f64 / n as f64)
}

/// Of `candidates` and `expected`, the smallest whose lag lines the bytes up (scores
/// within [`ALIGNED`] of the best; a multiple of the true size lines up too, but is
/// larger), when any lines up clearly better than the typical lag ([`MARGIN`]); `None`
/// when the bytes cannot tell.
fn smallest_aligned(
    bytes: &[u8],
    expected: u32,
    candidates: &[u32],
    lag: impl Fn(u32) -> usize,
) -> Option<u32> {
    let mut scored: Vec<(u32, f64)> = candidates
        .iter()
        .chain([&expected])
        .filter_map(|&c| Some((c, score(bytes, lag(c))?)))
        .collect();
    if scored.len() < 3 {
        return None;
    }
    let mut sorted: Vec<f64> = scored.iter().map(|c| c.1).collect();
    sorted.sort_by(f64::total_cmp);
    let (best, typical) = (sorted[0], sorted[sorted.len() / 2]);
    if !(best < typical / MARGIN.0 && typical - best > MARGIN.1) {
        return None;
    }
    let near = best + (ALIGNED.0 * best).max(ALIGNED.1);
    scored.retain(|c| c.1 <= near);
    scored.iter().map(|c| c.0).min()
}

/// What the stream's bytes say of a frame size of `expected` (width, height): `None`
/// when it fits (or the bytes cannot tell), else the size found, with 0 for a height
/// that the bytes (fewer than two frames) cannot tell.
pub fn mismatch(bytes: &[u8], expected: (u32, u32)) -> Option<(u32, u32)> {
    let w = smallest_aligned(bytes, expected.0, &WIDTHS, |w| w as usize).unwrap_or(expected.0);
    let h = smallest_aligned(bytes, expected.1, &HEIGHTS, |h| w as usize * h as usize);
    match h {
        _ if (w, h.unwrap_or(expected.1)) == expected => None,
        Some(h) => Some((w, h)),
        None if w != expected.0 => Some((w, 0)),
        None => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` frames of a `w` x `h` picture with smooth structure (what rows of a camera
    /// frame share), slowly moving.
    fn stream(w: u32, h: u32, n: u32) -> Vec<u8> {
        let mut out = Vec::new();
        for f in 0..n {
            for y in 0..h {
                for x in 0..w {
                    let v = |a: f64| (127.0 + 100.0 * a.sin()) as u8;
                    let (xf, yf) = (x as f64 + f as f64, y as f64);
                    out.extend_from_slice(&[
                        v(xf / 23.0 + yf / 71.0),
                        v(xf / 37.0 - yf / 53.0 + 1.0),
                        v(xf / 29.0 + yf / 41.0 + 2.0),
                    ]);
                }
            }
        }
        out
    }

    #[test]
    fn the_right_size_stands_and_a_wrong_one_is_found_out() {
        let s = stream(320, 240, 3);
        assert_eq!(mismatch(&s, (320, 240)), None);
        assert_eq!(mismatch(&s, (640, 480)), Some((320, 240)));
        assert_eq!(mismatch(&s, (320, 180)), Some((320, 240)));
        // A blank picture cannot tell: the expected size stands.
        assert_eq!(mismatch(&vec![90; 640 * 480 * 6], (320, 240)), None);
    }
}
