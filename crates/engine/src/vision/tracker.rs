//! The robust car tracker: the seed's FPA search (sec. 4.3, Table 2) per LED, each fix
//! refined to the centroid of its colour blob, and colour-blob detection to acquire cars
//! at the start and re-acquire lost ones. A car carries two LEDs of distinct colours
//! (front, rear): position = their midpoint, heading = atan2 of rear -> front.
//!
//! CHOICE (the seed pinpoints by hand and never re-acquires):
//! - acquisition: the front and rear blobs closest together (at most `max_pair_frac` of
//!   the image width apart); their spacing is remembered;
//! - a marker is lost when its best Eq. 7 distance exceeds `lost_distance`, when no blob
//!   of its colour is within one crop of the fix (with `refine`), or when the two LEDs'
//!   spacing leaves `spacing_tolerance` of the acquired one or the heading turns by more
//!   than `max_turn_rad` in a frame (a jump onto a distractor);
//! - a lost car is looked for near its last position (`local_radius_frac` of the image
//!   width), then in the whole frame; among the pairs that keep the spacing and turn at
//!   most `max_turn_rad` a frame since the last good fix, the one most like the car was
//!   wins (see `best_pair`), and its crops become the new targets (lighting changes across
//!   the arena); with none, the car stays lost.
//! - with `guard` (default), a car's own lit id digit or a look-alike cannot take over its
//!   fix (`super::gate`): with a calibration, pairs are formed and kept by the marker
//!   spacing in the LEDs' plane (acquisition picks the pair nearest that spacing, not the
//!   closest); a fix or a re-acquired pair whose midpoint leaves the motion gate is
//!   lost, never a fix; and each LED is centred by a small window, not its whole blob.
//! - `TrackerParams::seed()` switches refinement and re-acquisition off: the seed's own
//!   tracker, whose fixes are the FPA's pixels and whose lost cars stay lost.

use super::blob::{Blob, Rect, detect};
use super::calib::{Calibration, DEFAULT_MARKER_SPACING_M};
use super::colour::{Colour, MarkerPair, check_distinct};
use super::gate::{Motion, spacing_fits, spacing_m, window_centroid};
use super::hsv::Target;
use super::pairing::{LedPair, Prior, angle_diff, best_pair, dist, heading};
use super::seed_tracker::{Scratch, TrackParams, search, target_at};
use super::{Image, VisionError};
use crate::Rng;
use rand::SeedableRng;

/// Tracker parameters; defaults as documented in docs/algorithms.md.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerParams {
    /// The seed's search (Table 2).
    pub search: TrackParams,
    /// Refine each FPA fix to its blob's centroid. Default true.
    pub refine: bool,
    /// Re-acquire lost cars with the blob detector. Default true.
    pub reacquire: bool,
    /// Eq. 7 distance above which a fix is lost. Default 0.45 (a crop of plain floor
    /// scores about 0.5 against a target that is 40 % LED).
    pub lost_distance: f64,
    /// Smallest blob, pixels. Default 4.
    pub min_blob_px: u32,
    /// Largest LED spacing at acquisition, fraction of the image width. Default 0.12.
    pub max_pair_frac: f64,
    /// Allowed relative change of the LED spacing. Default 0.35.
    pub spacing_tolerance: f64,
    /// Radius of the local re-acquisition search, fraction of the image width. Default 0.15.
    pub local_radius_frac: f64,
    /// Largest heading change from one frame to the next, rad. Default 0.8 (a Tiny:bit
    /// spinning at full speed turns about 1 rad a frame at 30 frames/s).
    pub max_turn_rad: f64,
    /// Guard each fix against look-alikes: calibrated spacing, motion gate, windowed
    /// centroid (see the module doc). Default true.
    pub guard: bool,
    /// The motion gate's top speed, m/s. Default 1.5 (a Tiny:bit's 1.30 m/s and some).
    pub max_speed_m_s: f64,
    /// Seed of the FPA's generator. Default 1.
    pub seed: u64,
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            search: TrackParams::default(),
            refine: true,
            reacquire: true,
            lost_distance: 0.45,
            min_blob_px: 4,
            max_pair_frac: 0.12,
            spacing_tolerance: 0.35,
            local_radius_frac: 0.15,
            max_turn_rad: 0.8,
            guard: true,
            max_speed_m_s: 1.5,
            seed: 1,
        }
    }
}

impl TrackerParams {
    /// The seed's tracker: FPA fixes only, no refinement, no re-acquisition.
    pub fn seed() -> TrackerParams {
        TrackerParams {
            refine: false,
            reacquire: false,
            ..TrackerParams::default()
        }
    }
}

