//! The tracker on rendered sequences with known truth (noise, motion blur, uneven light,
//! distractors): the robust tracker (the seed's FPA search + blob refinement and
//! re-acquisition) must keep the mean position error <= 2 px, the lost frames <= 1 %
//! and the mean heading error <= 10 degrees; the seed's pure FPA tracker is measured on
//! the same frames and its figures printed (docs/algorithms.md quotes them). The
//! distractors include a light of one car's front colour right on its path.

use crate::vision_support;

use amrlab_engine::vision::{Tracker, TrackerParams};
use vision_support::{Sequence, angle_diff, sequence};

#[derive(Debug, Default)]
struct Score {
    samples: usize,
    lost: usize,
    reacquired: usize,
    sum_err_px: f64,
    max_err_px: f64,
    sum_heading_deg: f64,
    /// Frames not flagged lost but more than 5 px off: confidently wrong.
    wrong: usize,
}

impl Score {
    fn mean_err(&self) -> f64 {
        self.sum_err_px / self.samples as f64
    }
    fn mean_heading(&self) -> f64 {
        self.sum_heading_deg / self.samples as f64
    }
    fn lost_frac(&self) -> f64 {
        self.lost as f64 / self.samples as f64
    }
}

/// Track `seq` and score every car in every frame after the first (lost frames count
/// with the pose they report, the last good one).
fn score(seq: &Sequence, params: TrackerParams, pinpoint: bool) -> Score {
    score_pinned(seq, params, pinpoint, 5.0)
}

fn score_pinned(seq: &Sequence, params: TrackerParams, pinpoint: bool, wrong_px: f64) -> Score {
    score_through(seq, params, pinpoint, wrong_px, None)
}

fn score_through(
    seq: &Sequence,
    params: TrackerParams,
    pinpoint: bool,
    wrong_px: f64,
    calibration: Option<amrlab_engine::vision::Calibration>,
) -> Score {
    let mut t = Tracker::new(seq.markers.clone(), calibration, params).unwrap();
    if pinpoint {
        for (k, [f, r]) in seq.truth[0].iter().enumerate() {
            t.pinpoint(k, &seq.frames[0], *f, *r);
        }
    }
    let mut s = Score::default();
    for (i, frame) in seq.frames.iter().enumerate() {
        let cars = t.track(frame, seq.t_s[i]);
        if i == 0 {
            continue;
        }
        for (car, [f, r]) in cars.iter().zip(&seq.truth[i]) {
            let (tx, ty) = ((f.0 + r.0) / 2.0, (f.1 + r.1) / 2.0);
            let th = (f.1 - r.1).atan2(f.0 - r.0);
            let mut err = (car.x_px - tx).hypot(car.y_px - ty);
            let mut dh = angle_diff(car.heading_rad, th).abs().to_degrees();
            if !err.is_finite() {
                (err, dh) = (1e3, 180.0);
            }
            s.samples += 1;
            s.lost += car.lost as usize;
            s.reacquired += car.reacquired as usize;
            s.sum_err_px += err;
            s.max_err_px = s.max_err_px.max(err);
            s.sum_heading_deg += dh;
            s.wrong += (!car.lost && err > wrong_px) as usize;
        }
    }
    s
}

/// Each of the robust tracker's two additions alone, printed.
fn ablation(seq: &Sequence, seed: u64, label: &str) {
    for (name, refine, reacquire) in [
        ("refine only", true, false),
        ("re-acquire only", false, true),
    ] {
        let params = TrackerParams {
            seed,
            refine,
            reacquire,
            ..TrackerParams::default()
        };
        let a = score(seq, params, false);
        eprintln!(
            "{label}: {name} {:.2} px (max {:.1}), {:.2} deg, lost {}, reacquired {}",
            a.mean_err(),
            a.max_err_px,
            a.mean_heading(),
            a.lost,
            a.reacquired
        );
    }
}

#[test]
fn robust_tracker_meets_the_bar_and_the_seeds_tracker_is_measured() {
    let mut robust = Score::default();
    let mut seed = Score::default();
    for k in 0..4u64 {
        let seq = sequence(100 + k, 3, 150, true);
        let seeded = |base: TrackerParams| TrackerParams { seed: k, ..base };
        let r = score(&seq, seeded(TrackerParams::default()), false);
        let p = score(&seq, seeded(TrackerParams::seed()), true);
        ablation(&seq, k, &format!("sequence {k}"));
        eprintln!(
            "sequence {k}: robust {:.2} px (max {:.1}), {:.2} deg, lost {}, reacquired {}, \
             wrong {}; seed FPA {:.2} px (max {:.1}), {:.2} deg, lost {}, wrong {}",
            r.mean_err(),
            r.max_err_px,
            r.mean_heading(),
            r.lost,
            r.reacquired,
            r.wrong,
            p.mean_err(),
            p.max_err_px,
            p.mean_heading(),
            p.lost,
            p.wrong
        );
        for (all, one) in [(&mut robust, r), (&mut seed, p)] {
            all.samples += one.samples;
            all.lost += one.lost;
            all.reacquired += one.reacquired;
            all.sum_err_px += one.sum_err_px;
            all.max_err_px = all.max_err_px.max(one.max_err_px);
            all.sum_heading_deg += one.sum_heading_deg;
            all.wrong += one.wrong;
        }
    }
    eprintln!(
        "all: robust {:.3} px, {:.2} deg, lost {:.2} %, wrong {}; seed FPA {:.3} px, {:.2} deg, \
         lost {:.2} %, wrong {} ({} car-frames)",
        robust.mean_err(),
        robust.mean_heading(),
        100.0 * robust.lost_frac(),
        robust.wrong,
        seed.mean_err(),
        seed.mean_heading(),
        100.0 * seed.lost_frac(),
        seed.wrong,
        robust.samples
    );
    assert!(
        robust.mean_err() <= 2.0,
        "mean error {:.3} px",
        robust.mean_err()
    );
    assert!(
        robust.lost_frac() <= 0.01,
        "lost {:.2} %",
        100.0 * robust.lost_frac()
    );
    assert!(
        robust.mean_heading() <= 10.0,
        "heading {:.2} deg",
        robust.mean_heading()
    );
    // Worse than a lost frame: a pose far off that claims to be good.
    assert!(
        robust.wrong * 100 <= robust.samples,
        "{} confidently wrong",
        robust.wrong
    );
    // The refinement is what buys sub-pixel positions: it must beat the seed's pixels.
    assert!(robust.mean_err() < seed.mean_err());
}

