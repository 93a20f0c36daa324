//! Camera calibration: a [`Lens`] (focal length, radial and tangential distortion, the
//! camera's pose over the floor) fitted to known floor points (`super::lens_fit`), the
//! height of the cars' marker LEDs, and the residual of every point; saved and loaded as
//! TOML. The plane-to-plane [`Homography`] (DLT, Hartley-normalised) starts the fit and
//! maps cells to pixels where no lens is known.
//!
//! Known points are given as pixels with their floor positions; the map's corners are
//! given clockwise from the map's top-left cell corner: top-left,
//! top-right, bottom-right, bottom-left, which map to (0, 0), (W, 0), (W, H), (0, H)
//! metres, the world frame of `crate::robot` (x right, y down). Which image corner is the
//! map's top-left is how a photo taken at any rotation is aligned with the map (the
//! seed's "rotated to align with the orientation of the maps", sec. 4.2).

use super::VisionError;
pub use super::homography::Homography;
use super::lens::Lens;
use super::lens_fit::{FitOptions, fit_lens};
use std::path::Path;

/// `x,y;x,y;...` pixels (finite numbers); `what` names the flag in errors.
pub fn parse_points(s: &str, what: &str) -> Result<Vec<(f64, f64)>, VisionError> {
    s.split(';')
        .enumerate()
        .map(|(i, p)| {
            let xy: Vec<Option<f64>> = p
                .split(',')
                .map(|v| v.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect();
            match xy[..] {
                [Some(x), Some(y)] => Ok((x, y)),
                _ => Err(VisionError::Invalid(format!(
                    "{what}: point {} is `{p}`; expected pixels as x,y;x,y;... (like 12,8;320,10)",
                    i + 1
                ))),
            }
        })
        .collect()
}

/// `x,y;x,y;x,y;x,y` pixels, checked to be a convex quadrilateral in clockwise order.
pub fn parse_corners(s: &str) -> Result<[(f64, f64); 4], VisionError> {
    let bad = |m: String| {
        VisionError::Invalid(format!(
            "--corners: {m}; expected the map's four corners in pixels, clockwise from the \
             top-left, as x,y;x,y;x,y;x,y (like 12,8;630,10;628,470;10,468)"
        ))
    };
    let pts: Vec<&str> = s.split(';').collect();
    if pts.len() != 4 {
        return Err(bad(format!("found {} corners in `{s}`", pts.len())));
    }
    let mut out = [(0.0, 0.0); 4];
    for (i, p) in pts.iter().enumerate() {
        let xy: Vec<Option<f64>> = p
            .split(',')
            .map(|v| v.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        match xy[..] {
            [Some(x), Some(y)] => out[i] = (x, y),
            _ => return Err(bad(format!("corner {} is `{p}`", i + 1))),
        }
    }
    let cross = |a: (f64, f64), b: (f64, f64), c: (f64, f64)| {
        (b.0 - a.0) * (c.1 - b.1) - (b.1 - a.1) * (c.0 - b.0)
    };
    let turns: Vec<f64> = (0..4)
        .map(|i| cross(out[i], out[(i + 1) % 4], out[(i + 2) % 4]))
        .collect();
    if turns.iter().all(|&t| t < 0.0) {
        return Err(bad("they go counter-clockwise".into()));
    }
    if !turns.iter().all(|&t| t > 0.0) {
        return Err(bad("they do not form a convex quadrilateral".into()));
    }
    Ok(out)
}

/// One known floor point of a calibration and how far the fitted lens puts it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationPoint {
    pub pixel: [f64; 2],
    pub floor_m: [f64; 2],
    /// Distance on the floor between the point and where the lens sees its pixel, mm.
    pub residual_mm: f64,
}

/// A calibrated camera: image size, the floor area of the map, the lens (intrinsics,
/// distortion and pose over the floor) and the height of the cars' marker LEDs, in whose
/// plane the tracker's poses are computed.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub image_width: u32,
    pub image_height: u32,
    /// Floor size of the map, metres (width x height).
    pub width_m: f64,
    pub height_m: f64,
    /// Height of the marker LEDs above the floor, metres.
    pub marker_height_m: f64,
    /// Distance between a car's front and rear marker LEDs, metres: the tracker pairs
    /// LEDs by it.
    pub marker_spacing_m: f64,
    /// The map's corners on the floor, pixels, clockwise from its top-left.
    pub corners_px: [[f64; 2]; 4],
    pub lens: Lens,
    /// The points the lens was fitted to, with their residuals.
    #[serde(default)]
    pub points: Vec<CalibrationPoint>,
    /// The camera's own delay, ms: what a frame shows is this much older than its
    /// arrival (`amrlab rig latency` measures it; `[tracking] latency_ms` overrides it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency_ms: Option<f64>,
}

