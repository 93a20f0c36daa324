//! The plane-to-plane homography (DLT, Hartley-normalised): it starts the lens fit and maps
//! cells to pixels where no lens is known.

use super::VisionError;
use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};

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
