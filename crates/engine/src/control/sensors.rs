//! Virtual sensors over the "final image" (seed sec. 4.4, Eq. 8-9 and 13-14).
//!
//! The planned cells are scaled back to the image (`px_per_cell` pixels a cell, default 10)
//! and drawn as a polyline through the cell centres, `line_width_px` wide: a pixel is on
//! the line when its centre lies within half the width of a segment. A sensor detects when
//! the pixel under it carries the bits it looks for ([`PATH`], or [`MARKER`] for the end
//! lines of a dynamic obstacle's path).
//!
//! AMR ring (CHOICE, docs/algorithms.md): 24 sensors on a circle of radius `ring_radius_px`
//! around the robot's centre, 15 degrees apart, sensor 12 straight ahead and the numbers
//! growing clockwise (to the robot's right), so sensor n sits at (n - 12) x 15 degrees from
//! the heading: sensor 1 behind on the left (-165), sensor 24 straight behind (+180).
//! Eq. 8 then equals the angular distance from straight ahead in 15-degree steps.
//!
//! Obstacle line (SEED): 6 sensors in a row across the robot's front, numbered 1..6 from
//! the left, `line_spacing_px` apart, `line_front_px` ahead of the centre.

use crate::grid::Cell;
use crate::robot::Pose;

/// Raster bit of a planned path (the black line, or an obstacle's red line).
pub const PATH: u8 = 1;
/// Raster bit of an end marker of a dynamic obstacle's path (the green lines).
pub const MARKER: u8 = 2;

/// Number of AMR sensors and the number of the one straight ahead.
pub const RING_SENSORS: usize = 24;
pub const RING_AHEAD: u8 = 12;
/// Angle between neighbouring ring sensors, rad (15 degrees).
pub const RING_STEP_RAD: f64 = std::f64::consts::PI / 12.0;
/// Number of obstacle sensors.
pub const LINE_SENSORS: usize = 6;

/// The final image: one byte of bits per pixel, row-major, (0, 0) the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    width: usize,
    height: usize,
    px_per_cell: f64,
    px_per_m: f64,
    data: Vec<u8>,
}

/// What the sensors read: the bits of the pixel that holds an image point (0 off the
/// image), and the image's scale.
pub trait Image {
    fn px_per_m(&self) -> f64;
    fn at_px(&self, x: f64, y: f64) -> u8;
}

impl Image for Raster {
    fn px_per_m(&self) -> f64 {
        self.px_per_m
    }
    fn at_px(&self, x: f64, y: f64) -> u8 {
        Raster::at_px(self, x, y)
    }
}

/// The pixel size of the image of a `grid_width` x `grid_height` grid.
pub(crate) fn image_size(
    grid_width: usize,
    grid_height: usize,
    px_per_cell: f64,
) -> (usize, usize) {
    (
        (grid_width as f64 * px_per_cell).ceil() as usize,
        (grid_height as f64 * px_per_cell).ceil() as usize,
    )
}