/// The marker spacing a calibration assumes unless told, metres (the renderer's cars).
pub const DEFAULT_MARKER_SPACING_M: f64 = 0.06;

/// Calibrations whose largest residual is over this are refused by default, mm.
pub const DEFAULT_MAX_RESIDUAL_MM: f64 = 8.0;

/// The camera is taken to be at most this far from the floor, metres: a larger distance
/// means points given in the wrong order or units.
const MAX_CAMERA_DISTANCE_M: f64 = 50.0;

impl Calibration {
    /// Fit a lens to known floor points (`floor[i]` in metres seen at `pixels[i]`).
    pub fn fit(
        pixels: &[(f64, f64)],
        floor: &[(f64, f64)],
        floor_size_m: (f64, f64),
        image_size: (u32, u32),
        marker_height_m: f64,
        opts: FitOptions,
    ) -> Result<Calibration, VisionError> {
        let (w, h) = floor_size_m;
        if !(w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite()) {
            return Err(VisionError::Invalid(format!(
                "the map size must be positive metres, found {w} x {h}"
            )));
        }
        if !(0.0..MAX_MARKER_HEIGHT_M).contains(&marker_height_m) {
            return Err(VisionError::Invalid(format!(
                "the marker height must be 0 to {MAX_MARKER_HEIGHT_M} m, found {marker_height_m}"
            )));
        }
        let lens = fit_lens(pixels, floor, image_size, opts)?;
        let mut c = Calibration::from_lens(lens, floor_size_m, image_size, marker_height_m)?;
        c.points = pixels
            .iter()
            .zip(floor)
            .map(|(p, m)| CalibrationPoint {
                pixel: [p.0, p.1],
                floor_m: [m.0, m.1],
                residual_mm: c
                    .to_metres(*p)
                    .map_or(f64::INFINITY, |q| 1e3 * (q.0 - m.0).hypot(q.1 - m.1)),
            })
            .collect();
        Ok(c)
    }

    /// The calibration whose corners span `width_m` x `height_m` of floor, with no
    /// distortion and the markers on the floor.
    pub fn from_corners(
        corners: [(f64, f64); 4],
        width_m: f64,
        height_m: f64,
        image_size: (u32, u32),
    ) -> Result<Calibration, VisionError> {
        let floor = [
            (0.0, 0.0),
            (width_m, 0.0),
            (width_m, height_m),
            (0.0, height_m),
        ];
        Homography::dlt(&corners, &floor)?; // degenerate corners say so plainly
        let exact = FitOptions::exact_homography();
        Calibration::fit(
            &corners,
            &floor,
            (width_m, height_m),
            image_size,
            0.0,
            exact,
        )
    }

    /// The calibration of a known lens (a rendered camera's).
    pub fn from_lens(
        lens: Lens,
        floor_size_m: (f64, f64),
        image_size: (u32, u32),
        marker_height_m: f64,
    ) -> Result<Calibration, VisionError> {
        let (w, h) = floor_size_m;
        let corner = |m: (f64, f64)| {
            lens.project_at(m, 0.0).map(|p| [p.0, p.1]).ok_or_else(|| {
                VisionError::Invalid("the camera does not see the whole floor".into())
            })
        };
        Ok(Calibration {
            image_width: image_size.0,
            image_height: image_size.1,
            width_m: w,
            height_m: h,
            marker_height_m,
            marker_spacing_m: DEFAULT_MARKER_SPACING_M,
            corners_px: [
                corner((0.0, 0.0))?,
                corner((w, 0.0))?,
                corner((w, h))?,
                corner((0.0, h))?,
            ],
            lens,
            points: Vec::new(),
            latency_ms: None,
        })
    }

