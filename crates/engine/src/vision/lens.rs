//! A pinhole camera with lens distortion looking at the floor: world points to pixels and
//! pixels back to a point on a plane at a given height.
//!
//! World frame: x right, y down on the floor (that of `crate::robot`), so z points into
//! the floor and a point `h` metres above it has z = -h. Camera frame: x right, y down in
//! the image, z forward. Distortion is Brown-Conrady's (radial k1, k2, tangential p1,
//! p2) on normalised image coordinates, as in Zhang (2000) and OpenCV's documentation:
//! `x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2)`,
//! `y_d = y (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y^2) + 2 p2 x y`; pixels are
//! `f x_d + cx`, `f y_d + cy` (square pixels, no skew: what phone and web cameras give).

use nalgebra::{Matrix3, Rotation3, Vector3};

/// Intrinsics, distortion and the camera's pose over the floor.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Lens {
    /// Focal length, pixels.
    pub focal_px: f64,
    /// Principal point, pixels.
    pub centre_px: [f64; 2],
    /// Radial distortion (barrel: k1 < 0).
    pub k1: f64,
    pub k2: f64,
    /// Tangential distortion (a lens not parallel to the sensor).
    pub p1: f64,
    pub p2: f64,
    /// World -> camera rotation as a rotation vector (axis x angle, rad).
    pub rotation: [f64; 3],
    /// World -> camera translation, metres.
    pub translation_m: [f64; 3],
}

/// How many fixed-point steps undistortion takes at most; each shrinks the error by
/// about the distortion's own size (|k1| r^2 < 0.2 in the image), so 30 reach 1e-12.
const UNDISTORT_STEPS: usize = 30;

impl Lens {
    /// A camera `distance_m` above the point `(x_m, y_m)` of the floor, looking at it,
    /// pitched by `tilt_rad` about the image's x axis (the top of the image looks
    /// farther away) and rolled by `roll_rad` about its optical axis.
    pub fn looking_at(
        target: (f64, f64),
        distance_m: f64,
        tilt_rad: f64,
        roll_rad: f64,
        focal_px: f64,
        centre_px: [f64; 2],
    ) -> Lens {
        // Straight down, the camera's axes are the world's (x right, y down the image,
        // z into the floor); tilt and roll turn it about its own axes.
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), roll_rad)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), tilt_rad);
        let r = r.inverse();
        // The target lies distance_m along the optical axis: R (T - C) = (0, 0, d).
        let target_w = Vector3::new(target.0, target.1, 0.0);
        let centre = target_w - r.inverse() * Vector3::new(0.0, 0.0, distance_m);
        let t = -(r * centre);
        Lens {
            focal_px,
            centre_px,
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            rotation: r.scaled_axis().into(),
            translation_m: t.into(),
        }
    }

    pub fn rotation(&self) -> Matrix3<f64> {
        *Rotation3::new(Vector3::from(self.rotation)).matrix()
    }

    /// The camera's centre in the world, metres.
    pub fn position_m(&self) -> Vector3<f64> {
        -(self.rotation().transpose() * Vector3::from(self.translation_m))
    }

    /// Normalised (x, y) -> distorted normalised coordinates.
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        (
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// The inverse of [`Lens::distort`], by fixed-point iteration.
    pub fn undistort(&self, xd: f64, yd: f64) -> (f64, f64) {
        let (mut x, mut y) = (xd, yd);
        for _ in 0..UNDISTORT_STEPS {
            let r2 = x * x + y * y;
            let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
            let tx = 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
            let ty = self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
            if radial.abs() < 1e-6 {
                break;
            }
            let (nx, ny) = ((xd - tx) / radial, (yd - ty) / radial);
            let moved = (nx - x).abs() + (ny - y).abs();
            (x, y) = (nx, ny);
            if moved < 1e-13 {
                break;
            }
        }
        (x, y)
    }

    /// The pixel of world point `p`, or `None` behind the camera.
    pub fn project(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        let c = self.rotation() * p + Vector3::from(self.translation_m);
        if c.z <= 1e-9 {
            return None;
        }
        let (xd, yd) = self.distort(c.x / c.z, c.y / c.z);
        Some((
            self.focal_px * xd + self.centre_px[0],
            self.focal_px * yd + self.centre_px[1],
        ))
    }

    /// The pixel of the point `(x, y)` `height_m` above the floor.
    pub fn project_at(&self, m: (f64, f64), height_m: f64) -> Option<(f64, f64)> {
        self.project(Vector3::new(m.0, m.1, -height_m))
    }

    /// The world direction of the ray through pixel `px` (not normalised).
    pub fn ray(&self, px: (f64, f64)) -> Vector3<f64> {
        let (x, y) = self.undistort(
            (px.0 - self.centre_px[0]) / self.focal_px,
            (px.1 - self.centre_px[1]) / self.focal_px,
        );
        self.rotation().transpose() * Vector3::new(x, y, 1.0)
    }

    /// Where the ray `dir` from the camera meets the plane `height_m` above the floor, or
    /// `None` when it runs parallel to it or away from it.
    pub fn meet(&self, dir: Vector3<f64>, height_m: f64) -> Option<(f64, f64)> {
        let c = self.position_m();
        let s = (-height_m - c.z) / dir.z;
        (dir.z.abs() > 1e-12 && s > 0.0 && s.is_finite())
            .then(|| (c.x + s * dir.x, c.y + s * dir.y))
    }

    /// The point `height_m` above the floor that pixel `px` sees.
    pub fn on_plane(&self, px: (f64, f64), height_m: f64) -> Option<(f64, f64)> {
        self.meet(self.ray(px), height_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lens() -> Lens {
        Lens {
            k1: -0.15,
            k2: 0.02,
            p1: 0.001,
            p2: -0.0005,
            ..Lens::looking_at((0.9, 0.7), 2.0, 0.13, 0.02, 560.0, [320.0, 240.0])
        }
    }

    #[test]
    fn projection_and_back_projection_agree_on_any_plane() {
        let l = lens();
        for &(x, y) in &[
            (0.0, 0.0),
            (1.85, 0.0),
            (0.9, 0.7),
            (1.85, 1.45),
            (0.3, 1.2),
        ] {
            for h in [0.0, 0.04] {
                let px = l.project_at((x, y), h).unwrap();
                let back = l.on_plane(px, h).unwrap();
                assert!((back.0 - x).abs() < 1e-9 && (back.1 - y).abs() < 1e-9);
            }
        }
        // The target is on the optical axis: the principal point.
        let c = l.project_at((0.9, 0.7), 0.0).unwrap();
        assert!(
            (c.0 - 320.0).abs() < 1e-9 && (c.1 - 240.0).abs() < 1e-9,
            "{c:?}"
        );
        assert!((l.position_m().z + 2.0 * 0.13f64.cos()).abs() < 1e-9);
    }

    #[test]
    fn a_raised_point_looks_farther_from_the_camera_foot() {
        // Straight down: a point h up appears scaled by d / (d - h) about the centre.
        let l = Lens::looking_at((1.0, 1.0), 2.0, 0.0, 0.0, 500.0, [320.0, 240.0]);
        let floor = l.project_at((1.5, 1.0), 0.0).unwrap();
        let up = l.project_at((1.5, 1.0), 0.04).unwrap();
        let want = 320.0 + (floor.0 - 320.0) * 2.0 / 1.96;
        assert!((up.0 - want).abs() < 1e-9, "{up:?} vs {want}");
    }
}
