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
//! - `TrackerParams::seed()` switches refinement and re-acquisition off: the seed's own
//!   tracker, whose fixes are the FPA's pixels and whose lost cars stay lost.

use super::blob::{Blob, Rect, detect};
use super::calib::Calibration;
use super::colour::{Colour, MarkerPair, check_distinct};
use super::hsv::Target;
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

/// (front, rear) pixel positions.
type LedPair = [(f64, f64); 2];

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
            let t = match self.follow(i, frame) {
                Some((fixes, d, true)) => self.report(i, Some(fixes), false, false, d, t_s),
                // The seed keeps a bad fix and carries on from it.
                Some((fixes, d, false)) if !self.params.reacquire => {
                    self.report(i, Some(fixes), true, false, d, t_s)
                }
                followed => {
                    let d = followed.map_or(1.0, |f| f.1);
                    match self.acquire(i, frame, &all, &mut global) {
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
    fn follow(&mut self, i: usize, frame: &Image) -> Option<(LedPair, f64, bool)> {
        let p = &self.params;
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
                    Some(b) => fixes[k] = (b.cx, b.cy),
                    None => ok = false,
                }
            }
        }
        let spacing = dist(fixes[0], fixes[1]);
        ok &= (spacing - car.spacing_px).abs() <= p.spacing_tolerance * car.spacing_px.max(1.0);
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
    ) -> Option<LedPair> {
        let p = &self.params;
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
        let pick = |blobs: &[Blob], fi: usize, ri: usize| {
            best_pair(blobs, fi, ri, prior, max_pair, p.spacing_tolerance)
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
        let pair = found?;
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
        }
        t
    }
}

/// Rear -> front direction, image frame.
fn heading(p: LedPair) -> f64 {
    (p[0].1 - p[1].1).atan2(p[0].0 - p[1].0)
}

/// a - b wrapped into (-pi, pi].
fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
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

/// What a car looked like when last seen, to pick its LEDs among look-alikes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Prior {
    spacing_px: f64,
    heading_rad: f64,
    /// How far the heading can have turned since (frames since the last good fix x
    /// `max_turn_rad`).
    max_turn_rad: f64,
    mid: (f64, f64),
}

/// The (front, rear) blob pair of colour indices (`fi`, `ri`) most like the car's
/// `prior`: the cost is the spacing change + the front's move on the circle around the
/// rear (spacing x heading change) + a tenth of the midpoint's move, all pixels; the
/// spacing may change by at most `tolerance` and the heading by at most the prior's
/// `max_turn_rad`. With no prior, the closest pair at most `max_pair` apart.
fn best_pair(
    blobs: &[Blob],
    fi: usize,
    ri: usize,
    prior: Option<Prior>,
    max_pair: f64,
    tolerance: f64,
) -> Option<LedPair> {
    let mut best: Option<(f64, LedPair)> = None;
    for f in blobs.iter().filter(|b| b.colour == fi).take(8) {
        for r in blobs.iter().filter(|b| b.colour == ri).take(8) {
            let pair = [(f.cx, f.cy), (r.cx, r.cy)];
            let d = dist(pair[0], pair[1]);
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
                None => d,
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
        let unknown = best_pair(&blobs, 0, 1, None, 60.0, 0.35).unwrap();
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
        let known = best_pair(&blobs, 0, 1, Some(prior(18.0, PI)), 60.0, 0.35).unwrap();
        assert_eq!(known, [(100.0, 50.0), (118.0, 50.0)]);
        // Too far apart for one car, or far from the known spacing: no pair.
        assert!(best_pair(&blobs, 0, 1, None, 5.0, 0.35).is_none());
        assert!(best_pair(&blobs, 0, 1, Some(prior(40.0, PI)), 60.0, 0.35).is_none());
        assert!(best_pair(&blobs, 0, 2, None, 60.0, 0.35).is_none());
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
        let got = best_pair(&blobs, 0, 1, Some(prior), 60.0, 0.35).unwrap();
        assert_eq!(got[0], (118.0, 50.0));
        // Only the look-alike left, a quarter turn away, one frame after the last fix:
        // no pair, rather than a confident wrong one.
        let one_frame = Prior {
            max_turn_rad: 0.8,
            ..prior
        };
        let look_alike = [blobs[0].clone(), blobs[2].clone()];
        assert!(best_pair(&look_alike, 0, 1, Some(one_frame), 60.0, 0.35).is_none());
        let later = Prior {
            max_turn_rad: 2.4,
            ..prior
        };
        assert!(best_pair(&look_alike, 0, 1, Some(later), 60.0, 0.35).is_some());
        assert!((angle_diff(-3.0, 3.0) - (TAU - 6.0)).abs() < 1e-12);
    }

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
