//! A scene as SVG: sized in inches (so a viewer or a LaTeX import shows it at its
//! physical size), text as `<text>` in DejaVu Sans (editable in a vector editor), placed
//! by the same layout that sets the PNG's and the PDF's glyphs.

use super::{Anchor, Paint, Point, Scene, Shape, Text, UNITS_PER_INCH, text};
use std::fmt::Write;

/// A number for an attribute: at most two decimals, no trailing zeros.
fn num(v: f64) -> String {
    let s = format!("{:.2}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

fn colour(p: &Paint) -> String {
    format!("#{:02x}{:02x}{:02x}", p.rgb.0, p.rgb.1, p.rgb.2)
}

fn opacity(attr: &str, p: &Paint) -> String {
    if p.alpha >= 1.0 {
        String::new()
    } else {
        format!(r#" {attr}="{}""#, num(p.alpha))
    }
}

fn points(ps: &[Point]) -> String {
    let mut s = String::new();
    for (i, p) in ps.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{},{}", num(p.0), num(p.1));
    }
    s
}

pub(crate) fn escape(t: &str) -> String {
    let mut s = String::with_capacity(t.len());
    for c in t.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            c => s.push(c),
        }
    }
    s
}

/// The axis-aligned rectangle of four corners, as (x, y, w, h).
fn as_rect(ps: &[Point]) -> Option<(f64, f64, f64, f64)> {
    let [a, b, c, d] = ps else { return None };
    let aligned = (a.1 == b.1 && b.0 == c.0 && c.1 == d.1 && d.0 == a.0)
        || (a.0 == b.0 && b.1 == c.1 && c.0 == d.0 && d.1 == a.1);
    if !aligned {
        return None;
    }
    let (x0, x1) = (a.0.min(c.0), a.0.max(c.0));
    let (y0, y1) = (a.1.min(c.1), a.1.max(c.1));
    Some((x0, y0, x1 - x0, y1 - y0))
}

fn text_element(t: &Text) -> String {
    let anchor = match t.h {
        Anchor::Start => "start",
        Anchor::Middle => "middle",
        Anchor::End => "end",
    };
    let rotate = if t.angle == 0.0 {
        String::new()
    } else {
        format!(
            r#" transform="rotate({} {} {})""#,
            num(t.angle),
            num(t.origin.0),
            num(t.origin.1)
        )
    };
    format!(
        r#"<text x="{}" y="{}" font-family="{}" font-size="{}" text-anchor="{anchor}" fill="{}"{}{rotate}>{}</text>"#,
        num(t.baseline.0),
        num(t.baseline.1),
        text::FAMILY,
        num(t.size),
        colour(&t.paint),
        opacity("fill-opacity", &t.paint),
        escape(&t.text)
    )
}

/// The scene as an SVG document.
pub(crate) fn render(scene: &Scene) -> String {
    let (w, h) = scene.size;
    let mut out = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}in" height="{}in" viewBox="0 0 {w} {h}">"#,
        num(f64::from(w) / UNITS_PER_INCH),
        num(f64::from(h) / UNITS_PER_INCH),
    );
    out.push('\n');
    for s in &scene.shapes {
        let line = match s {
            Shape::Stroke {
                points: ps,
                paint,
                width,
            } => format!(
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{}" stroke-linejoin="round"{}/>"#,
                points(ps),
                colour(paint),
                num(*width),
                opacity("stroke-opacity", paint)
            ),
            Shape::Fill { points: ps, paint } => match as_rect(ps) {
                Some((x, y, w, h)) => format!(
                    r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{}"{}/>"#,
                    num(x),
                    num(y),
                    num(w),
                    num(h),
                    colour(paint),
                    opacity("fill-opacity", paint)
                ),
                None => format!(
                    r#"<polygon points="{}" fill="{}"{}/>"#,
                    points(ps),
                    colour(paint),
                    opacity("fill-opacity", paint)
                ),
            },
            Shape::Circle {
                centre,
                radius,
                paint,
                width,
            } => {
                let look = match width {
                    None => format!(
                        r#"fill="{}"{}"#,
                        colour(paint),
                        opacity("fill-opacity", paint)
                    ),
                    Some(w) => format!(
                        r#"fill="none" stroke="{}" stroke-width="{}"{}"#,
                        colour(paint),
                        num(*w),
                        opacity("stroke-opacity", paint)
                    ),
                };
                format!(
                    r#"<circle cx="{}" cy="{}" r="{}" {look}/>"#,
                    num(centre.0),
                    num(centre.1),
                    num(*radius)
                )
            }
            Shape::Text(t) => text_element(t),
        };
        out.push_str(&line);
        out.push('\n');
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_rects() {
        assert_eq!(
            (num(3.0), num(2.50), num(-0.001)),
            ("3".into(), "2.5".into(), "0".into())
        );
        let sq = [(1.0, 2.0), (4.0, 2.0), (4.0, 6.0), (1.0, 6.0)];
        assert_eq!(as_rect(&sq), Some((1.0, 2.0, 3.0, 4.0)));
        assert_eq!(
            as_rect(&[(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (1.0, -1.0)]),
            None
        );
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
