//! Camera calibration: the homography from image pixels to metres on the floor, by the
//! direct linear transform (DLT, Hartley-normalised) from the map's four corners, saved
//! and loaded as TOML.
//!
//! The corners are given clockwise from the map's top-left cell corner: top-left,
//! top-right, bottom-right, bottom-left, which map to (0, 0), (W, 0), (W, H), (0, H)
//! metres, the world frame of `crate::robot` (x right, y down). Which image corner is the
//! map's top-left is how a photo taken at any rotation is aligned with the map (the
//! seed's "rotated to align with the orientation of the maps", sec. 4.2).

use super::VisionError;
use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};
use std::path::Path;

/// A plane-to-plane projective map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography(pub Matrix3<f64>);

impl Homography {
    /// The DLT estimate mapping each `from[i]` to `to[i]` (at least 4 pairs, no three of
    /// the first four collinear).
    pub fn dlt(from: &[(f64, f64)], to: &[(f64, f64)]) -> Result<Homography, VisionError> {
        if from.len() != to.len() || from.len() < 4 {
            return Err(VisionError::Invalid(format!(
                "a homography needs 4 or more point pairs, found {} and {}",
                from.len(),
                to.len()
            )));
        }
        let (nf, tf) = normaliser(from);
        let (nt, tt) = normaliser(to);
        let mut a = DMatrix::<f64>::zeros(2 * from.len(), 9);
        for (i, (p, q)) in nf.iter().zip(&nt).enumerate() {
            let (x, y, u, v) = (p.0, p.1, q.0, q.1);
            let r1 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
            let r2 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
            for j in 0..9 {
                a[(2 * i, j)] = r1[j];
                a[(2 * i + 1, j)] = r2[j];
            }
        }
        // The null vector of A is the eigenvector of A^T A with the smallest eigenvalue
        // (a thin SVD of the 8 x 9 matrix of four points would not return it).
        let eig = SymmetricEigen::new(a.transpose() * &a);
        let (k, _) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |b, (i, &l)| if l < b.1 { (i, l) } else { b },
            );
        let h = eig.eigenvectors.column(k);
        let hn = Matrix3::from_row_slice(h.as_slice());
        let tt_inv = tt.try_inverse().ok_or_else(degenerate)?;
        let m = tt_inv * hn * tf;
        if m[(2, 2)].abs() < 1e-12 || !m.iter().all(|v| v.is_finite()) {
            return Err(degenerate());
        }
        let hom = Homography(m / m[(2, 2)]);
        // Three collinear corners give a rank-deficient map that still "fits"; reject it.
        if hom.0.determinant().abs() < 1e-12 {
            return Err(degenerate());
        }
        Ok(hom)
    }

    /// The image of (x, y), or `None` on the line the map sends to infinity.
    pub fn apply(&self, p: (f64, f64)) -> Option<(f64, f64)> {
        let r = self.0 * Vector3::new(p.0, p.1, 1.0);
        (r.z.abs() > 1e-12).then(|| (r.x / r.z, r.y / r.z))
    }

    pub fn inverse(&self) -> Option<Homography> {
        self.0.try_inverse().map(Homography)
    }
}

fn degenerate() -> VisionError {
    VisionError::Invalid(
        "the corners are degenerate (three on a line, or repeated): give the map's four \
         corners clockwise from the top-left"
            .into(),
    )
}