#[test]
fn tracking_is_deterministic_with_the_seed() {
    let seq = sequence(7, 2, 20, true);
    let run = || {
        let mut t = Tracker::new(seq.markers.clone(), None, TrackerParams::default()).unwrap();
        seq.frames
            .iter()
            .enumerate()
            .flat_map(|(i, f)| t.track(f, i as f64))
            .map(|c| (c.x_px.to_bits(), c.y_px.to_bits(), c.lost))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn a_car_that_leaves_and_comes_back_is_lost_then_reacquired() {
    let seq = sequence(11, 1, 60, false);
    let mut t = Tracker::new(seq.markers.clone(), None, TrackerParams::default()).unwrap();
    // A uniform grey frame has no LEDs at all: the car is out of view for 20 frames and
    // comes back far outside the search window.
    let mut blank = seq.frames[0].clone();
    blank.as_raw_mut().fill(120);
    let mut log = Vec::new();
    for (i, f) in seq.frames.iter().enumerate() {
        let frame = if (10..30).contains(&i) { &blank } else { f };
        log.push(t.track(frame, i as f64)[0]);
    }
    assert!(log[..10].iter().all(|c| !c.lost));
    assert!(log[10..30].iter().all(|c| c.lost), "no LEDs in view: lost");
    // While lost, the pose is the last good one.
    assert_eq!((log[20].x_px, log[20].y_px), (log[9].x_px, log[9].y_px));
    let [f, r] = seq.truth[30][0];
    let moved = (log[9].x_px - (f.0 + r.0) / 2.0).hypot(log[9].y_px - (f.1 + r.1) / 2.0);
    assert!(
        moved > 20.0,
        "the car moved {moved:.1} px while out of view"
    );
    assert!(log[30].reacquired && !log[30].lost, "{:?}", log[30]);
    let err = (log[30].x_px - (f.0 + r.0) / 2.0).hypot(log[30].y_px - (f.1 + r.1) / 2.0);
    assert!(err < 1.5, "re-acquired {err:.2} px off");
    assert!(log[31..].iter().all(|c| !c.lost && !c.reacquired));
}

#[test]
fn after_dropped_frames_only_reacquisition_finds_the_cars_again() {
    // Twelve frames lost in transfer: the cars jump farther than the seed's window.
    let mut seq = sequence(21, 3, 90, true);
    // Their capture times stay theirs: the motion gate knows how long the cars were
    // unseen.
    seq.frames.drain(40..52);
    seq.truth.drain(40..52);
    seq.t_s.drain(40..52);
    let robust = score(&seq, TrackerParams::default(), false);
    let plain = score(&seq, TrackerParams::seed(), true);
    ablation(&seq, 0, "after a 12-frame gap");
    eprintln!(
        "after a 12-frame gap: robust {:.2} px, lost {}, reacquired {}; seed FPA {:.2} px (max {:.1}), lost {}",
        robust.mean_err(),
        robust.lost,
        robust.reacquired,
        plain.mean_err(),
        plain.max_err_px,
        plain.lost
    );
    assert!(robust.mean_err() <= 2.0 && robust.lost <= 3, "{robust:?}");
    assert!(robust.reacquired >= 1, "{robust:?}");
    assert!(plain.mean_err() > 3.0 * robust.mean_err(), "{plain:?}");
}

#[test]
fn a_lit_id_digit_and_look_alikes_never_give_a_wrong_fix() {
    let mut all = Score::default();
    let (mut near, mut unguarded) = (0, 0);
    for k in 0..3u64 {
        let seq = vision_support::sequence_through(
            200 + k,
            3,
            150,
            vision_support::Distractors::Beside,
            amrlab_engine::vision::View::phone(),
            true,
        );
        let params = TrackerParams {
            seed: k,
            ..TrackerParams::default()
        };
        let cal = Some(seq.camera.calibration.clone());
        let s = score_through(&seq, params.clone(), false, 2.0, cal.clone());
        let off = TrackerParams {
            guard: false,
            ..params
        };
        let a = score_through(&seq, off, false, 2.0, cal);
        eprintln!(
            "digits + distractors, sequence {k}, no guard: {:.3} px mean (max {:.2}), lost {}, wrong {}",
            a.mean_err(),
            a.max_err_px,
            a.lost,
            a.wrong
        );
        unguarded += a.wrong;
        eprintln!(
            "digits + distractors, sequence {k}: {:.3} px mean (max {:.2}), lost {}, wrong {}",
            s.mean_err(),
            s.max_err_px,
            s.lost,
            s.wrong
        );
        near += s.wrong;
        all.samples += s.samples;
        all.sum_err_px += s.sum_err_px;
    }
    assert_eq!(near, 0, "fixes more than 2 px off, not flagged lost");
    assert!(unguarded > 0, "the sequences must test the guard");
    assert!(all.mean_err() <= 0.5, "{:.3} px", all.mean_err());
}
