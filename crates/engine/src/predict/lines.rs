//! A patrol's known line (the `lines` prediction): a polyline driven back and forth,
//! reflected at its ends (seed sec. 4.4: the obstacles turn at the ends of their paths).

use super::Future;
use nalgebra::Vector2;

/// A polyline with its arc lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    pts: Vec<Vector2<f64>>,
    arc: Vec<f64>,
}

impl Line {
    pub fn new(pts: Vec<Vector2<f64>>) -> Self {
        let mut arc = Vec::with_capacity(pts.len());
        let mut s = 0.0;
        for (i, p) in pts.iter().enumerate() {
            if i > 0 {
                s += (p - pts[i - 1]).norm();
            }
            arc.push(s);
        }
        Line { pts, arc }
    }

    pub fn len(&self) -> usize {
        self.pts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pts.is_empty()
    }

    fn total(&self) -> f64 {
        self.arc.last().copied().unwrap_or(0.0)
    }

    /// Arc length folded into the line: driven out and back, `s` beyond an end comes back.
    fn fold(&self, s: f64) -> (f64, bool) {
        let total = self.total();
        if total <= 1e-12 {
            return (0.0, true);
        }
        let m = s.rem_euclid(2.0 * total);
        if m > total {
            (2.0 * total - m, false)
        } else {
            (m, true)
        }
    }

    fn segment(&self, s: f64) -> usize {
        match self.arc.binary_search_by(|a| a.total_cmp(&s)) {
            Ok(i) => i.min(self.pts.len() - 2),
            Err(i) => i.saturating_sub(1).min(self.pts.len() - 2),
        }
    }

    /// The point at arc length `s` of the line driven back and forth.
    pub fn point(&self, s: f64) -> Vector2<f64> {
        if self.pts.len() < 2 {
            return self.pts.first().copied().unwrap_or_else(Vector2::zeros);
        }
        let (s, _) = self.fold(s);
        let i = self.segment(s);
        let len = self.arc[i + 1] - self.arc[i];
        let u = if len > 1e-12 {
            (s - self.arc[i]) / len
        } else {
            0.0
        };
        self.pts[i] + (self.pts[i + 1] - self.pts[i]) * u
    }

    /// The unit direction of travel at arc length `s` going `dir` (+1 or -1) along the line.
    pub fn tangent(&self, s: f64, dir: f64) -> Vector2<f64> {
        if self.pts.len() < 2 {
            return Vector2::zeros();
        }
        let (f, outward) = self.fold(s);
        let i = self.segment(f);
        let seg = self.pts[i + 1] - self.pts[i];
        let n = seg.norm();
        if n <= 1e-12 {
            return Vector2::zeros();
        }
        let sign = if outward { dir } else { -dir };
        seg / n * sign
    }

    /// The nearest point of the line to `q`: (distance, arc length).
    pub fn nearest(&self, q: Vector2<f64>) -> (f64, f64) {
        if self.pts.len() < 2 {
            return (
                self.pts.first().map_or(f64::INFINITY, |p| (q - p).norm()),
                0.0,
            );
        }
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..self.pts.len() - 1 {
            let seg = self.pts[i + 1] - self.pts[i];
            let l2 = seg.norm_squared();
            let u = if l2 > 1e-18 {
                ((q - self.pts[i]).dot(&seg) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (q - (self.pts[i] + seg * u)).norm();
            if d < best.0 {
                best = (d, self.arc[i] + u * (self.arc[i + 1] - self.arc[i]));
            }
        }
        best
    }

    /// The futures of obstacle `index` seen at `p` moving at `v`, driving this line at
    /// `speed`: the direction its velocity points along the line, or both while it is
    /// nearly stopped (under 30 % of its speed: turning at an end, either way is possible).
    /// An obstacle off its line is predicted off it by as much.
    pub(super) fn futures(
        &self,
        index: usize,
        p: Vector2<f64>,
        v: Vector2<f64>,
        speed: f64,
    ) -> Vec<Future> {
        let (_, s0) = self.nearest(p);
        let offset = p - self.point(s0);
        let along = v.dot(&self.tangent(s0, 1.0));
        let dirs: &[f64] = if v.norm() < 0.3 * speed {
            &[1.0, -1.0]
        } else if along >= 0.0 {
            &[1.0]
        } else {
            &[-1.0]
        };
        dirs.iter()
            .map(|&dir| Future::Along {
                line: index,
                s0,
                dir,
                speed,
                offset,
            })
            .collect()
    }
}
