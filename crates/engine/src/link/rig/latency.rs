//! `amrlab rig latency`: how much older what a frame shows is than its arrival.
//!
//! The car stands still; its two marker LEDs swap colours (a `C` frame) and back, again
//! and again. Each swap happens at `t_c`, when the relay acknowledged the frame (the
//! radio and the LEDs then take a few ms more, counted in). The first frame that shows
//! the swap arrives at `t_new`, the last that does not at `t_old`: the frame exposed just
//! after the swap was exposed between those two frames' exposures, so the latency lies in
//! `(t_old - t_c, t_new - t_c]`. Each flash's estimate is the middle of that interval
//! (CHOICE: unbiased for a swap at a random moment of the frame period); the result is
//! the median over the flashes.
//!
//! A frame shows the swap when, in small discs around the LEDs where the tracker found
//! them, the front disc has more of the rear colour than of the front colour and the rear
//! disc the other way round.

use super::{Rig, RigError, RigFrame, median};
use crate::vision::{Colour, TrackedCar};

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct LatencyOptions {
    /// The car whose LEDs flash.
    pub car: usize,
    /// How many swaps (default 8: four there and four back).
    pub flashes: u32,
    /// Lockstep: world time per step while waiting for the swap to show, s (default
    /// 0.01: the estimate's resolution).
    pub step_s: f64,
    /// Give up on a swap no frame showed after this long, s (default 3).
    pub timeout_s: f64,
}

impl Default for LatencyOptions {
    fn default() -> Self {
        LatencyOptions {
            car: 0,
            flashes: 8,
            step_s: 0.01,
            timeout_s: 3.0,
        }
    }
}

/// One swap: when it was made and the frames either side of it, s on the rig's clock.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Flash {
    pub changed_s: f64,
    pub last_old_s: f64,
    pub first_new_s: f64,
}

impl Flash {
    /// This flash's estimate of the latency, s.
    pub fn latency_s(&self) -> f64 {
        0.5 * (self.last_old_s + self.first_new_s) - self.changed_s
    }
}

/// The measurement.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LatencyReport {
    pub car: usize,
    pub flashes: Vec<Flash>,
    /// The median of the flashes' estimates, ms.
    pub latency_ms: f64,
    /// The median time between frames, ms (the resolution of each flash's estimate).
    pub frame_interval_ms: f64,
}

/// Where car `car`'s LEDs are, pixels, and the radius of the discs looked at.
#[derive(Debug, Clone, Copy)]
struct Leds {
    front: (f64, f64),
    rear: (f64, f64),
    radius: f64,
}

/// Frames a car must be found in, in a row, before its LEDs' places count as known.
const FOUND_IN_ROW: usize = 3;

/// Measure the camera's delay with car `opts.car`'s LEDs.
pub fn measure(rig: &mut Rig, opts: &LatencyOptions) -> Result<LatencyReport, RigError> {
    let k = opts.car;
    if k >= rig.cars() {
        return Err(RigError::Camera(format!(
            "car {k} has no markers: the rig knows cars 0..{}",
            rig.cars()
        )));
    }
    let leds = find(rig, k, opts)?;
    let (front, rear) = (rig.markers()[k].front, rig.markers()[k].rear);
    let mut flashes = Vec::new();
    let mut intervals = Vec::new();
    let mut swapped = false;
    for _ in 0..opts.flashes {
        swapped = !swapped;
        rig.light(k, swapped)?;
        let changed_s = rig.now();
        let mut last_old_s = f64::NEG_INFINITY;
        let mut prev_t: Option<f64> = None;
        let first_new_s = loop {
            if rig.now() - changed_s > opts.timeout_s {
                return Err(RigError::Camera(format!(
                    "car {k}'s LEDs swapped colours at {changed_s:.3} s, but no frame showed \
                     it within {} s: is the camera live, and the car still in view?",
                    opts.timeout_s
                )));
            }
            let frames = rig.wait(opts.step_s, opts.step_s)?;
            let mut new = None;
            for f in &frames {
                if let Some(p) = prev_t {
                    intervals.push(f.t_s - p);
                }
                prev_t = Some(f.t_s);
                if new.is_none() && shows(f, &leds, front, rear) == Some(swapped) {
                    new = Some(f.t_s);
                } else if new.is_none() {
                    last_old_s = f.t_s;
                }
            }
            if let Some(t) = new {
                break t;
            }
        };
        if !last_old_s.is_finite() {
            // The swap showed in the first frame after it: the frame before is the bound.
            last_old_s = changed_s;
        }
        flashes.push(Flash {
            changed_s,
            last_old_s,
            first_new_s,
        });
        // A few frames of the new state before the next swap.
        rig.wait(
            3.0 * opts.step_s.max(median(&intervals).unwrap_or(0.0)),
            opts.step_s,
        )?;
    }
    if swapped {
        rig.light(k, false)?;
    }
    let estimates: Vec<f64> = flashes.iter().map(Flash::latency_s).collect();
    Ok(LatencyReport {
        car: k,
        latency_ms: 1e3 * median(&estimates).unwrap_or(0.0),
        frame_interval_ms: 1e3 * median(&intervals).unwrap_or(0.0),
        flashes,
    })
}

