//! The renderer's camera: a [`Lens`] over the floor (tilt, roll, barrel distortion), the
//! look of its frames ([`RenderParams`]), and the exact [`Calibration`] a perfect
//! calibration would find (the truth tests measure against; the emulator writes a fitted
//! one instead).

use super::VisionError;
use super::calib::Calibration;
use super::lens::Lens;
use super::scene::{RenderParams, RobotMarkers, led_positions};
use std::path::Path;

/// How a camera hangs over the floor and what its lens does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Pitch away from straight down, rad (the top of the image looks farther away).
    pub tilt_rad: f64,
    /// Roll about the optical axis, rad.
    pub roll_rad: f64,
    /// Radial distortion (barrel: k1 < 0).
    pub k1: f64,
    pub k2: f64,
    /// Horizontal field of view, rad.
    pub fov_rad: f64,
}

impl View {
    /// Straight down through a lens without distortion.
    pub fn down() -> View {
        View {
            tilt_rad: 0.0,
            roll_rad: 0.0,
            k1: 0.0,
            k2: 0.0,
            fov_rad: 60f64.to_radians(),
        }
    }

    /// Straight down, but pitched by `tilt_deg`.
    pub fn tilted(tilt_deg: f64) -> View {
        View {
            tilt_rad: tilt_deg.to_radians(),
            ..View::down()
        }
    }

    /// A phone on a lab's ceiling mount: 7.5 degrees of tilt, 1 of roll, barrel
    /// distortion k1 = -0.15, k2 = 0.02 (a phone's wide lens), 65 degrees across.
    pub fn phone() -> View {
        View {
            tilt_rad: 7.5f64.to_radians(),
            roll_rad: 1f64.to_radians(),
            k1: -0.15,
            k2: 0.02,
            fov_rad: 65f64.to_radians(),
        }
    }
}

/// A camera: its lens over the floor and how it renders.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    /// The exact calibration of the lens, with the markers at the LEDs' height.
    pub calibration: Calibration,
    pub params: RenderParams,
}

/// Pixels [x0, x1) x [y0, y1) as (x0, y0, x1, y1).
pub(crate) type PixelBox = (u32, u32, u32, u32);

impl CameraModel {
    pub fn new(
        lens: Lens,
        floor_m: (f64, f64),
        size: (u32, u32),
        params: RenderParams,
    ) -> Result<Self, VisionError> {
        let calibration = Calibration {
            marker_spacing_m: params.led_spacing_m,
            ..Calibration::from_lens(lens, floor_m, size, params.led_height_m)?
        };
        Ok(CameraModel {
            calibration,
            params,
        })
    }

    /// A camera above the middle of a `width_m` x `height_m` floor, as `view` hangs,
    /// at the distance where the floor fills 90 % of a `size` image.
    pub fn overhead(
        width_m: f64,
        height_m: f64,
        size: (u32, u32),
        view: View,
        params: RenderParams,
    ) -> Result<Self, VisionError> {
        let (w, h) = (size.0 as f64, size.1 as f64);
        let focal = w / 2.0 / (view.fov_rad / 2.0).tan();
        let lens_at = |d: f64| Lens {
            k1: view.k1,
            k2: view.k2,
            ..Lens::looking_at(
                (width_m / 2.0, height_m / 2.0),
                d,
                view.tilt_rad,
                view.roll_rad,
                focal,
                [w / 2.0, h / 2.0],
            )
        };
        // The floor's extent in the image shrinks about as 1 / distance: a few rescalings
        // settle it.
        let mut d = width_m.max(height_m);
        for _ in 0..6 {
            let lens = lens_at(d);
            let mut fill: f64 = 0.0;
            for j in 0..=8 {
                for i in 0..=8 {
                    let m = (width_m * i as f64 / 8.0, height_m * j as f64 / 8.0);
                    let p = lens.project_at(m, 0.0).ok_or_else(|| {
                        VisionError::Invalid("the view does not see the floor".into())
                    })?;
                    fill = fill
                        .max((p.0 - w / 2.0).abs() / (w / 2.0))
                        .max((p.1 - h / 2.0).abs() / (h / 2.0));
                }
            }
            d *= fill / 0.9;
        }
        CameraModel::new(lens_at(d), (width_m, height_m), size, params)
    }

    pub fn lens(&self) -> &Lens {
        &self.calibration.lens
    }

    pub fn size(&self) -> (u32, u32) {
        (self.calibration.image_width, self.calibration.image_height)
    }

    /// The pixel of floor point `m` (NaN where the camera cannot see it).
    pub fn to_pixels(&self, m: (f64, f64)) -> (f64, f64) {
        self.at_height(m, 0.0)
    }

    /// The pixel of the point `height_m` above floor point `m`.
    pub fn at_height(&self, m: (f64, f64), height_m: f64) -> (f64, f64) {
        self.lens()
            .project_at(m, height_m)
            .unwrap_or((f64::NAN, f64::NAN))
    }

    /// Where the camera sees a car's (front, rear) LEDs, pixels: the truth a tracker
    /// should find.
    pub fn led_pixels(&self, r: &RobotMarkers) -> [(f64, f64); 2] {
        led_positions(r, &self.params).map(|m| self.at_height(m, self.params.led_height_m))
    }

    /// Write this camera's exact calibration as `dir/camera.toml`.
    pub fn write_calibration(&self, dir: &Path) -> Result<(), VisionError> {
        self.calibration.save(&dir.join("camera.toml"))
    }

    /// The pixel box around a box of centre (x, y) and half-sides `r` metres,
    /// `height_m` above the floor.
    pub(crate) fn pixel_box(&self, x: f64, y: f64, r: f64, height_m: f64) -> PixelBox {
        let (w, h) = self.size();
        let pts = [
            (-r, -r),
            (r, -r),
            (r, r),
            (-r, r),
            (0.0, -r),
            (r, 0.0),
            (0.0, r),
            (-r, 0.0),
        ]
        .map(|(dx, dy)| self.at_height((x + dx, y + dy), height_m));
        if pts.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
            return (0, 0, 0, 0);
        }
        let lo = |f: fn(&(f64, f64)) -> f64, max: u32| {
            let v = pts.iter().map(f).fold(f64::INFINITY, f64::min);
            (v.floor() - 1.0).clamp(0.0, max as f64) as u32
        };
        let hi = |f: fn(&(f64, f64)) -> f64, max: u32| {
            let v = pts.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
            (v.ceil() + 2.0).clamp(0.0, max as f64) as u32
        };
        (
            lo(|p| p.0, w),
            lo(|p| p.1, h),
            hi(|p| p.0, w),
            hi(|p| p.1, h),
        )
    }
}
