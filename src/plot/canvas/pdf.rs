//! A scene as a one-page PDF (1.4): vector paths in points (a figure unit is 0.72 pt), text
//! as the glyph outlines of the layout every output shares, so the page needs no embedded
//! font and shows what the PNG shows; opacity through ExtGState; the content stream
//! deflated. No dates or ids: the same figure gives the same bytes.

use super::{Paint, Point, Scene, Shape, UNITS_PER_INCH, text::Segment, text_outline};
use flate2::{Compression, write::ZlibEncoder};
use std::fmt::Write as _;
use std::io::Write as _;

/// Points per figure unit.
const PT: f64 = 72.0 / UNITS_PER_INCH;

/// A number for the content stream: at most three decimals, no trailing zeros.
fn n(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// Paint state already set in the stream, so each change is written once.
#[derive(Default)]
struct State {
    fill: Option<(u8, u8, u8)>,
    stroke: Option<(u8, u8, u8)>,
    width: Option<f64>,
    alpha: Option<usize>,
}

struct Content {
    ops: String,
    state: State,
    /// The distinct opacities, as ExtGState `/A{i}`.
    alphas: Vec<f64>,
}

fn rgb(c: (u8, u8, u8)) -> String {
    let f = |v: u8| n(f64::from(v) / 255.0);
    format!("{} {} {}", f(c.0), f(c.1), f(c.2))
}

impl Content {
    fn alpha(&mut self, a: f64) {
        let a = (a * 1000.0).round() / 1000.0;
        let i = match self.alphas.iter().position(|&x| x == a) {
            Some(i) => i,
            None => {
                self.alphas.push(a);
                self.alphas.len() - 1
            }
        };
        if self.state.alpha != Some(i) {
            let _ = writeln!(self.ops, "/A{i} gs");
            self.state.alpha = Some(i);
        }
    }

    fn fill_paint(&mut self, p: &Paint) {
        self.alpha(p.alpha);
        if self.state.fill != Some(p.rgb) {
            let _ = writeln!(self.ops, "{} rg", rgb(p.rgb));
            self.state.fill = Some(p.rgb);
        }
    }

    fn stroke_paint(&mut self, p: &Paint, width: f64) {
        self.alpha(p.alpha);
        if self.state.stroke != Some(p.rgb) {
            let _ = writeln!(self.ops, "{} RG", rgb(p.rgb));
            self.state.stroke = Some(p.rgb);
        }
        if self.state.width != Some(width) {
            let _ = writeln!(self.ops, "{} w", n(width));
            self.state.width = Some(width);
        }
    }

    fn polyline(&mut self, points: &[Point]) {
        for (i, p) in points.iter().enumerate() {
            let op = if i == 0 { "m" } else { "l" };
            let _ = writeln!(self.ops, "{} {} {op}", n(p.0), n(p.1));
        }
    }

    fn circle(&mut self, (cx, cy): Point, r: f64) {
        // Four cubic arcs; k places the control points of a quarter circle.
        let k = 0.552_284_75 * r;
        let o = &mut self.ops;
        let _ = writeln!(o, "{} {} m", n(cx + r), n(cy));
        let arcs = [
            (cx + r, cy + k, cx + k, cy + r, cx, cy + r),
            (cx - k, cy + r, cx - r, cy + k, cx - r, cy),
            (cx - r, cy - k, cx - k, cy - r, cx, cy - r),
            (cx + k, cy - r, cx + r, cy - k, cx + r, cy),
        ];
        for (a, b, c, d, e, f) in arcs {
            let _ = writeln!(o, "{} {} {} {} {} {} c", n(a), n(b), n(c), n(d), n(e), n(f));
        }
        let _ = writeln!(o, "h");
    }

    fn outline(&mut self, segments: &[Segment]) {
        let o = &mut self.ops;
        let mut open = false;
        // The PDF has cubic curves only: a quadratic's control point is raised to two.
        let mut at = (0.0, 0.0);
        for s in segments {
            match *s {
                Segment::Move(x, y) => {
                    if open {
                        let _ = writeln!(o, "h");
                    }
                    let _ = writeln!(o, "{} {} m", n(x), n(y));
                    open = true;
                    at = (x, y);
                }
                Segment::Line(x, y) => {
                    let _ = writeln!(o, "{} {} l", n(x), n(y));
                    at = (x, y);
                }
                Segment::Quad(cx, cy, x, y) => {
                    let c1 = (
                        at.0 + 2.0 / 3.0 * (cx - at.0),
                        at.1 + 2.0 / 3.0 * (cy - at.1),
                    );
                    let c2 = (x + 2.0 / 3.0 * (cx - x), y + 2.0 / 3.0 * (cy - y));
                    let _ = writeln!(
                        o,
                        "{} {} {} {} {} {} c",
                        n(c1.0),
                        n(c1.1),
                        n(c2.0),
                        n(c2.1),
                        n(x),
                        n(y)
                    );
                    at = (x, y);
                }
                Segment::Cubic(a, b, c, d, x, y) => {
                    let _ = writeln!(o, "{} {} {} {} {} {} c", n(a), n(b), n(c), n(d), n(x), n(y));
                    at = (x, y);
                }
            }
        }
        if open {
            let _ = writeln!(o, "h");
        }
    }
}

/// The scene as the bytes of a PDF file.
pub(crate) fn render(scene: &Scene) -> Vec<u8> {
    let (w, h) = (f64::from(scene.size.0) * PT, f64::from(scene.size.1) * PT);
    let mut c = Content {
        ops: String::new(),
        state: State::default(),
        alphas: Vec::new(),
    };
    // Figure units, y down, onto the page's points, y up.
    let _ = writeln!(c.ops, "{} 0 0 {} 0 {} cm\n1 j", n(PT), n(-PT), n(h));
    for shape in &scene.shapes {
        match shape {
            Shape::Stroke {
                points,
                paint,
                width,
            } => {
                c.stroke_paint(paint, *width);
                c.polyline(points);
                c.ops.push_str("S\n");
            }
            Shape::Fill { points, paint } => {
                c.fill_paint(paint);
                c.polyline(points);
                c.ops.push_str("h f\n");
            }
            Shape::Circle {
                centre,
                radius,
                paint,
                width,
            } => match width {
                None => {
                    c.fill_paint(paint);
                    c.circle(*centre, *radius);
                    c.ops.push_str("f\n");
                }
                Some(wd) => {
                    c.stroke_paint(paint, *wd);
                    c.circle(*centre, *radius);
                    c.ops.push_str("S\n");
                }
            },
            Shape::Text(t) => {
                c.fill_paint(&t.paint);
                c.outline(&text_outline(t));
                c.ops.push_str("f\n");
            }
        }
    }
    let mut z = ZlibEncoder::new(Vec::new(), Compression::default());
    // Writing to a Vec cannot fail.
    let _ = z.write_all(c.ops.as_bytes());
    let stream = z.finish().unwrap_or_default();

    let gstates: String = c
        .alphas
        .iter()
        .enumerate()
        .map(|(i, a)| format!("/A{i} << /Type /ExtGState /ca {0} /CA {0} >> ", n(*a)))
        .collect();
    let objects: Vec<Vec<u8>> = vec![
        b"<< /Type /Catalog /Pages 2 0 R >>".to_vec(),
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>".to_vec(),
        format!(
            "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {} {}] /Contents 4 0 R /Resources << /ExtGState << {gstates}>> >> >>",
            n(w),
            n(h)
        )
        .into_bytes(),
        {
            let mut s = format!("<< /Length {} /Filter /FlateDecode >>\nstream\n", stream.len())
                .into_bytes();
            s.extend_from_slice(&stream);
            s.extend_from_slice(b"\nendstream");
            s
        },
        format!("<< /Producer (amrlab {}) >>", env!("CARGO_PKG_VERSION")).into_bytes(),
    ];
    let mut out: Vec<u8> = b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n".to_vec();
    let mut offsets = Vec::with_capacity(objects.len());
    for (i, body) in objects.iter().enumerate() {
        offsets.push(out.len());
        out.extend_from_slice(format!("{} 0 obj\n", i + 1).as_bytes());
        out.extend_from_slice(body);
        out.extend_from_slice(b"\nendobj\n");
    }
    let xref = out.len();
    let mut table = format!("xref\n0 {}\n0000000000 65535 f \n", objects.len() + 1);
    for o in &offsets {
        let _ = writeln!(table, "{o:010} 00000 n ");
    }
    let _ = write!(
        table,
        "trailer\n<< /Size {} /Root 1 0 R /Info 5 0 R >>\nstartxref\n{xref}\n%%EOF\n",
        objects.len() + 1
    );
    out.extend_from_slice(table.as_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_page_of_the_figures_size_with_a_valid_xref() {
        let mut scene = Scene::new((640, 480));
        scene.shapes.push(Shape::Circle {
            centre: (10.0, 10.0),
            radius: 5.0,
            paint: Paint {
                rgb: (0, 114, 178),
                alpha: 0.5,
            },
            width: None,
        });
        let pdf = render(&scene);
        // Offsets count bytes: search the bytes, not a lossy text of them.
        let find = |at: usize, what: &str| pdf[at..].starts_with(what.as_bytes());
        let text = String::from_utf8_lossy(&pdf);
        assert!(find(0, "%PDF-1.4"));
        assert!(text.contains("/MediaBox [0 0 460.8 345.6]"), "6.4 x 4.8 in");
        assert!(text.contains("/A0 << /Type /ExtGState /ca 0.5"));
        let tail = String::from_utf8_lossy(&pdf[pdf.len() - 40..]).to_string();
        let xref_at: usize = tail
            .rsplit("startxref\n")
            .next()
            .and_then(|t| t.lines().next())
            .and_then(|l| l.parse().ok())
            .unwrap();
        assert!(find(xref_at, "xref"));
        let table = String::from_utf8_lossy(&pdf[xref_at..]).to_string();
        for (i, line) in table.lines().skip(3).take(5).enumerate() {
            let off: usize = line[..10].parse().unwrap();
            assert!(find(off, &format!("{} 0 obj", i + 1)), "{line}");
        }
        assert_eq!(render(&scene), pdf, "deterministic");
    }
}
