//! Camera tracking speed: frames per second for 640 x 480 frames of three cars (six
//! LEDs) on one thread, against two baselines in the same run: one plain pass over the
//! frame's bytes (the least any full-frame method costs) and one HSV-bin pass over
//! every pixel (what a full-frame histogram method costs). The frames are rendered
//! before timing (noise, blur, distractors) and played forward then backward, so the
//! tracker never sees a jump. The target is >= 60 frames/s.

// The tests use the whole of it; the bench only renders sequences.
#[allow(dead_code)]
#[path = "../tests/it/vision_support.rs"]
mod vision_support;

use amrlab_engine::vision::hsv::bin_of;
use amrlab_engine::vision::{Image, Tracker, TrackerParams};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    summary();
    divan::main();
}

fn frames() -> (Vec<Image>, Vec<amrlab_engine::vision::MarkerPair>) {
    let seq = vision_support::sequence(42, 3, 60, true);
    let mut f = seq.frames.clone();
    f.extend(seq.frames.into_iter().rev());
    (f, seq.markers)
}

fn byte_pass(im: &Image) -> u64 {
    im.as_raw().iter().map(|&b| b as u64).sum()
}

fn hsv_pass(im: &Image) -> u64 {
    let mut counts = [0u64; amrlab_engine::vision::hsv::BINS];
    for px in im.as_raw().chunks_exact(3) {
        counts[bin_of([px[0], px[1], px[2]]) as usize] += 1;
    }
    counts[0]
}

/// One timed pass of each over the same frames, printed as ratios (divan's figures
/// follow for the detail).
fn summary() {
    let (frames, markers) = frames();
    let rate = |f: &mut dyn FnMut(&Image)| {
        let t = Instant::now();
        let mut n = 0;
        while t.elapsed().as_secs_f64() < 1.0 {
            for im in &frames {
                f(im);
                n += 1;
            }
        }
        n as f64 / t.elapsed().as_secs_f64()
    };
    let mut robust = Tracker::new(markers.clone(), None, TrackerParams::default()).unwrap();
    let mut seed = Tracker::new(markers, None, TrackerParams::seed()).unwrap();
    let mut t_s = 0.0;
    let r = rate(&mut |im| {
        t_s += 1.0;
        black_box(robust.track(im, t_s));
    });
    let s = rate(&mut |im| {
        t_s += 1.0;
        black_box(seed.track(im, t_s));
    });
    let b = rate(&mut |im| {
        black_box(byte_pass(im));
    });
    let h = rate(&mut |im| {
        black_box(hsv_pass(im));
    });
    eprintln!(
        "640x480, 3 cars, 1 thread: robust tracker {r:.0} frames/s, seed FPA tracker \
         {s:.0} frames/s; baselines: byte pass {b:.0} frames/s, HSV-bin pass {h:.0} frames/s; \
         robust / byte pass = {:.3}, robust / HSV pass = {:.2}",
        r / b,
        r / h
    );
}

fn bench_tracker(bencher: divan::Bencher, params: TrackerParams) {
    let (frames, markers) = frames();
    let mut t = Tracker::new(markers, None, params).unwrap();
    let mut i = 0;
    bencher.bench_local(|| {
        i += 1;
        black_box(t.track(&frames[i % frames.len()], i as f64));
    });
}

fn bench_pass(bencher: divan::Bencher, pass: fn(&Image) -> u64) {
    let (frames, _) = frames();
    let mut i = 0;
    bencher.bench_local(|| {
        i += 1;
        black_box(pass(&frames[i % frames.len()]));
    });
}

#[divan::bench]
fn robust_tracker(bencher: divan::Bencher) {
    bench_tracker(bencher, TrackerParams::default());
}

#[divan::bench]
fn seed_fpa_tracker(bencher: divan::Bencher) {
    bench_tracker(bencher, TrackerParams::seed());
}

#[divan::bench]
fn baseline_byte_pass(bencher: divan::Bencher) {
    bench_pass(bencher, byte_pass);
}

#[divan::bench]
fn baseline_hsv_pass(bencher: divan::Bencher) {
    bench_pass(bencher, hsv_pass);
}
