//! A route's line as the ring sensors see it: the pixels [`Raster::draw_polyline`] would
//! set on an empty image, worked out where the sensors look instead of drawn. The ring
//! reads a few pixels a tick, and the route changes at every new decision: drawing and
//! erasing it cost more than all the reads (and an image a byte a pixel per execution).

#[cfg(doc)]
use super::sensors::Raster;
use super::sensors::{Image, PATH, covers, image_size};

/// See the module docs.
#[derive(Debug, Clone)]
pub struct LineImage {
    width: usize,
    height: usize,
    px_per_m: f64,
    half_width_px: f64,
    /// The line, image px.
    points: Vec<(f64, f64)>,
}

impl LineImage {
    /// No line yet, on the image of a `grid_width` x `grid_height` grid of `cell_size_m`
    /// cells at `px_per_cell` ([`Raster::new`]'s), lines `line_width_px` wide.
    pub fn new(
        grid_width: usize,
        grid_height: usize,
        px_per_cell: f64,
        cell_size_m: f64,
        line_width_px: f64,
    ) -> Self {
        let (width, height) = image_size(grid_width, grid_height, px_per_cell);
        LineImage {
            width,
            height,
            px_per_m: px_per_cell / cell_size_m,
            half_width_px: 0.5 * line_width_px,
            points: Vec::new(),
        }
    }

    /// Show the polyline through `points` (image px) instead.
    pub fn set(&mut self, points: Vec<(f64, f64)>) {
        self.points = points;
    }

    /// Pixels per metre of the world.
    pub fn px_per_m(&self) -> f64 {
        self.px_per_m
    }

    /// Whether a stroke from `a` to `b` sets the pixel centred at `c` (as
    /// [`Raster::draw_segment`] decides it), looked at only near the segment.
    fn stroke_covers(&self, a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> bool {
        // Farther from the segment's box than half the width, with a margin far above
        // rounding: the exact test would refuse it.
        let reach = self.half_width_px + 1e-3;
        if c.0 < a.0.min(b.0) - reach
            || c.0 > a.0.max(b.0) + reach
            || c.1 < a.1.min(b.1) - reach
            || c.1 > a.1.max(b.1) + reach
        {
            return false;
        }
        let d = (b.0 - a.0, b.1 - a.1);
        covers(a, d, d.0 * d.0 + d.1 * d.1, self.half_width_px, c)
    }
}

impl Image for LineImage {
    fn px_per_m(&self) -> f64 {
        self.px_per_m
    }

    fn at_px(&self, x: f64, y: f64) -> u8 {
        if !(x >= 0.0 && y >= 0.0) {
            return 0;
        }
        let (i, j) = (x as usize, y as usize);
        if i >= self.width || j >= self.height {
            return 0;
        }
        let c = (i as f64 + 0.5, j as f64 + 0.5);
        let on = match self.points.as_slice() {
            [] => false,
            [p] => self.stroke_covers(*p, *p, c),
            pts => pts.windows(2).any(|w| self.stroke_covers(w[0], w[1], c)),
        };
        if on { PATH } else { 0 }
    }
}

#[cfg(test)]
mod tests {
    use super::super::sensors::Raster;
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Every pixel reads as on the drawn image, for polylines of every shape (points,
    /// segments, long and short, partly off the image) and widths, after several lines
    /// in turn (a raster erased and redrawn each time).
    #[test]
    fn reads_as_the_drawn_image() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        for case in 0..200 {
            let width = [0.5, 1.0, 1.5, 4.0, 9.0][case % 5];
            let mut raster = Raster::new(12, 9, 10.0, 0.05);
            let mut image = LineImage::new(12, 9, 10.0, 0.05, width);
            let mut drawn: Vec<(f64, f64)> = Vec::new();
            for _ in 0..3 {
                let n = rng.random_range(1..7);
                let mut pts: Vec<(f64, f64)> = (0..n)
                    .map(|_| {
                        (
                            rng.random_range(-20.0..140.0),
                            rng.random_range(-20.0..110.0),
                        )
                    })
                    .collect();
                if case % 3 == 0 {
                    // A route's: cell centres of 10 px cells.
                    for p in &mut pts {
                        *p = (
                            (p.0 / 10.0).round() * 10.0 + 5.0,
                            (p.1 / 10.0).round() * 10.0 + 5.0,
                        );
                    }
                }
                raster.erase_polyline(&drawn, width, PATH);
                raster.draw_polyline(&pts, width, PATH);
                image.set(pts.clone());
                drawn = pts;
                for j in 0..raster.height() {
                    for i in 0..raster.width() {
                        let (x, y) = (i as f64 + 0.3, j as f64 + 0.9);
                        assert_eq!(
                            Image::at_px(&image, x, y),
                            raster.at_px(x, y),
                            "case {case} pixel {i},{j}"
                        );
                    }
                }
                for (x, y) in [(-0.5, 3.0), (3.0, -0.1), (1e9, 2.0), (f64::NAN, 1.0)] {
                    assert_eq!(Image::at_px(&image, x, y), 0);
                }
            }
        }
    }
}