    /// Refuse a fit whose worst point is over `max_mm`, naming it.
    pub fn check_residuals(&self, max_mm: f64) -> Result<(), VisionError> {
        let worst = self
            .points
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.residual_mm.total_cmp(&b.1.residual_mm));
        match worst {
            Some((i, p)) if p.residual_mm.is_nan() || p.residual_mm > max_mm => {
                Err(VisionError::Invalid(format!(
                    "point {} (pixel {:.1},{:.1} for floor {:.3},{:.3} m) is {:.1} mm off the \
                 fitted lens, more than {max_mm} mm: its pixel or its floor point is wrong, \
                 or the points are not in the same order",
                    i + 1,
                    p.pixel[0],
                    p.pixel[1],
                    p.floor_m[0],
                    p.floor_m[1],
                    p.residual_mm
                )))
            }
            _ => Ok(()),
        }
    }

    /// Mean and largest residual, mm (0 with no points).
    pub fn residual_mm(&self) -> (f64, f64) {
        let n = self.points.len().max(1) as f64;
        let r = self.points.iter().map(|p| p.residual_mm);
        (r.clone().sum::<f64>() / n, r.fold(0.0, f64::max))
    }

    /// The floor point pixel `px` sees, metres.
    pub fn to_metres(&self, px: (f64, f64)) -> Option<(f64, f64)> {
        self.lens.on_plane(px, 0.0)
    }

    /// The pixel of floor point `m`.
    pub fn to_pixels(&self, m: (f64, f64)) -> Option<(f64, f64)> {
        self.lens.project_at(m, 0.0)
    }

    /// The point of the marker plane that pixel `px` sees: where a marker LED seen there
    /// is, metres.
    pub fn marker_metres(&self, px: (f64, f64)) -> Option<(f64, f64)> {
        self.lens.on_plane(px, self.marker_height_m)
    }

    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).expect("a calibration is plain numbers");
        format!(
            "# amrlab camera calibration: lens and pose over the floor (docs/hardware.md)\n{body}"
        )
    }

    /// Replaced whole (a reader such as `amrlab rig`, or a host started beside a
    /// restarting emulator, never sees it half written).
    pub fn save(&self, path: &Path) -> Result<(), VisionError> {
        crate::files::replace_file(
            path,
            self.to_toml().as_bytes(),
            crate::files::Durability::Synced,
        )
        .map_err(|e| VisionError::io(path, e))
    }

    /// Read a calibration; faults name the file and, for syntax and fields, the line and
    /// column (toml's own message).
    pub fn load(path: &Path) -> Result<Calibration, VisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| VisionError::io(path, e))?;
        let file = |message: String| VisionError::File {
            path: path.to_path_buf(),
            message,
        };
        let c: Calibration = toml::from_str(&text).map_err(|e| {
            let old = text.contains("pixel_to_metre") && !text.contains("[lens]");
            file(if old {
                "a calibration of an older amrlab (a homography without a lens model): \
                 calibrate again with `amrlab calibrate`"
                    .into()
            } else {
                e.to_string()
            })
        })?;
        let l = &c.lens;
        let numbers = [l.focal_px, l.k1, l.k2, l.p1, l.p2, c.marker_height_m]
            .into_iter()
            .chain(l.centre_px)
            .chain(l.rotation)
            .chain(l.translation_m);
        let finite = numbers.into_iter().all(f64::is_finite);
        let height = -l.position_m().z;
        let camera_ok = l.focal_px > 0.0 && height > 0.0 && height < MAX_CAMERA_DISTANCE_M;
        if !finite || !camera_ok {
            return Err(file(
                "table `lens`: not a camera above the floor (finite numbers, focal_px > 0, \
                 the camera 0 to 50 m up); write the file again with `amrlab calibrate`"
                    .into(),
            ));
        }
        if !(c.marker_spacing_m > 0.0 && c.marker_spacing_m < 1.0) {
            return Err(file(format!(
                "field `marker_spacing_m`: {} is not between 0 and 1 m",
                c.marker_spacing_m
            )));
        }
        if !(0.0..MAX_MARKER_HEIGHT_M).contains(&c.marker_height_m) {
            return Err(file(format!(
                "field `marker_height_m`: {} is not 0 to {MAX_MARKER_HEIGHT_M} m",
                c.marker_height_m
            )));
        }
        Ok(c)
    }
}

/// Marker LEDs higher than this are no car's, metres.
pub const MAX_MARKER_HEIGHT_M: f64 = 0.5;

#[cfg(test)]
mod tests {
    use super::*;

    const CORNERS: [(f64, f64); 4] = [(40.0, 30.0), (600.0, 42.0), (585.0, 455.0), (52.0, 440.0)];

