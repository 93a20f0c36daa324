//! Fitting a [`Lens`] to floor points seen in one image: a homography first (DLT), the
//! focal length and the camera's pose from it (Zhang 2000, sec. 3.1, with the principal
//! point at the image centre and square pixels), then Levenberg-Marquardt over the
//! reprojection error in pixels (Marquardt 1963; damping `lambda diag(J^T J)`), with
//! distortion free.
//!
//! CHOICE: the principal point stays at the image centre. One view of a plane cannot tell
//! it from a small tilt (both move the image the same way), and a phone's is within a
//! few pixels of the centre; the tilt absorbs the rest.

use super::VisionError;
use super::homography::Homography;
use super::lens::Lens;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// Which parameters the fit may move besides focal length and pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Radial k1, k2 (needs 6 or more points).
    pub radial: bool,
    /// Tangential p1, p2 too (needs 8 or more points).
    pub tangential: bool,
    /// The principal point too. Only where nothing else is free: four points then fit
    /// exactly (a camera with a free principal point can take any homography's shape).
    pub principal_point: bool,
}

impl FitOptions {
    /// Distortion free (radial, and tangential when asked).
    pub fn distortion(tangential: bool) -> FitOptions {
        FitOptions {
            radial: true,
            tangential,
            principal_point: false,
        }
    }

    /// No distortion, the principal point free: an exact fit to four points.
    pub fn exact_homography() -> FitOptions {
        FitOptions {
            radial: false,
            tangential: false,
            principal_point: true,
        }
    }
}

/// The parameter vector: f, k1, k2, p1, p2, rotation (3), translation (3), principal
/// point (2).
const PARAMS: usize = 13;
const LM_ITERATIONS: usize = 200;

fn to_params(l: &Lens) -> [f64; PARAMS] {
    let [r0, r1, r2] = l.rotation;
    let [t0, t1, t2] = l.translation_m;
    let [c0, c1] = l.centre_px;
    [
        l.focal_px, l.k1, l.k2, l.p1, l.p2, r0, r1, r2, t0, t1, t2, c0, c1,
    ]
}

fn from_params(p: &[f64; PARAMS]) -> Lens {
    Lens {
        focal_px: p[0],
        centre_px: [p[11], p[12]],
        k1: p[1],
        k2: p[2],
        p1: p[3],
        p2: p[4],
        rotation: [p[5], p[6], p[7]],
        translation_m: [p[8], p[9], p[10]],
    }
}

