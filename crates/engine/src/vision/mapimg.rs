//! A grid map from a photo of the empty arena (seed sec. 4.2: the image is straightened,
//! rotated and cropped to the game field, the obstacles are pinpointed, enlarged by about
//! the robot's size, and the result reduced to 37 x 29 cells).
//!
//! Here the camera's calibration (its lens, so distortion bends no cell) or the four
//! corners alone (a homography from cells to pixels) do the straightening, rotation and
//! cropping, and a rule replaces the manual pinpointing. CHOICE, the rule: each
//! cell is sampled on an n x n lattice of points; a sample is dark when its value
//! (max of R, G, B) is below `dark_ratio` x the 90th percentile of all samples' values
//! (the lit floor, so uneven light moves both together); a cell is an obstacle when at
//! least `min_dark` of its samples are dark. The enlargement is the grid's own
//! [`Grid::inflated`].

use super::calib::{Calibration, Homography};
use super::{Image, VisionError};
use crate::grid::{Cell, Grid};

/// How a photo becomes a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFromImage {
    /// Cells across and down (the seed's 37 x 29).
    pub width: usize,
    pub height: usize,
    /// A sample is dark below this fraction of the floor's brightness. Default 0.5.
    pub dark_ratio: f64,
    /// A cell is blocked when this fraction of its samples is dark. Default 0.5.
    pub min_dark: f64,
    /// Samples per cell side. Default 5.
    pub samples: u32,
    /// Obstacle enlargement, cells (Chebyshev). Default 0.
    pub inflate: usize,
}

impl MapFromImage {
    pub fn new(width: usize, height: usize) -> MapFromImage {
        MapFromImage {
            width,
            height,
            dark_ratio: 0.5,
            min_dark: 0.5,
            samples: 5,
            inflate: 0,
        }
    }
}

/// `WxH`, e.g. `37x29`, each side in 1..=`max`; `what` names the flag and unit in the
/// error.
pub fn parse_size(s: &str, max: usize, what: &str) -> Result<(usize, usize), VisionError> {
    let bad = || {
        VisionError::Invalid(format!(
            "{what}: expected WIDTHxHEIGHT, each 1..={max} (like 37x29), found `{s}`"
        ))
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: usize = w.trim().parse().map_err(|_| bad())?;
    let h: usize = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(bad());
    }
    Ok((w, h))
}

/// The grid the photo shows between `corners` (pixels, clockwise from the map's
/// top-left), by the rule of the module doc.
pub fn map_from_image(
    image: &Image,
    corners: [(f64, f64); 4],
    p: &MapFromImage,
) -> Result<Grid, VisionError> {
    let (w, h) = (p.width as f64, p.height as f64);
    let cells = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)];
    let to_px = Homography::dlt(&cells, &corners)?;
    sample_cells(image, &|c| to_px.apply(c), p, "--corners")
}

/// The grid the photo shows through the calibrated camera `cal`: each cell's samples are
/// looked up through its lens on the floor, so a distorted edge stays where it is.
pub fn map_from_calibration(
    image: &Image,
    cal: &Calibration,
    p: &MapFromImage,
) -> Result<Grid, VisionError> {
    if (image.width(), image.height()) != (cal.image_width, cal.image_height) {
        return Err(VisionError::Invalid(format!(
            "the photo is {}x{} but the calibration is of a {}x{} camera",
            image.width(),
            image.height(),
            cal.image_width,
            cal.image_height
        )));
    }
    let (sx, sy) = (cal.width_m / p.width as f64, cal.height_m / p.height as f64);
    sample_cells(
        image,
        &|c| cal.to_pixels((c.0 * sx, c.1 * sy)),
        p,
        "the calibration",
    )
}