    #[test]
    fn corners_map_to_the_map_corners_and_back() {
        let c = Calibration::from_corners(CORNERS, 1.85, 1.45, (640, 480)).unwrap();
        let want = [(0.0, 0.0), (1.85, 0.0), (1.85, 1.45), (0.0, 1.45)];
        for (p, w) in CORNERS.iter().zip(want) {
            let m = c.to_metres(*p).unwrap();
            assert!(
                (m.0 - w.0).abs() < 1e-9 && (m.1 - w.1).abs() < 1e-9,
                "{m:?}"
            );
            let back = c.to_pixels(m).unwrap();
            assert!((back.0 - p.0).abs() < 1e-6 && (back.1 - p.1).abs() < 1e-6);
        }
    }

    #[test]
    fn dlt_recovers_a_known_projective_map() {
        let truth = Homography(nalgebra::Matrix3::new(
            1.2, 0.1, 5.0, -0.05, 0.9, 3.0, 1e-4, 2e-4, 1.0,
        ));
        let from = [
            (0.0, 0.0),
            (100.0, 0.0),
            (100.0, 80.0),
            (0.0, 80.0),
            (50.0, 40.0),
        ];
        let to: Vec<_> = from.iter().map(|p| truth.apply(*p).unwrap()).collect();
        let h = Homography::dlt(&from, &to).unwrap();
        for (a, b) in h.0.iter().zip(truth.0.iter()) {
            assert!((a - b).abs() < 1e-9, "{} vs {}", h.0, truth.0);
        }
    }

    #[test]
    fn toml_round_trip_and_bad_files() {
        let c = Calibration::from_corners(CORNERS, 1.85, 1.45, (640, 480)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cam.toml");
        c.save(&p).unwrap();
        assert_eq!(Calibration::load(&p).unwrap(), c);
        std::fs::write(&p, c.to_toml().replace("width_m", "widht_m")).unwrap();
        let e = Calibration::load(&p).unwrap_err().to_string();
        assert!(e.contains("cam.toml") && e.contains("widht_m"), "{e}");
        let mut below = c.clone();
        below.lens.translation_m = [0.0, 0.0, -1.0];
        below.lens.rotation = [0.0, 0.0, 0.0];
        std::fs::write(&p, below.to_toml()).unwrap();
        let e = Calibration::load(&p).unwrap_err().to_string();
        assert!(e.contains("lens"), "{e}");
        std::fs::write(&p, "image_width = 640\npixel_to_metre = [[1.0]]\n").unwrap();
        let e = Calibration::load(&p).unwrap_err().to_string();
        assert!(e.contains("older amrlab"), "{e}");
    }

    #[test]
    fn a_bad_point_is_refused_by_name() {
        let truth = Lens {
            k1: -0.12,
            ..Lens::looking_at((0.9, 0.7), 2.0, 0.12, 0.0, 540.0, [320.0, 240.0])
        };
        let mut floor = Vec::new();
        for j in 0..3 {
            for i in 0..3 {
                floor.push((0.925 * i as f64, 0.725 * j as f64));
            }
        }
        let mut px: Vec<_> = floor
            .iter()
            .map(|m| truth.project_at(*m, 0.0).unwrap())
            .collect();
        let opts = FitOptions::distortion(false);
        let c = Calibration::fit(&px, &floor, (1.85, 1.45), (640, 480), 0.04, opts).unwrap();
        assert!(c.residual_mm().1 < 0.1, "{:?}", c.residual_mm());
        c.check_residuals(DEFAULT_MAX_RESIDUAL_MM).unwrap();
        // The 7th point clicked 15 px off.
        px[6].0 += 15.0;
        let c = Calibration::fit(&px, &floor, (1.85, 1.45), (640, 480), 0.04, opts).unwrap();
        let e = c
            .check_residuals(DEFAULT_MAX_RESIDUAL_MM)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("point 7 "), "{e}");
    }

    #[test]
    fn corner_strings_are_checked() {
        let ok = parse_corners("40,30; 600,42;585,455;52,440").unwrap();
        assert_eq!(ok, CORNERS);
        let e = parse_corners("40,30;52,440;585,455;600,42")
            .unwrap_err()
            .to_string();
        assert!(e.contains("counter-clockwise"), "{e}");
        let e = parse_corners("40,30;600,42;52,440;585,455")
            .unwrap_err()
            .to_string();
        assert!(e.contains("convex"), "{e}");
        assert!(parse_corners("1,2;3,4;5,6").is_err());
        assert!(parse_corners("1,2;3,x;5,6;7,8").is_err());
        assert!(parse_corners("1,2;3,NaN;5,6;7,8").is_err());
        let line = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (0.0, 1.0)];
        assert!(Calibration::from_corners(line, 1.0, 1.0, (10, 10)).is_err());
    }
}