/// Wait until the tracker finds car `k` in [`FOUND_IN_ROW`] frames in a row; where its
/// LEDs are.
fn find(rig: &mut Rig, k: usize, opts: &LatencyOptions) -> Result<Leds, RigError> {
    let start = rig.now();
    let mut found: Vec<TrackedCar> = Vec::new();
    while rig.now() - start < super::FIRST_FRAME_S.max(opts.timeout_s) {
        for f in rig.wait(opts.step_s.max(0.02), opts.step_s.max(0.02))? {
            match rig.track(&f)?.into_iter().nth(k).filter(|c| !c.lost) {
                Some(c) => found.push(c),
                None => found.clear(),
            }
        }
        if found.len() >= FOUND_IN_ROW {
            let c = found.last().expect("found");
            let spacing = (c.front_px.0 - c.rear_px.0).hypot(c.front_px.1 - c.rear_px.1);
            return Ok(Leds {
                front: c.front_px,
                rear: c.rear_px,
                radius: (0.35 * spacing).max(2.0),
            });
        }
    }
    let m = rig.markers()[k];
    Err(RigError::Camera(format!(
        "car {k} ({} front, {} rear LED) not found in {:.1} s of frames: is it on, in \
         view, and are its LEDs lit?",
        m.front.name,
        m.rear.name,
        rig.now() - start
    )))
}

/// Whether frame `f` shows the LEDs swapped (`Some(true)`), as lit (`Some(false)`), or
/// cannot tell (`None`: too few pixels of either colour).
fn shows(f: &RigFrame, leds: &Leds, front: Colour, rear: Colour) -> Option<bool> {
    let count = |(cx, cy): (f64, f64)| {
        let (mut a, mut b) = (0i64, 0i64);
        let r = leds.radius;
        let (x0, x1) = ((cx - r).floor().max(0.0), (cx + r).ceil());
        let (y0, y1) = ((cy - r).floor().max(0.0), (cy + r).ceil());
        let (w, h) = (f.image.width() as f64, f.image.height() as f64);
        let mut y = y0;
        while y <= y1.min(h - 1.0) {
            let mut x = x0;
            while x <= x1.min(w - 1.0) {
                if (x - cx).hypot(y - cy) <= r {
                    let rgb = f.image.pixel(x as u32, y as u32);
                    a += front.matches(rgb) as i64;
                    b += rear.matches(rgb) as i64;
                }
                x += 1.0;
            }
            y += 1.0;
        }
        (a, b)
    };
    let (ff, fr) = count(leds.front);
    let (rf, rr) = count(leds.rear);
    // Lit as set: front colour in front, rear colour behind; swapped: the other way.
    let lit = ff + rr;
    let swapped = fr + rf;
    if lit.max(swapped) < 2 {
        return None;
    }
    (lit != swapped).then_some(swapped > lit)
}