/// A car's pose in the world frame (metres, x right, y down; heading from +x to +y).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MetricPose {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}

/// One car in one frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrackedCar {
    /// Index into the tracker's marker pairs.
    pub robot: usize,
    /// Capture time of the frame, seconds.
    pub t_s: f64,
    pub front_px: (f64, f64),
    pub rear_px: (f64, f64),
    /// Midpoint of the LEDs, pixels (NaN until the car was first seen).
    pub x_px: f64,
    pub y_px: f64,
    /// Image-frame heading (from +x toward +y, y down), rear -> front.
    pub heading_rad: f64,
    /// The pose in metres when the tracker has a calibration.
    pub metres: Option<MetricPose>,
    /// No trustworthy fix this frame: the pose is the last good one.
    pub lost: bool,
    /// Found again by the blob detector this frame.
    pub reacquired: bool,
    /// The larger of the two LEDs' Eq. 7 distances this frame.
    pub distance: f64,
}

struct Led {
    target: Target,
    at: (f64, f64),
}

struct Car {
    pair: MarkerPair,
    leds: Option<[Led; 2]>,
    spacing_px: f64,
    last: Option<TrackedCar>,
    /// The tracker's frame count when this car last had a good fix.
    good_frame: u64,
    /// Its midpoint's motion up to the last good fix.
    motion: Option<Motion>,
}

/// Tracks cars of two LEDs each, frame by frame.
pub struct Tracker {
    cars: Vec<Car>,
    calibration: Option<Calibration>,
    params: TrackerParams,
    rng: Rng,
    scratch: Scratch,
    /// Frames tracked so far.
    frame: u64,
}

impl Tracker {
    /// A tracker for `markers` (every LED colour distinct), with an optional calibration
    /// for poses in metres.
    pub fn new(
        markers: Vec<MarkerPair>,
        calibration: Option<Calibration>,
        params: TrackerParams,
    ) -> Result<Tracker, VisionError> {
        check_distinct(&markers)?;
        Ok(Tracker {
            cars: markers
                .into_iter()
                .map(|pair| Car {
                    pair,
                    leds: None,
                    spacing_px: 0.0,
                    last: None,
                    good_frame: 0,
                    motion: None,
                })
                .collect(),
            calibration,
            rng: Rng::seed_from_u64(params.seed),
            params,
            scratch: Scratch::default(),
            frame: 0,
        })
    }

    pub fn cars(&self) -> usize {
        self.cars.len()
    }

    /// Pinpoint car `car` (< [`Tracker::cars`]) by its LEDs' pixels in `image`, the seed's
    /// manual initialisation; the next `track` starts its search there.
    pub fn pinpoint(&mut self, car: usize, image: &Image, front: (f64, f64), rear: (f64, f64)) {
        let crop = self.params.search.crop_px;
        let c = &mut self.cars[car];
        c.leds = Some([front, rear].map(|at| Led {
            target: target_at(image, at.0, at.1, crop),
            at,
        }));
        c.spacing_px = dist(front, rear);
    }

    /// Track every car in `frame`, captured at `t_s`; one entry per car, in marker order.
    pub fn track(&mut self, frame: &Image, t_s: f64) -> Vec<TrackedCar> {
        self.frame += 1;
        let mut global: Option<Vec<Blob>> = None;
        let all: Vec<Colour> = self
            .cars
            .iter()
            .flat_map(|c| [c.pair.front, c.pair.rear])
            .collect();
        let mut out = Vec::with_capacity(self.cars.len());
        for i in 0..self.cars.len() {
            let t = match self.follow(i, frame, t_s) {
                Some((fixes, d, true)) => self.report(i, Some(fixes), false, false, d, t_s),
                // The seed keeps a bad fix and carries on from it.
                Some((fixes, d, false)) if !self.params.reacquire => {
                    self.report(i, Some(fixes), true, false, d, t_s)
                }
                followed => {
                    let d = followed.map_or(1.0, |f| f.1);
                    match self.acquire(i, frame, &all, &mut global, t_s) {
                        Some(found) => {
                            let again = self.cars[i].last.is_some();
                            self.report(i, Some(found), false, again, 0.0, t_s)
                        }
                        None => self.report(i, None, true, false, d, t_s),
                    }
                }
            };
            out.push(t);
        }
        out
    }

