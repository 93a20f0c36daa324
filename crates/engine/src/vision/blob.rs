//! Colour-blob detection: an HSV threshold per named colour, then 8-connected
//! components, each with its area and centroid. The robust tracker acquires markers with
//! it at the start and re-acquires lost ones.
//!
//! Coordinates are continuous pixels: pixel (x, y) covers [x, x+1) x [y, y+1), so a
//! blob's centroid is the mean of its pixels' centres (x + 0.5, y + 0.5).

use super::colour::Colour;
use super::{Image, hsv::rgb_to_hsv};

/// A pixel rectangle [x0, x1) x [y0, y1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Rect {
    pub fn full(image: &Image) -> Rect {
        Rect {
            x0: 0,
            y0: 0,
            x1: image.width(),
            y1: image.height(),
        }
    }

    /// The square of half-side `r` around (cx, cy), cut to the image.
    pub fn around(image: &Image, cx: f64, cy: f64, r: f64) -> Rect {
        let cut = |v: f64, hi: u32| v.clamp(0.0, hi as f64) as u32;
        Rect {
            x0: cut((cx - r).floor(), image.width()),
            y0: cut((cy - r).floor(), image.height()),
            x1: cut((cx + r).ceil(), image.width()),
            y1: cut((cy + r).ceil(), image.height()),
        }
    }

    fn width(&self) -> usize {
        self.x1.saturating_sub(self.x0) as usize
    }

    fn height(&self) -> usize {
        self.y1.saturating_sub(self.y0) as usize
    }
}

/// One connected component of one colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Index into the colour list given to [`detect`].
    pub colour: usize,
    pub area: u32,
    pub cx: f64,
    pub cy: f64,
}

/// A cheap necessary condition for every chromatic colour of [`super::colour::COLOURS`]
/// (S >= 0.45, V >= 0.35) or white (V >= 0.85), so most floor pixels skip the HSV maths.
#[inline]
fn may_match(rgb: [u8; 3]) -> bool {
    let max = rgb[0].max(rgb[1]).max(rgb[2]) as u32;
    let min = rgb[0].min(rgb[1]).min(rgb[2]) as u32;
    max >= 89 && ((max - min) * 100 >= 45 * max || max >= 216)
}

/// Blobs of any of `colours` inside `region` with at least `min_area` pixels, biggest
/// first (ties: colour, then position, so the order is deterministic).
pub fn detect(image: &Image, colours: &[Colour], region: Rect, min_area: u32) -> Vec<Blob> {
    let (w, h) = (region.width(), region.height());
    // label[i] = 1 + index of the colour pixel i matches, 0 none; colours are disjoint.
    let mut label = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let rgb = image.pixel(region.x0 + x as u32, region.y0 + y as u32);
            if !may_match(rgb) {
                continue;
            }
            let (hh, s, v) = rgb_to_hsv(rgb);
            if let Some(k) = colours.iter().position(|c| c.matches_hsv(hh, s, v)) {
                label[y * w + x] = k as u8 + 1;
            }
        }
    }
    let mut blobs = Vec::new();
    let mut stack = Vec::new();
    for start in 0..label.len() {
        let l = label[start];
        if l == 0 || l == u8::MAX {
            continue;
        }
        let (mut area, mut sx, mut sy) = (0u32, 0f64, 0f64);
        label[start] = u8::MAX; // visited
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            area += 1;
            sx += x as f64;
            sy += y as f64;
            for (dx, dy) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let j = ny as usize * w + nx as usize;
                if label[j] == l {
                    label[j] = u8::MAX;
                    stack.push(j);
                }
            }
        }
        if area >= min_area {
            blobs.push(Blob {
                colour: l as usize - 1,
                area,
                cx: region.x0 as f64 + sx / area as f64 + 0.5,
                cy: region.y0 as f64 + sy / area as f64 + 0.5,
            });
        }
    }
    blobs.sort_by(|a, b| {
        b.area
            .cmp(&a.area)
            .then(a.colour.cmp(&b.colour))
            .then(a.cy.total_cmp(&b.cy))
            .then(a.cx.total_cmp(&b.cx))
    });
    blobs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(im: &mut Image, cx: f64, cy: f64, r: f64, rgb: [u8; 3]) {
        for y in 0..im.height() {
            for x in 0..im.width() {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    im.put(x, y, rgb);
                }
            }
        }
    }

    #[test]
    fn finds_each_colour_with_its_centroid() {
        let mut im = Image::new(60, 40);
        im.as_raw_mut().fill(90);
        disc(&mut im, 12.0, 10.0, 3.0, [240, 20, 20]);
        disc(&mut im, 40.3, 25.7, 4.0, [20, 240, 40]);
        disc(&mut im, 50.0, 8.0, 1.0, [240, 20, 20]); // small: below min_area
        let cs = [
            Colour::by_name("red").unwrap(),
            Colour::by_name("green").unwrap(),
        ];
        let blobs = detect(&im, &cs, Rect::full(&im), 6);
        assert_eq!(blobs.len(), 2, "{blobs:?}");
        assert_eq!(blobs[0].colour, 1);
        assert!((blobs[0].cx - 40.3).abs() < 0.3 && (blobs[0].cy - 25.7).abs() < 0.3);
        assert_eq!(blobs[1].colour, 0);
        assert!((blobs[1].cx - 12.0).abs() < 0.2 && (blobs[1].cy - 10.0).abs() < 0.2);
    }

    #[test]
    fn region_limits_the_search_and_keeps_image_coordinates() {
        let mut im = Image::new(60, 40);
        disc(&mut im, 12.0, 10.0, 3.0, [240, 20, 20]);
        disc(&mut im, 45.0, 30.0, 3.0, [240, 20, 20]);
        let cs = [Colour::by_name("red").unwrap()];
        let r = Rect::around(&im, 44.0, 29.0, 8.0);
        let blobs = detect(&im, &cs, r, 1);
        assert_eq!(blobs.len(), 1);
        assert!((blobs[0].cx - 45.0).abs() < 0.2 && (blobs[0].cy - 30.0).abs() < 0.2);
        // A rectangle off the image is empty, not a panic.
        assert!(detect(&im, &cs, Rect::around(&im, -50.0, -50.0, 5.0), 1).is_empty());
    }

    #[test]
    fn the_cheap_gate_never_rejects_a_matching_pixel() {
        for r in (0..=255).step_by(5) {
            for g in (0..=255).step_by(5) {
                for b in (0..=255).step_by(5) {
                    let p = [r as u8, g as u8, b as u8];
                    if super::super::colour::COLOURS.iter().any(|c| c.matches(p)) {
                        assert!(may_match(p), "{p:?}");
                    }
                }
            }
        }
    }
}