/// Fit a lens that sends each `floor[i]` (metres, on the floor) to `pixels[i]`; `size` is
/// the image's, whose centre is the principal point.
pub fn fit_lens(
    pixels: &[(f64, f64)],
    floor: &[(f64, f64)],
    size: (u32, u32),
    opts: FitOptions,
) -> Result<Lens, VisionError> {
    let need = if opts.tangential {
        8
    } else if opts.radial {
        6
    } else {
        4
    };
    if pixels.len() != floor.len() || pixels.len() < need {
        return Err(VisionError::Invalid(format!(
            "a lens fit with {} needs {need} or more points, found {}",
            match (opts.radial, opts.tangential) {
                (_, true) => "radial and tangential distortion",
                (true, false) => "radial distortion",
                _ => "no distortion",
            },
            pixels.len()
        )));
    }
    let centre = [size.0 as f64 / 2.0, size.1 as f64 / 2.0];
    let start = initial_lens(pixels, floor, centre, size)?;
    let free: Vec<usize> = (0..PARAMS)
        .filter(|&i| match i {
            1 | 2 => opts.radial,
            3 | 4 => opts.tangential,
            11 | 12 => opts.principal_point,
            _ => true,
        })
        .collect();
    let residuals = |p: &[f64; PARAMS]| -> Option<DVector<f64>> {
        let l = from_params(p);
        let mut r = DVector::zeros(2 * pixels.len());
        for (i, (px, m)) in pixels.iter().zip(floor).enumerate() {
            let q = l.project_at(*m, 0.0)?;
            r[2 * i] = q.0 - px.0;
            r[2 * i + 1] = q.1 - px.1;
        }
        r.iter().all(|v| v.is_finite()).then_some(r)
    };
    let mut p = to_params(&start);
    let mut r = residuals(&p).ok_or_else(bad_start)?;
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..LM_ITERATIONS {
        let jac = jacobian(&p, &free, &residuals, r.len());
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * &r;
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = jtj.clone();
            for k in 0..free.len() {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let mut q = p;
            for (k, &i) in free.iter().enumerate() {
                q[i] += step[k];
            }
            match residuals(&q) {
                Some(rq) if rq.norm_squared() < cost => {
                    let gain = cost - rq.norm_squared();
                    (p, r, cost) = (q, rq, cost - gain);
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = gain > 1e-14 * cost.max(1e-30);
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    let lens = from_params(&p);
    if lens.focal_px.is_nan() || lens.focal_px <= 0.0 || lens.position_m().z >= 0.0 {
        return Err(bad_start());
    }
    Ok(lens)
}

fn bad_start() -> VisionError {
    VisionError::Invalid(
        "the points do not fit a camera looking at the floor: check that each pixel is \
         given with its own floor point, in the same order"
            .into(),
    )
}

/// Central differences per free parameter; steps scaled to each parameter's size.
fn jacobian(
    p: &[f64; PARAMS],
    free: &[usize],
    residuals: &dyn Fn(&[f64; PARAMS]) -> Option<DVector<f64>>,
    rows: usize,
) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(rows, free.len());
    for (k, &i) in free.iter().enumerate() {
        let h = 1e-6 * p[i].abs().max(if i == 0 { 1.0 } else { 1e-3 });
        let (mut a, mut b) = (*p, *p);
        a[i] += h;
        b[i] -= h;
        if let (Some(ra), Some(rb)) = (residuals(&a), residuals(&b)) {
            j.set_column(k, &((ra - rb) / (2.0 * h)));
        }
    }
    j
}

/// No distortion: the floor-to-pixel homography, the focal length it implies (Zhang's
/// two constraints on the image of the absolute conic, whichever is better posed; a
/// typical field of view when the view is too square-on for either), and the pose from
/// `K^-1 H = [r1 r2 t]`.
fn initial_lens(
    pixels: &[(f64, f64)],
    floor: &[(f64, f64)],
    centre: [f64; 2],
    size: (u32, u32),
) -> Result<Lens, VisionError> {
    let centred: Vec<(f64, f64)> = pixels
        .iter()
        .map(|p| (p.0 - centre[0], p.1 - centre[1]))
        .collect();
    let h = Homography::dlt(floor, &centred)?.0;
    let (h1, h2) = (h.column(0), h.column(1));
    let a = -(h1[0] * h2[0] + h1[1] * h2[1]) / (h1[2] * h2[2]);
    let b = (h2[0].powi(2) + h2[1].powi(2) - h1[0].powi(2) - h1[1].powi(2))
        / (h1[2].powi(2) - h2[2].powi(2));
    let span = size.0.max(size.1) as f64;
    // A 70 degree diagonal field of view when the constraints are degenerate.
    let typical = span / (2.0 * 35f64.to_radians().tan());
    let plausible = |f2: f64| (f2.is_finite() && f2 > 0.0).then(|| f2.sqrt());
    let f = [a, b]
        .into_iter()
        .filter_map(plausible)
        .filter(|f| *f > 0.2 * span && *f < 20.0 * span)
        .min_by(|x, y| (x - typical).abs().total_cmp(&(y - typical).abs()))
        .unwrap_or(typical);
    let k_inv = Matrix3::new(1.0 / f, 0.0, 0.0, 0.0, 1.0 / f, 0.0, 0.0, 0.0, 1.0);
    let m = k_inv * h;
    let mut s = 2.0 / (m.column(0).norm() + m.column(1).norm());
    // The floor is in front of the camera: positive depth.
    if m[(2, 2)] * s < 0.0 {
        s = -s;
    }
    let r1: Vector3<f64> = m.column(0) * s;
    let r2: Vector3<f64> = m.column(1) * s;
    let t: Vector3<f64> = m.column(2) * s;
    let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    // The nearest rotation (the polar factor), as r1 and r2 are orthogonal only roughly.
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u.ok_or_else(bad_start)?, svd.v_t.ok_or_else(bad_start)?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    let rot = Rotation3::from_matrix_unchecked(rot);
    Ok(Lens {
        focal_px: f,
        centre_px: centre,
        k1: 0.0,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        rotation: rot.scaled_axis().into(),
        translation_m: t.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice(w: f64, h: f64, n: usize, m: usize) -> Vec<(f64, f64)> {
        let mut v = Vec::new();
        for j in 0..m {
            for i in 0..n {
                v.push((w * i as f64 / (n - 1) as f64, h * j as f64 / (m - 1) as f64));
            }
        }
        v
    }

    #[test]
    fn a_tilted_barrel_lens_is_recovered_from_nine_points() {
        let truth = Lens {
            k1: -0.15,
            k2: 0.01,
            ..Lens::looking_at((0.92, 0.72), 2.1, 0.13, 0.03, 520.0, [320.0, 240.0])
        };
        let floor = lattice(1.85, 1.45, 3, 3);
        let px: Vec<_> = floor
            .iter()
            .map(|m| truth.project_at(*m, 0.0).unwrap())
            .collect();
        let opts = FitOptions::distortion(false);
        let l = fit_lens(&px, &floor, (640, 480), opts).unwrap();
        // The LED plane 4 cm up, where the tracker works, anywhere on the floor.
        for m in lattice(1.85, 1.45, 7, 6) {
            let p = truth.project_at(m, 0.04).unwrap();
            let got = l.on_plane(p, 0.04).unwrap();
            let e = (got.0 - m.0).hypot(got.1 - m.1);
            assert!(e < 1e-3, "{m:?}: {e} m off ({l:?})");
        }
        let few = fit_lens(&px[..5], &floor[..5], (640, 480), opts);
        assert!(few.unwrap_err().to_string().contains("6 or more"));
    }

    #[test]
    fn four_corners_fit_a_lens_without_distortion() {
        // The principal point off the centre: four points still fit exactly.
        let truth = Lens::looking_at((0.5, 0.4), 1.5, 0.1, 0.05, 600.0, [300.0, 255.0]);
        let floor = lattice(1.0, 0.8, 2, 2);
        let px: Vec<_> = floor
            .iter()
            .map(|m| truth.project_at(*m, 0.0).unwrap())
            .collect();
        let l = fit_lens(&px, &floor, (640, 480), FitOptions::exact_homography()).unwrap();
        for m in lattice(1.0, 0.8, 5, 5) {
            let p = truth.project_at(m, 0.0).unwrap();
            let got = l.on_plane(p, 0.0).unwrap();
            assert!((got.0 - m.0).hypot(got.1 - m.1) < 1e-6);
        }
    }
}