    /// The FPA search for both LEDs of an acquired car, refined and checked: the fixes,
    /// the worse Eq. 7 distance and whether both hold; `None` before acquisition.
    fn follow(&mut self, i: usize, frame: &Image, t_s: f64) -> Option<(LedPair, f64, bool)> {
        let p = &self.params;
        let cal = self.calibration.as_ref().filter(|_| p.guard);
        let car = &mut self.cars[i];
        let leds = car.leds.as_mut()?;
        let colours = [car.pair.front, car.pair.rear];
        let mut fixes = [(0.0, 0.0); 2];
        let mut worst = 0.0f64;
        let mut ok = true;
        for (k, led) in leds.iter_mut().enumerate() {
            let f = search(
                frame,
                &led.target,
                led.at,
                &p.search,
                &mut self.rng,
                &mut self.scratch,
            );
            worst = worst.max(f.distance);
            ok &= f.distance <= p.lost_distance;
            fixes[k] = (f.x, f.y);
            if p.refine {
                let crop = p.search.crop_px as f64;
                match nearest_blob(frame, colours[k], fixes[k], crop, p.min_blob_px) {
                    Some(b) if p.guard => {
                        let r = WINDOW_SPACINGS * car.spacing_px.max(MIN_SPACING_PX);
                        fixes[k] = window_centroid(frame, colours[k], (b.cx, b.cy), r);
                    }
                    Some(b) => fixes[k] = (b.cx, b.cy),
                    None => ok = false,
                }
            }
        }
        ok &= spacing_fits(cal, fixes, car.spacing_px, p.spacing_tolerance);
        if p.guard {
            ok &= car.motion.is_none_or(|m| {
                let (speed, slack) = gate_px(car.spacing_px, cal, p.max_speed_m_s);
                m.admits(t_s, midpoint(fixes), speed, slack)
            });
        }
        if let Some(last) = car.last.filter(|l| l.heading_rad.is_finite()) {
            ok &= angle_diff(heading(fixes), last.heading_rad).abs() <= p.max_turn_rad;
        }
        if ok || !p.reacquire {
            for (led, f) in leds.iter_mut().zip(fixes) {
                led.at = f;
            }
        }
        Some((fixes, worst, ok))
    }

    /// Find car `i` with the blob detector: near its last pose first, then everywhere.
    fn acquire(
        &mut self,
        i: usize,
        frame: &Image,
        all: &[Colour],
        global: &mut Option<Vec<Blob>>,
        t_s: f64,
    ) -> Option<LedPair> {
        let p = &self.params;
        let cal = self.calibration.as_ref().filter(|_| p.guard);
        let car = &self.cars[i];
        let colours = [car.pair.front, car.pair.rear];
        let known = (car.spacing_px > 0.0).then_some(car.spacing_px);
        let gap = self.frame.saturating_sub(car.good_frame) as f64;
        let prior = car.last.filter(|l| l.x_px.is_finite()).map(|l| Prior {
            spacing_px: car.spacing_px,
            heading_rad: l.heading_rad,
            max_turn_rad: p.max_turn_rad * gap,
            mid: (l.x_px, l.y_px),
        });
        let max_pair = p.max_pair_frac * frame.width() as f64;
        let (speed, slack) = gate_px(car.spacing_px, cal, p.max_speed_m_s);
        let motion = car.motion.filter(|_| p.guard);
        // With a calibration, a pair is judged by its spacing in the LEDs' plane (its
        // error there is the cost without a prior); a known car must also keep to its
        // motion.
        let judge = |pair: LedPair| -> Option<f64> {
            if motion.is_some_and(|m| !m.admits(t_s, midpoint(pair), speed, slack)) {
                return None;
            }
            match cal {
                Some(c) => {
                    let d = spacing_m(c, pair)?;
                    let off = (d - c.marker_spacing_m).abs();
                    (off <= p.spacing_tolerance * c.marker_spacing_m).then_some(off)
                }
                None => Some(dist(pair[0], pair[1])),
            }
        };
        let pick = |blobs: &[Blob], fi: usize, ri: usize| {
            best_pair(blobs, fi, ri, prior, max_pair, p.spacing_tolerance, &judge)
        };
        let mut found = None;
        if let Some(last) = car.last.filter(|l| l.x_px.is_finite()) {
            let r = p.local_radius_frac * frame.width() as f64;
            let region = Rect::around(frame, last.x_px, last.y_px, r);
            found = pick(&detect(frame, &colours, region, p.min_blob_px), 0, 1);
        }
        if found.is_none() {
            let blobs =
                global.get_or_insert_with(|| detect(frame, all, Rect::full(frame), p.min_blob_px));
            let fi = all.iter().position(|c| *c == colours[0])?;
            found = pick(blobs, fi, fi + 1);
        }
        let mut pair = found?;
        if p.guard {
            let r = WINDOW_SPACINGS * dist(pair[0], pair[1]).max(MIN_SPACING_PX);
            for (k, at) in pair.iter_mut().enumerate() {
                *at = window_centroid(frame, colours[k], *at, r);
            }
        }
        let crop = p.search.crop_px;
        let car = &mut self.cars[i];
        car.leds = Some(pair.map(|at| Led {
            target: target_at(frame, at.0, at.1, crop),
            at,
        }));
        if known.is_none() {
            car.spacing_px = dist(pair[0], pair[1]);
        }
        Some(pair)
    }

