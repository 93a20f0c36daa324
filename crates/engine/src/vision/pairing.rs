//! Picking a car's (front, rear) LED pair among blobs of its colours: by what the car
//! looked like when last seen, or by its spacing when it was never seen.

use super::blob::Blob;

/// (front, rear) pixel positions.
pub(crate) type LedPair = [(f64, f64); 2];

/// Rear -> front direction, image frame.
pub(crate) fn heading(p: LedPair) -> f64 {
    (p[0].1 - p[1].1).atan2(p[0].0 - p[1].0)
}

/// a - b wrapped into (-pi, pi].
pub(crate) fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

pub(crate) fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

/// What a car looked like when last seen, to pick its LEDs among look-alikes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Prior {
    pub spacing_px: f64,
    pub heading_rad: f64,
    /// How far the heading can have turned since (frames since the last good fix x
    /// `max_turn_rad`).
    pub max_turn_rad: f64,
    pub mid: (f64, f64),
}

/// The (front, rear) blob pair of colour indices (`fi`, `ri`) most like the car's
/// `prior`: the cost is the spacing change + the front's move on the circle around the
/// rear (spacing x heading change) + a tenth of the midpoint's move, all pixels; the
/// spacing may change by at most `tolerance` and the heading by at most the prior's
/// `max_turn_rad`. With no prior, the pair at most `max_pair` apart that `judge` scores
/// lowest (its distance, or its spacing error with a calibration). `judge` refuses a
/// pair with `None`.
pub(crate) fn best_pair(
    blobs: &[Blob],
    fi: usize,
    ri: usize,
    prior: Option<Prior>,
    max_pair: f64,
    tolerance: f64,
    judge: &dyn Fn(LedPair) -> Option<f64>,
) -> Option<LedPair> {
    let mut best: Option<(f64, LedPair)> = None;
    for f in blobs.iter().filter(|b| b.colour == fi).take(8) {
        for r in blobs.iter().filter(|b| b.colour == ri).take(8) {
            let pair = [(f.cx, f.cy), (r.cx, r.cy)];
            let d = dist(pair[0], pair[1]);
            let Some(judged) = judge(pair) else {
                continue;
            };
            let cost = match prior {
                Some(q) => {
                    let turn = angle_diff(heading(pair), q.heading_rad).abs();
                    if (d - q.spacing_px).abs() > tolerance * q.spacing_px || turn > q.max_turn_rad
                    {
                        continue;
                    }
                    let mid = ((pair[0].0 + pair[1].0) / 2.0, (pair[0].1 + pair[1].1) / 2.0);
                    (d - q.spacing_px).abs() + q.spacing_px * turn + 0.1 * dist(mid, q.mid)
                }
                None if d > max_pair => continue,
                None => judged,
            };
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, [(f.cx, f.cy), (r.cx, r.cy)]));
            }
        }
    }
    best.map(|(_, p)| p)
}
#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn plain(pair: LedPair) -> Option<f64> {
        Some(dist(pair[0], pair[1]))
    }

    fn blob(colour: usize, cx: f64, cy: f64) -> Blob {
        Blob {
            colour,
            area: 20,
            cx,
            cy,
        }
    }

    #[test]
    fn pairing_prefers_the_known_spacing_over_a_nearer_distractor() {
        // Front blobs (colour 0) at x = 100 (the LED) and 108 (a distractor); the rear
        // LED (colour 1) 18 px away from the true front.
        let blobs = [
            blob(0, 108.0, 50.0),
            blob(0, 100.0, 50.0),
            blob(1, 118.0, 50.0),
        ];
        let unknown = best_pair(&blobs, 0, 1, None, 60.0, 0.35, &plain).unwrap();
        assert_eq!(
            unknown[0],
            (108.0, 50.0),
            "closest pair when the spacing is unknown"
        );
        let prior = |spacing_px, heading_rad| Prior {
            spacing_px,
            heading_rad,
            max_turn_rad: 10.0,
            mid: (109.0, 50.0),
        };
        let known = best_pair(&blobs, 0, 1, Some(prior(18.0, PI)), 60.0, 0.35, &plain).unwrap();
        assert_eq!(known, [(100.0, 50.0), (118.0, 50.0)]);
        // Too far apart for one car, or far from the known spacing: no pair.
        assert!(best_pair(&blobs, 0, 1, None, 5.0, 0.35, &plain).is_none());
        assert!(best_pair(&blobs, 0, 1, Some(prior(40.0, PI)), 60.0, 0.35, &plain).is_none());
        assert!(best_pair(&blobs, 0, 2, None, 60.0, 0.35, &plain).is_none());
    }

    #[test]
    fn pairing_keeps_the_heading_when_a_look_alike_is_as_far() {
        // Rear at (100, 50). The front LED is 18 px to its right (heading 0); a
        // distractor of the front's colour is 18 px below it (heading pi/2).
        let blobs = [
            blob(0, 100.0, 68.0),
            blob(0, 118.0, 50.0),
            blob(1, 100.0, 50.0),
        ];
        let prior = Prior {
            spacing_px: 18.0,
            heading_rad: 0.1,
            max_turn_rad: 10.0,
            mid: (109.0, 50.0),
        };
        let got = best_pair(&blobs, 0, 1, Some(prior), 60.0, 0.35, &plain).unwrap();
        assert_eq!(got[0], (118.0, 50.0));
        // Only the look-alike left, a quarter turn away, one frame after the last fix:
        // no pair, rather than a confident wrong one.
        let one_frame = Prior {
            max_turn_rad: 0.8,
            ..prior
        };
        let look_alike = [blobs[0].clone(), blobs[2].clone()];
        assert!(best_pair(&look_alike, 0, 1, Some(one_frame), 60.0, 0.35, &plain).is_none());
        let later = Prior {
            max_turn_rad: 2.4,
            ..prior
        };
        assert!(best_pair(&look_alike, 0, 1, Some(later), 60.0, 0.35, &plain).is_some());
        assert!((angle_diff(-3.0, 3.0) - (TAU - 6.0)).abs() < 1e-12);
    }
}