/// Hartley's normalisation: centroid to the origin, mean distance sqrt 2.
fn normaliser(p: &[(f64, f64)]) -> (Vec<(f64, f64)>, Matrix3<f64>) {
    let n = p.len() as f64;
    let (cx, cy) = p
        .iter()
        .fold((0.0, 0.0), |a, q| (a.0 + q.0 / n, a.1 + q.1 / n));
    let mean = p
        .iter()
        .map(|q| ((q.0 - cx).powi(2) + (q.1 - cy).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    let s = if mean > 0.0 {
        std::f64::consts::SQRT_2 / mean
    } else {
        1.0
    };
    let t = Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0);
    (
        p.iter().map(|q| (s * (q.0 - cx), s * (q.1 - cy))).collect(),
        t,
    )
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

/// A calibrated camera: image size, the floor area the corners span, and the homography.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub image_width: u32,
    pub image_height: u32,
    /// Floor size spanned by the corners, metres (the map's width x height).
    pub width_m: f64,
    pub height_m: f64,
    /// The corners in pixels, clockwise from the map's top-left.
    pub corners_px: [[f64; 2]; 4],
    /// Row-major 3 x 3 homography, pixel (x, y, 1) -> metres (homogeneous).
    pub pixel_to_metre: [[f64; 3]; 3],
}

impl Calibration {
    /// The calibration whose corners span `width_m` x `height_m` of floor.
    pub fn from_corners(
        corners: [(f64, f64); 4],
        width_m: f64,
        height_m: f64,
        image_size: (u32, u32),
    ) -> Result<Calibration, VisionError> {
        if !(width_m > 0.0 && height_m > 0.0 && width_m.is_finite() && height_m.is_finite()) {
            return Err(VisionError::Invalid(format!(
                "the map size must be positive metres, found {width_m} x {height_m}"
            )));
        }
        let metres = [
            (0.0, 0.0),
            (width_m, 0.0),
            (width_m, height_m),
            (0.0, height_m),
        ];
        let h = Homography::dlt(&corners, &metres)?;
        // Round-off leaves entries like 5e-18 where the exact map has 0; they mean
        // nothing and clutter the file.
        let big = h.0.amax();
        let m = h.0.map(|v| if v.abs() < 1e-14 * big { 0.0 } else { v });
        Ok(Calibration {
            image_width: image_size.0,
            image_height: image_size.1,
            width_m,
            height_m,
            corners_px: corners.map(|c| [c.0, c.1]),
            pixel_to_metre: [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]]),
        })
    }

    pub fn homography(&self) -> Homography {
        Homography(Matrix3::from_fn(|r, c| self.pixel_to_metre[r][c]))
    }

    pub fn to_metres(&self, px: (f64, f64)) -> Option<(f64, f64)> {
        self.homography().apply(px)
    }

    pub fn to_pixels(&self, m: (f64, f64)) -> Option<(f64, f64)> {
        self.homography().inverse()?.apply(m)
    }

    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).expect("a calibration is plain numbers");
        format!(
            "# amrlab camera calibration: pixel -> metres on the floor (docs/hardware.md)\n{body}"
        )
    }

    pub fn save(&self, path: &Path) -> Result<(), VisionError> {
        std::fs::write(path, self.to_toml()).map_err(|e| VisionError::io(path, e))
    }

    /// Read a calibration; faults name the file and, for syntax and fields, the line and
    /// column (toml's own message).
    pub fn load(path: &Path) -> Result<Calibration, VisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| VisionError::io(path, e))?;
        let file = |message: String| VisionError::File {
            path: path.to_path_buf(),
            message,
        };
        let c: Calibration = toml::from_str(&text).map_err(|e| file(e.to_string()))?;
        let finite = c.pixel_to_metre.iter().flatten().all(|v| v.is_finite());
        if !finite || c.homography().inverse().is_none() {
            return Err(file(
                "field `pixel_to_metre`: not an invertible 3x3 matrix of finite numbers; \
                 write the file again with `amrlab calibrate`"
                    .into(),
            ));
        }
        Ok(c)
    }
}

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
        let truth = Homography(Matrix3::new(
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
        let singular = Calibration {
            pixel_to_metre: [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]],
            ..c
        };
        std::fs::write(&p, singular.to_toml()).unwrap();
        let e = Calibration::load(&p).unwrap_err().to_string();
        assert!(e.contains("pixel_to_metre"), "{e}");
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