/// The rule of the module doc, with `to_px` sending (column, row) in cells to pixels.
fn sample_cells(
    image: &Image,
    to_px: &dyn Fn((f64, f64)) -> Option<(f64, f64)>,
    p: &MapFromImage,
    check: &str,
) -> Result<Grid, VisionError> {
    let n = p.samples.max(1) as usize;
    let mut values = Vec::with_capacity(p.width * p.height * n * n);
    for cy in 0..p.height {
        for cx in 0..p.width {
            for j in 0..n {
                for i in 0..n {
                    let u = cx as f64 + (i as f64 + 0.5) / n as f64;
                    let v = cy as f64 + (j as f64 + 0.5) / n as f64;
                    let value = to_px((u, v))
                        .filter(|q| {
                            q.0 >= 0.0
                                && q.1 >= 0.0
                                && q.0 < image.width() as f64
                                && q.1 < image.height() as f64
                        })
                        .map(|q| {
                            *image
                                .pixel(q.0 as u32, q.1 as u32)
                                .iter()
                                .max()
                                .unwrap_or(&0)
                        });
                    match value {
                        Some(v) => values.push(v),
                        None => {
                            return Err(VisionError::Invalid(format!(
                                "cell ({cx}, {cy}) lies outside the {}x{} image: check {check}",
                                image.width(),
                                image.height()
                            )));
                        }
                    }
                }
            }
        }
    }
    let mut sorted = values.clone();
    sorted.sort_unstable();
    let floor = sorted[(sorted.len() - 1) * 9 / 10] as f64;
    let limit = p.dark_ratio * floor;
    let mut grid = Grid::new(p.width, p.height);
    for (k, cell) in values.chunks(n * n).enumerate() {
        let dark = cell.iter().filter(|&&v| (v as f64) < limit).count();
        if dark as f64 >= p.min_dark * (n * n) as f64 {
            grid.set_blocked(Cell::new((k % p.width) as i32, (k / p.width) as i32), true);
        }
    }
    Ok(grid.inflated(p.inflate))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 x 80 photo of a 5 x 4 map, axis-aligned at 20 px a cell, cell (1, 2) dark.
    fn photo() -> Image {
        Image::from_fn(100, 80, |x, y| {
            // Light falls off to the right, to 60 % at the far edge.
            let v = (200.0 * (1.0 - 0.4 * x as f64 / 100.0)) as u8;
            if x / 20 == 1 && y / 20 == 2 {
                [30, 30, 35]
            } else {
                [v, v, v - 10]
            }
        })
    }

    const CORNERS: [(f64, f64); 4] = [(0.0, 0.0), (100.0, 0.0), (100.0, 80.0), (0.0, 80.0)];

    #[test]
    fn dark_cells_become_obstacles_under_uneven_light() {
        let g = map_from_image(&photo(), CORNERS, &MapFromImage::new(5, 4)).unwrap();
        let blocked: Vec<Cell> = (0..g.len())
            .map(|i| g.cell(i))
            .filter(|c| g.is_blocked(*c))
            .collect();
        assert_eq!(blocked, vec![Cell::new(1, 2)]);
        let p = MapFromImage {
            inflate: 1,
            ..MapFromImage::new(5, 4)
        };
        let g = map_from_image(&photo(), CORNERS, &p).unwrap();
        assert_eq!(g.free_count(), 20 - 9);
    }

    #[test]
    fn a_rotated_corner_order_rotates_the_map() {
        // Starting at the image's top-right makes that the map's top-left: the photo
        // turned a quarter, 4 x 5 cells.
        let c = [CORNERS[1], CORNERS[2], CORNERS[3], CORNERS[0]];
        let g = map_from_image(&photo(), c, &MapFromImage::new(4, 5)).unwrap();
        assert!(g.is_blocked(Cell::new(2, 3)) && g.free_count() == 19);
    }

    #[test]
    fn corners_off_the_image_and_bad_sizes_are_errors() {
        let c = [(0.0, 0.0), (150.0, 0.0), (150.0, 80.0), (0.0, 80.0)];
        let e = map_from_image(&photo(), c, &MapFromImage::new(5, 4)).unwrap_err();
        assert!(e.to_string().contains("outside"), "{e}");
        assert_eq!(parse_size("37x29", 100, "--size").unwrap(), (37, 29));
        for bad in ["37", "0x5", "ax3", "37x", "101x5"] {
            let e = parse_size(bad, 100, "--size").unwrap_err().to_string();
            assert!(e.contains("--size") && e.contains(bad), "{e}");
        }
    }
}