    /// The car's entry for this frame from its LED positions, or from its last good
    /// pose when there are none.
    fn report(
        &mut self,
        i: usize,
        leds: Option<LedPair>,
        lost: bool,
        reacquired: bool,
        distance: f64,
        t_s: f64,
    ) -> TrackedCar {
        let car = &mut self.cars[i];
        let nan = (f64::NAN, f64::NAN);
        let (front, rear) = match (leds, car.last) {
            (Some([f, r]), _) => (f, r),
            (None, Some(l)) => (l.front_px, l.rear_px),
            (None, None) => (nan, nan),
        };
        let metres = self.calibration.as_ref().and_then(|c| {
            let f = c.marker_metres(front)?;
            let r = c.marker_metres(rear)?;
            let pose = MetricPose {
                x_m: (f.0 + r.0) / 2.0,
                y_m: (f.1 + r.1) / 2.0,
                heading_rad: (f.1 - r.1).atan2(f.0 - r.0),
            };
            pose.x_m.is_finite().then_some(pose)
        });
        let t = TrackedCar {
            robot: i,
            t_s,
            front_px: front,
            rear_px: rear,
            x_px: (front.0 + rear.0) / 2.0,
            y_px: (front.1 + rear.1) / 2.0,
            heading_rad: (front.1 - rear.1).atan2(front.0 - rear.0),
            metres,
            lost,
            reacquired,
            distance,
        };
        if leds.is_some() {
            car.last = Some(t);
        }
        if !lost {
            car.good_frame = self.frame;
            car.motion = Some(Motion::next(car.motion, t_s, (t.x_px, t.y_px)));
        }
        t
    }
}

/// The guard's centring window, in marker spacings (see `super::gate`).
const WINDOW_SPACINGS: f64 = 0.3;
/// A spacing below this many pixels is taken as this (a car far off or not yet seen).
const MIN_SPACING_PX: f64 = 8.0;

/// The motion gate in pixels: top speed, pixels a second (the marker spacing scales
/// metres to pixels), and the slack of half a spacing.
fn gate_px(spacing_px: f64, cal: Option<&Calibration>, max_speed_m_s: f64) -> (f64, f64) {
    let spacing_m = cal.map_or(DEFAULT_MARKER_SPACING_M, |c| c.marker_spacing_m);
    let px = spacing_px.max(MIN_SPACING_PX);
    (max_speed_m_s * px / spacing_m, 0.5 * px)
}

fn midpoint(p: LedPair) -> (f64, f64) {
    ((p[0].0 + p[1].0) / 2.0, (p[0].1 + p[1].1) / 2.0)
}

/// The blob of `colour` nearest `at`, within `r` (a distractor beside the LED must not
/// win by being bigger).
fn nearest_blob(frame: &Image, colour: Colour, at: (f64, f64), r: f64, min: u32) -> Option<Blob> {
    detect(frame, &[colour], Rect::around(frame, at.0, at.1, r), min)
        .into_iter()
        .map(|b| (dist((b.cx, b.cy), at), b))
        .filter(|(d, _)| *d <= r)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, b)| b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_car_never_seen_is_lost_with_no_pose() {
        let pairs = MarkerPair::parse_list("red,green").unwrap();
        let mut t = Tracker::new(pairs, None, TrackerParams::default()).unwrap();
        let mut grey = Image::new(64, 48);
        grey.as_raw_mut().fill(100);
        let c = t.track(&grey, 0.5)[0];
        assert!(c.lost && c.x_px.is_nan() && c.metres.is_none());
        assert_eq!((c.robot, c.t_s), (0, 0.5));
        let twice = MarkerPair::parse_list("red,green;blue,red");
        assert!(twice.is_err());
    }
}