impl Raster {
    /// An empty image for a `grid_width` x `grid_height` grid of `cell_size_m` cells.
    pub fn new(grid_width: usize, grid_height: usize, px_per_cell: f64, cell_size_m: f64) -> Self {
        let (width, height) = image_size(grid_width, grid_height, px_per_cell);
        Raster {
            width,
            height,
            px_per_cell,
            px_per_m: px_per_cell / cell_size_m,
            data: vec![0; width * height],
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Pixels per metre of the world.
    pub fn px_per_m(&self) -> f64 {
        self.px_per_m
    }

    /// The centre of a cell in image pixels.
    pub fn cell_centre_px(&self, c: Cell) -> (f64, f64) {
        (
            (f64::from(c.x) + 0.5) * self.px_per_cell,
            (f64::from(c.y) + 0.5) * self.px_per_cell,
        )
    }

    /// The bits of the pixel containing image point (x, y); 0 off the image.
    pub fn at_px(&self, x: f64, y: f64) -> u8 {
        if !(x >= 0.0 && y >= 0.0) {
            return 0;
        }
        let (i, j) = (x as usize, y as usize);
        if i >= self.width || j >= self.height {
            return 0;
        }
        self.data[j * self.width + i]
    }

    /// Count of pixels carrying any of `bits` (tests, checks).
    pub fn count(&self, bits: u8) -> usize {
        self.data.iter().filter(|&&v| v & bits != 0).count()
    }

    /// Draw segment a-b (image pixels), `width_px` wide, setting `bits`.
    pub fn draw_segment(&mut self, a: (f64, f64), b: (f64, f64), width_px: f64, bits: u8) {
        self.stroke(a, b, width_px, bits, true);
    }

    /// Set (`set`) or clear `bits` on the pixels of segment a-b, `width_px` wide.
    fn stroke(&mut self, a: (f64, f64), b: (f64, f64), width_px: f64, bits: u8, set: bool) {
        let half = 0.5 * width_px;
        let x0 = (a.0.min(b.0) - half).floor().max(0.0) as usize;
        let y0 = (a.1.min(b.1) - half).floor().max(0.0) as usize;
        let x1 = ((a.0.max(b.0) + half).ceil().max(0.0) as usize).min(self.width);
        let y1 = ((a.1.max(b.1) + half).ceil().max(0.0) as usize).min(self.height);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        for j in y0..y1 {
            // Only the pixels of this row near the segment: the part of it within a pixel
            // more than half the width of the row's centre line, widened by as much. A
            // superset of the pixels the exact test below accepts, so a long diagonal costs
            // its length, not its bounding box.
            let py = j as f64 + 0.5;
            let reach = half + 1.0;
            let (t0, t1) = if dy.abs() > 1e-9 {
                let (ta, tb) = ((py - reach - a.1) / dy, (py + reach - a.1) / dy);
                (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
            } else {
                (0.0, 1.0)
            };
            if t0 > t1 {
                continue;
            }
            let (xa, xb) = (a.0 + t0 * dx, a.0 + t1 * dx);
            let lo = (xa.min(xb) - reach).floor().max(x0 as f64) as usize;
            let hi = ((xa.max(xb) + reach).ceil().max(0.0) as usize).min(x1);
            for i in lo..hi {
                if covers(a, (dx, dy), len2, half, (i as f64 + 0.5, py)) {
                    let px = &mut self.data[j * self.width + i];
                    *px = if set { *px | bits } else { *px & !bits };
                }
            }
        }
    }

    /// Draw a polyline through image points.
    pub fn draw_polyline(&mut self, points: &[(f64, f64)], width_px: f64, bits: u8) {
        self.stroke_polyline(points, width_px, bits, true);
    }

    /// Clear `bits` where [`Self::draw_polyline`] set them for the same points: redrawing a
    /// route costs its length, not the image's size.
    pub fn erase_polyline(&mut self, points: &[(f64, f64)], width_px: f64, bits: u8) {
        self.stroke_polyline(points, width_px, bits, false);
    }

    fn stroke_polyline(&mut self, points: &[(f64, f64)], width_px: f64, bits: u8, set: bool) {
        match points {
            [] => {}
            [p] => self.stroke(*p, *p, width_px, bits, set),
            _ => {
                for w in points.windows(2) {
                    self.stroke(w[0], w[1], width_px, bits, set);
                }
            }
        }
    }

    /// The image points of a route line: `points` (image pixels) extended past the last
    /// one by `extend_px` along the last segment (see [`Self::for_path`]).
    pub fn extended(points: &[(f64, f64)], extend_px: f64) -> Vec<(f64, f64)> {
        let mut pts = points.to_vec();
        if let (Some(dir), Some(&last)) = (end_direction(&pts), pts.last())
            && extend_px > 0.0
        {
            pts.push((last.0 + dir.0 * extend_px, last.1 + dir.1 * extend_px));
        }
        pts
    }

    /// The AMR's final image: the planned cells as a polyline, extended past the last cell
    /// by `extend_px` along the last segment (so the ring still sees a line ahead while the
    /// robot enters the target area; see `control::follow`).
    pub fn for_path(
        grid_width: usize,
        grid_height: usize,
        px_per_cell: f64,
        cell_size_m: f64,
        path: &[Cell],
        line_width_px: f64,
        extend_px: f64,
    ) -> Raster {
        let mut r = Raster::new(grid_width, grid_height, px_per_cell, cell_size_m);
        let pts: Vec<(f64, f64)> = path.iter().map(|&c| r.cell_centre_px(c)).collect();
        r.draw_polyline(&Raster::extended(&pts, extend_px), line_width_px, PATH);
        r
    }

    /// A dynamic obstacle's final image: its patrol line ([`PATH`]) with an end marker
    /// ([`MARKER`]) across each end, perpendicular to the end segment, `2 marker_half_px`
    /// long, from `line_width_px / 2` before the end to `marker_depth_px` beyond it. The
    /// depth is what a sensor row moving up to that far a tick cannot jump over (CHOICE:
    /// a thin marker is missed by a fast patrol, which then drives off its line).
    #[allow(clippy::too_many_arguments)]
    pub fn for_patrol(
        grid_width: usize,
        grid_height: usize,
        px_per_cell: f64,
        cell_size_m: f64,
        line: &[Cell],
        line_width_px: f64,
        marker_half_px: f64,
        marker_depth_px: f64,
    ) -> Raster {
        let mut r = Raster::new(grid_width, grid_height, px_per_cell, cell_size_m);
        let pts: Vec<(f64, f64)> = line.iter().map(|&c| r.cell_centre_px(c)).collect();
        r.draw_polyline(&pts, line_width_px, PATH);
        let rev: Vec<(f64, f64)> = pts.iter().rev().copied().collect();
        let back = 0.5 * line_width_px;
        let depth = marker_depth_px.max(0.0);
        for p in [&pts, &rev] {
            if let (Some(d), Some(&end)) = (end_direction(p), p.last()) {
                let n = (-d.1 * marker_half_px, d.0 * marker_half_px);
                // A filled band, one pixel-wide stroke per pixel of its depth.
                let steps = (back + depth).ceil().max(1.0) as usize;
                for k in 0..=steps {
                    let off = -back + (back + depth) * k as f64 / steps as f64;
                    let c = (end.0 + d.0 * off, end.1 + d.1 * off);
                    r.draw_segment((c.0 - n.0, c.1 - n.1), (c.0 + n.0, c.1 + n.1), 1.5, MARKER);
                }
            }
        }
        r
    }
}

/// Whether pixel centre `p` lies within `half` of the segment from `a` along `d` (`len2` =
/// its squared length): the one test of which pixels a stroke covers.
pub(crate) fn covers(a: (f64, f64), d: (f64, f64), len2: f64, half: f64, p: (f64, f64)) -> bool {
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * d.0 + (p.1 - a.1) * d.1) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a.0 + t * d.0 - p.0, a.1 + t * d.1 - p.1);
    qx * qx + qy * qy <= half * half
}

/// Unit direction of the last non-degenerate segment of a polyline.
fn end_direction(pts: &[(f64, f64)]) -> Option<(f64, f64)> {
    let last = *pts.last()?;
    pts.iter().rev().skip(1).find_map(|p| {
        let (dx, dy) = (last.0 - p.0, last.1 - p.1);
        let l = (dx * dx + dy * dy).sqrt();
        (l > 1e-9).then(|| (dx / l, dy / l))
    })
}

/// Image position of a robot's centre and its forward and right unit vectors.
fn frame<I: Image + ?Sized>(raster: &I, pose: Pose) -> ((f64, f64), (f64, f64), (f64, f64)) {
    let c = (pose.x_m * raster.px_per_m(), pose.y_m * raster.px_per_m());
    let (s, co) = pose.heading_rad.sin_cos();
    (c, (co, s), (-s, co))
}

/// The AMR's 24 ring detections; index n - 1 is sensor n.
pub fn read_ring<I: Image + ?Sized>(
    raster: &I,
    pose: Pose,
    radius_px: f64,
    bits: u8,
) -> [bool; RING_SENSORS] {
    let (c, _, _) = frame(raster, pose);
    let mut det = [false; RING_SENSORS];
    for (k, d) in det.iter_mut().enumerate() {
        *d = ring_sensor(raster, c, pose.heading_rad, radius_px, k, bits);
    }
    det
}

/// Whether ring sensor `k + 1` of a robot centred at `c` (image px) detects.
fn ring_sensor<I: Image + ?Sized>(
    raster: &I,
    c: (f64, f64),
    heading: f64,
    radius_px: f64,
    k: usize,
    bits: u8,
) -> bool {
    let a = heading + (k as f64 + 1.0 - f64::from(RING_AHEAD)) * RING_STEP_RAD;
    let (s, co) = a.sin_cos();
    raster.at_px(c.0 + radius_px * co, c.1 + radius_px * s) & bits != 0
}

/// The ring's sensors (index n - 1 for sensor n) in the order [`ring_select`] ranks them
/// when they detect: by Eq. 8 value (the one ahead first, then its neighbours outward),
/// the lower number first on a tie, sensor 24 (value 12) last.
const RING_RANK: [usize; RING_SENSORS] = [
    11, 10, 12, 9, 13, 8, 14, 7, 15, 6, 16, 5, 17, 4, 18, 3, 19, 2, 20, 1, 21, 0, 22, 23,
];

/// Eq. 9 read off the ring: `ring_error(&read_ring(..))` to the bit, the sensors looked
/// at in [`RING_RANK`] order up to the first that detects (on the line that is the one
/// ahead or a neighbour: a few look-ups, not 24).
pub fn read_ring_error<I: Image + ?Sized>(
    raster: &I,
    pose: Pose,
    radius_px: f64,
    bits: u8,
) -> Option<f64> {
    let (c, _, _) = frame(raster, pose);
    RING_RANK
        .iter()
        .find(|&&k| ring_sensor(raster, c, pose.heading_rad, radius_px, k, bits))
        .map(|&k| (k as f64 + 1.0) - f64::from(RING_AHEAD))
}

/// Eq. 8: sensor value = |detection x number - 12| for each ring sensor.
pub fn ring_values(det: &[bool; RING_SENSORS]) -> [u8; RING_SENSORS] {
    let mut v = [0; RING_SENSORS];
    for (k, (out, &d)) in v.iter_mut().zip(det).enumerate() {
        *out = (i32::from(d) * (k as i32 + 1) - i32::from(RING_AHEAD)).unsigned_abs() as u8;
    }
    v
}

/// The selected ring sensor: the lowest Eq. 8 value. Ties (CHOICE): a detecting sensor
/// wins over a silent one (only sensor 24 detecting ties with silence at 12), then the
/// lower number (MATLAB `min` order; so 11 beats 13). `None` when no sensor detects.
pub fn ring_select(det: &[bool; RING_SENSORS]) -> Option<u8> {
    if !det.iter().any(|&d| d) {
        return None;
    }
    let vals = ring_values(det);
    (0..RING_SENSORS)
        .min_by_key(|&k| (vals[k], !det[k], k))
        .map(|k| k as u8 + 1)
}

/// Eq. 9: error = selected number - 12 (-11..=12, positive = the path is to the right).
/// `None` when no sensor detects.
pub fn ring_error(det: &[bool; RING_SENSORS]) -> Option<f64> {
    ring_select(det).map(|n| f64::from(n) - f64::from(RING_AHEAD))
}

/// An obstacle's 6 line detections; index i - 1 is sensor i (1 = leftmost).
pub fn read_line(
    raster: &Raster,
    pose: Pose,
    front_px: f64,
    spacing_px: f64,
    bits: u8,
) -> [bool; LINE_SENSORS] {
    let (c, f, r) = frame(raster, pose);
    let mut det = [false; LINE_SENSORS];
    for (k, d) in det.iter_mut().enumerate() {
        let lat = (k as f64 + 1.0 - 3.5) * spacing_px;
        let x = c.0 + front_px * f.0 + lat * r.0;
        let y = c.1 + front_px * f.1 + lat * r.1;
        *d = raster.at_px(x, y) & bits != 0;
    }
    det
}

/// Eq. 13: sensor value = detection x number.
pub fn line_values(det: &[bool; LINE_SENSORS]) -> [u8; LINE_SENSORS] {
    let mut v = [0; LINE_SENSORS];
    for (k, (out, &d)) in v.iter_mut().zip(det).enumerate() {
        *out = u8::from(d) * (k as u8 + 1);
    }
    v
}

/// Eq. 14: error = total value / total detection - 3.5 (positive = the line is to the
/// right). `None` when nothing detects (0 / 0).
pub fn line_error(det: &[bool; LINE_SENSORS]) -> Option<f64> {
    let total: u32 = line_values(det).iter().map(|&v| u32::from(v)).sum();
    let n = det.iter().filter(|&&d| d).count();
    (n > 0).then(|| f64::from(total) / n as f64 - 3.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(on: &[u8]) -> [bool; RING_SENSORS] {
        let mut d = [false; RING_SENSORS];
        for &n in on {
            d[n as usize - 1] = true;
        }
        d
    }

    /// A stroke sets exactly the pixels of its bounding box that the exact test accepts
    /// (the row ranges skip only pixels it would refuse), for segments of every direction,
    /// length and width, partly off the image, and points.
    #[test]
    fn strokes_cover_what_the_exact_test_accepts() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..400 {
            let mut r = Raster::new(12, 9, 10.0, 0.05);
            let mut p = || {
                (
                    rng.random_range(-20.0..140.0),
                    rng.random_range(-20.0..110.0),
                )
            };
            let (a, mut b) = (p(), p());
            match case % 4 {
                0 => b = a,
                1 => b.1 = a.1,
                2 => b.0 = a.0 + 1e-10,
                _ => {}
            }
            let width = [0.5, 1.0, 1.5, 4.0, 9.0][case % 5];
            r.draw_segment(a, b, width, PATH);
            let (d, half) = ((b.0 - a.0, b.1 - a.1), 0.5 * width);
            let len2 = d.0 * d.0 + d.1 * d.1;
            for j in 0..r.height() {
                for i in 0..r.width() {
                    let c = (i as f64 + 0.5, j as f64 + 0.5);
                    let want = covers(a, d, len2, half, c);
                    assert_eq!(r.at_px(c.0, c.1) == PATH, want, "case {case} pixel {i},{j}");
                }
            }
        }
    }

    /// Reading the ring in rank order up to the first detection gives Eq. 9 of all 24
    /// readings, on and off a route of every direction (the test fails if the ranking is
    /// wrong for any sensor that ever decides).
    #[test]
    fn ranked_ring_reading_is_eq_9_of_the_whole_ring() {
        use rand::{RngExt, SeedableRng};
        let path = [
            Cell::new(2, 2),
            Cell::new(8, 2),
            Cell::new(8, 7),
            Cell::new(3, 5),
            Cell::new(3, 8),
        ];
        let r = Raster::for_path(12, 10, 10.0, 0.05, &path, 4.0, 10.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut decided = [0u32; RING_SENSORS + 1];
        for _ in 0..20_000 {
            let pose = Pose {
                x_m: rng.random_range(0.0..0.6),
                y_m: rng.random_range(0.0..0.5),
                heading_rad: rng.random_range(-4.0..4.0),
            };
            let want = ring_error(&read_ring(&r, pose, 10.0, PATH));
            assert_eq!(read_ring_error(&r, pose, 10.0, PATH), want, "{pose:?}");
            decided[want.map_or(0, |e| (e + 12.0) as usize)] += 1;
        }
        assert!(
            decided.iter().all(|&n| n > 0),
            "every outcome seen: {decided:?}"
        );
    }

    #[test]
    fn eq_8_9_hand_patterns() {
        // Straight line through the robot: sensors 12 (ahead) and 24 (behind).
        let d = ring(&[12, 24]);
        let v = ring_values(&d);
        assert_eq!(v[11], 0);
        assert_eq!(v[23], 12);
        assert_eq!(v[0], 12, "a silent sensor reads 12");
        assert_eq!(ring_error(&d), Some(0.0));
        // Path bending right: 14 and 15 ahead-right, 24 behind -> |14-12| = 2 wins.
        let d = ring(&[14, 15, 24]);
        assert_eq!(&ring_values(&d)[13..15], &[2, 3]);
        assert_eq!(ring_select(&d), Some(14));
        assert_eq!(ring_error(&d), Some(2.0));
        // Left: 9 and 1 -> 9 (value 3) wins, error -3.
        assert_eq!(ring_error(&ring(&[1, 9])), Some(-3.0));
        // Tie 11 vs 13 (both value 1): the lower number.
        assert_eq!(ring_error(&ring(&[11, 13])), Some(-1.0));
        // Only behind: sensor 24 ties with silence at 12 but is detected -> error 12.
        assert_eq!(ring_error(&ring(&[24])), Some(12.0));
        // Behind-left 1 (value 11) beats 24 (value 12).
        assert_eq!(ring_error(&ring(&[1, 24])), Some(-11.0));
        assert_eq!(ring_error(&ring(&[])), None);
    }

    #[test]
    fn eq_13_14_hand_patterns() {
        let line = |on: &[u8]| {
            let mut d = [false; LINE_SENSORS];
            for &n in on {
                d[n as usize - 1] = true;
            }
            d
        };
        assert_eq!(line_values(&line(&[3, 4])), [0, 0, 3, 4, 0, 0]);
        assert_eq!(line_error(&line(&[3, 4])), Some(0.0));
        assert_eq!(line_error(&line(&[5, 6])), Some(2.0));
        assert_eq!(line_error(&line(&[1])), Some(-2.5));
        assert_eq!(line_error(&line(&[2, 3, 4])), Some(-0.5));
        assert_eq!(line_error(&line(&[])), None);
    }

    #[test]
    fn ring_reads_a_straight_path() {
        // Path along row 5 of a 20x10 grid (10 px cells, 0.05 m), robot on it facing east.
        let path: Vec<Cell> = (2..15).map(|x| Cell::new(x, 5)).collect();
        let r = Raster::for_path(20, 10, 10.0, 0.05, &path, 4.0, 0.0);
        assert_eq!(r.width(), 200);
        let pose = Pose {
            x_m: 0.325,
            y_m: 0.275,
            heading_rad: 0.0,
        };
        let d = read_ring(&r, pose, 10.0, PATH);
        let on: Vec<usize> = (0..24).filter(|&k| d[k]).map(|k| k + 1).collect();
        assert_eq!(on, vec![12, 24]);
        assert_eq!(ring_error(&d), Some(0.0));
        // Facing north (heading -90 deg) the path is on the robot's right (13..) and left.
        let north = Pose {
            heading_rad: -std::f64::consts::FRAC_PI_2,
            ..pose
        };
        let d = read_ring(&r, north, 10.0, PATH);
        let on: Vec<usize> = (0..24).filter(|&k| d[k]).map(|k| k + 1).collect();
        assert_eq!(on, vec![6, 18]);
        assert_eq!(
            ring_error(&d),
            Some(-6.0),
            "ties 6 vs 18 go to the lower number"
        );
    }

    #[test]
    fn line_reads_offsets() {
        let path: Vec<Cell> = (2..15).map(|x| Cell::new(x, 5)).collect();
        let r = Raster::for_patrol(20, 10, 10.0, 0.05, &path, 4.0, 10.0, 10.0);
        // On the line facing east: sensors 3 and 4 (lateral -1, +1 px) see it.
        let pose = Pose {
            x_m: 0.325,
            y_m: 0.275,
            heading_rad: 0.0,
        };
        let d = read_line(&r, pose, 8.0, 2.0, PATH);
        assert_eq!(d, [false, false, true, true, false, false]);
        // Robot 4 px above the line (to its left): the line is on its right.
        let up = Pose {
            y_m: 0.275 - 4.0 / 200.0,
            ..pose
        };
        let d = read_line(&r, up, 8.0, 2.0, PATH);
        assert_eq!(line_error(&d), Some(2.0), "{d:?}");
        // The markers cross both ends: at the far end (cell 14 centre = 145 px).
        assert_eq!(r.at_px(145.5, 55.5) & MARKER, MARKER);
        assert_eq!(r.at_px(145.5, 47.5) & MARKER, MARKER);
        assert_eq!(r.at_px(25.5, 62.5) & MARKER, MARKER);
        assert_eq!(r.at_px(80.5, 55.5) & MARKER, 0);
    }
}
