//! What keeps a car's fix its own: the marker spacing measured in the LEDs' plane (from
//! the calibration), a motion gate around where the car's last two fixes say it is now,
//! and a centroid that ignores light merged onto an LED's blob (the car's own lit id
//! digit, a look-alike beside it).
//!
//! CHOICE: the motion model is constant velocity in pixels from the last two good fixes;
//! the gate's radius is the distance a car at `max_speed_m_s` covers since the last fix,
//! plus half the marker spacing (start-up, braking, noise). The centroid is a mean shift
//! over the pixels of the LED's colour within 0.3 marker spacings of the blob's centroid
//! (3 steps): an LED's glow lies within that, the micro:bit's matrix 3 cm off does not.

use super::Image;
use super::blob::Rect;
use super::calib::Calibration;
use super::colour::Colour;
use super::hsv::rgb_to_hsv;

/// Where a car's midpoint was and how fast it moved, pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Motion {
    pub t_s: f64,
    pub mid: (f64, f64),
    /// Pixels per second; zero after a single fix.
    pub vel: (f64, f64),
}

impl Motion {
    /// The motion after a good fix at `mid`, `t_s`.
    pub(crate) fn next(prev: Option<Motion>, t_s: f64, mid: (f64, f64)) -> Motion {
        let vel = match prev {
            Some(p) if t_s - p.t_s > 1e-6 && t_s - p.t_s < 0.5 => (
                (mid.0 - p.mid.0) / (t_s - p.t_s),
                (mid.1 - p.mid.1) / (t_s - p.t_s),
            ),
            _ => (0.0, 0.0),
        };
        Motion { t_s, mid, vel }
    }

    /// Whether a fix of midpoint `mid` at `t_s` agrees with the motion: within the
    /// distance the car can cover at `max_speed_px_s` of where its velocity puts it.
    pub(crate) fn admits(
        &self,
        t_s: f64,
        mid: (f64, f64),
        max_speed_px_s: f64,
        slack_px: f64,
    ) -> bool {
        let dt = (t_s - self.t_s).max(0.0);
        let want = (self.mid.0 + self.vel.0 * dt, self.mid.1 + self.vel.1 * dt);
        let off = (mid.0 - want.0).hypot(mid.1 - want.1);
        off <= max_speed_px_s * dt + slack_px
    }
}

/// The distance of a (front, rear) pair in the LEDs' plane, metres.
pub(crate) fn spacing_m(cal: &Calibration, pair: [(f64, f64); 2]) -> Option<f64> {
    let f = cal.marker_metres(pair[0])?;
    let r = cal.marker_metres(pair[1])?;
    Some((f.0 - r.0).hypot(f.1 - r.1))
}

/// Whether a pair is `spacing` apart within `tolerance` (relative): metres in the LEDs'
/// plane with a calibration, else pixels.
pub(crate) fn spacing_fits(
    cal: Option<&Calibration>,
    pair: [(f64, f64); 2],
    spacing_px: f64,
    tolerance: f64,
) -> bool {
    match cal {
        Some(c) => spacing_m(c, pair)
            .is_some_and(|d| (d - c.marker_spacing_m).abs() <= tolerance * c.marker_spacing_m),
        None => {
            let d = (pair[0].0 - pair[1].0).hypot(pair[0].1 - pair[1].1);
            (d - spacing_px).abs() <= tolerance * spacing_px.max(1.0)
        }
    }
}

/// The centroid of the pixels of `colour` within `r` of a point, moved there 3 times
/// from `at`; `at` itself when no pixel matches.
pub(crate) fn window_centroid(frame: &Image, colour: Colour, at: (f64, f64), r: f64) -> (f64, f64) {
    let mut c = at;
    for _ in 0..3 {
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0u32);
        let rect = Rect::around(frame, c.0, c.1, r);
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                if (px - c.0).powi(2) + (py - c.1).powi(2) > r * r {
                    continue;
                }
                let (h, s, v) = rgb_to_hsv(frame.pixel(x, y));
                if colour.matches_hsv(h, s, v) {
                    sx += px;
                    sy += py;
                    n += 1;
                }
            }
        }
        if n == 0 {
            return c;
        }
        let next = (sx / n as f64, sy / n as f64);
        let moved = (next.0 - c.0).hypot(next.1 - c.1);
        c = next;
        if moved < 0.01 {
            break;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gate_follows_the_velocity_and_widens_with_time() {
        let a = Motion::next(None, 0.0, (100.0, 50.0));
        let b = Motion::next(Some(a), 0.1, (110.0, 50.0));
        assert_eq!(b.vel, (100.0, 0.0));
        // 0.1 s later the car should be near x = 120.
        assert!(b.admits(0.2, (121.0, 50.0), 0.0, 2.0));
        assert!(!b.admits(0.2, (110.0, 50.0), 0.0, 2.0));
        assert!(b.admits(0.2, (110.0, 50.0), 100.0, 2.0));
    }

    #[test]
    fn a_blob_merged_with_light_beside_it_centres_back_on_its_led() {
        let red = Colour::by_name("red").unwrap();
        // An LED disc of radius 3 at (20, 20) and a strip of red 6 px to its right,
        // touching it: one blob whose centroid is pulled right.
        let frame = Image::from_fn(60, 40, |x, y| {
            let (fx, fy) = (x as f64 + 0.5 - 20.0, y as f64 + 0.5 - 20.0);
            if fx.hypot(fy) <= 3.0 || ((3.0..9.0).contains(&fx) && fy.abs() < 1.0) {
                [250, 20, 20]
            } else {
                [120, 120, 110]
            }
        });
        let c = window_centroid(&frame, red, (22.0, 20.0), 4.0);
        assert!(
            (c.0 - 20.0).abs() < 0.6 && (c.1 - 20.0).abs() < 0.3,
            "{c:?}"
        );
    }
}
