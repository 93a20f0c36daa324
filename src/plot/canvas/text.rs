//! Text set in the bundled DejaVu Sans subset (assets/fonts/LICENSE-DejaVu.txt), the same
//! way for every output: each glyph is placed at its pen position (the advances and kerning
//! of the font, in unrounded units) and drawn from its outline, so a PNG, a GIF frame and a
//! PDF show the same letters in the same places, and the SVG's text boxes are measured with
//! the metrics the viewer's DejaVu Sans uses.
//!
//! plotters' own `ab_glyph` text path dropped each glyph's left side bearing (it placed the
//! glyph's ink box, not its origin, at the pen) and rounded every pen position down to a
//! whole pixel, which spread some letter pairs ("DMM TQL") and squeezed others; laying the
//! text out here and drawing outlines replaces it.

use ab_glyph::{Font, FontRef, GlyphId, OutlineCurve};
use std::sync::LazyLock;

static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans-subset.ttf");

/// The family name the SVG asks for first (a viewer without it falls back to sans-serif).
pub(crate) const FAMILY: &str = "DejaVu Sans, sans-serif";

static FONT: LazyLock<FontRef<'static>> = LazyLock::new(|| {
    // The bundled file is a build input: a broken one fails every figure test at once.
    FontRef::try_from_slice(FONT_BYTES).expect("the bundled font parses")
});

/// One segment of a glyph outline in text coordinates (x right, y down, the baseline at
/// y = 0, the text's origin at x = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Segment {
    Move(f64, f64),
    Line(f64, f64),
    Quad(f64, f64, f64, f64),
    Cubic(f64, f64, f64, f64, f64, f64),
}

/// A line of text laid out at `size` (its em, in the figure's units).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Layout {
    /// Pen x of each glyph, from the text's origin.
    pub glyphs: Vec<(GlyphId, f64)>,
    pub width: f64,
    /// Above the baseline (positive) and below it (positive), of the font, not the text.
    pub ascent: f64,
    pub descent: f64,
    /// Units per em scaled to `size`.
    scale: f64,
}

impl Layout {
    pub(crate) fn new(text: &str, size: f64) -> Layout {
        let font = &*FONT;
        let scale = size / f64::from(font.units_per_em().unwrap_or(2048.0));
        let mut glyphs = Vec::with_capacity(text.len());
        let mut pen = 0.0f64;
        let mut prev: Option<GlyphId> = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                pen += f64::from(font.kern_unscaled(p, id)) * scale;
            }
            glyphs.push((id, pen));
            pen += f64::from(font.h_advance_unscaled(id)) * scale;
            prev = Some(id);
        }
        Layout {
            glyphs,
            width: pen,
            ascent: f64::from(font.ascent_unscaled()) * scale,
            descent: -f64::from(font.descent_unscaled()) * scale,
            scale,
        }
    }

    /// The height of the line: ascent plus descent.
    pub(crate) fn height(&self) -> f64 {
        self.ascent + self.descent
    }

    /// The outlines of every glyph, in text coordinates; contours are closed by the caller
    /// at each `Move` and at the end.
    pub(crate) fn outline(&self) -> Vec<Segment> {
        let font = &*FONT;
        let s = self.scale;
        let mut out = Vec::new();
        for &(id, pen) in &self.glyphs {
            let Some(outline) = font.outline(id) else {
                continue;
            };
            // The font's y grows upward; the figures' y grows downward.
            let p = |q: ab_glyph::Point| (pen + f64::from(q.x) * s, -f64::from(q.y) * s);
            let mut last: Option<(f64, f64)> = None;
            for curve in &outline.curves {
                let (start, seg) = match *curve {
                    OutlineCurve::Line(a, b) => {
                        let b = p(b);
                        (p(a), Segment::Line(b.0, b.1))
                    }
                    OutlineCurve::Quad(a, c, b) => {
                        let (c, b) = (p(c), p(b));
                        (p(a), Segment::Quad(c.0, c.1, b.0, b.1))
                    }
                    OutlineCurve::Cubic(a, c1, c2, b) => {
                        let (c1, c2, b) = (p(c1), p(c2), p(b));
                        (p(a), Segment::Cubic(c1.0, c1.1, c2.0, c2.1, b.0, b.1))
                    }
                };
                if last.is_none_or(|l| (l.0 - start.0).abs() > 1e-9 || (l.1 - start.1).abs() > 1e-9)
                {
                    out.push(Segment::Move(start.0, start.1));
                }
                last = Some(match seg {
                    Segment::Line(x, y) | Segment::Quad(_, _, x, y) => (x, y),
                    Segment::Cubic(_, _, _, _, x, y) => (x, y),
                    Segment::Move(x, y) => (x, y),
                });
                out.push(seg);
            }
        }
        out
    }
}

/// Whether the bundled font has a glyph for `c` (else it draws the empty box of glyph 0).
#[cfg(test)]
pub(crate) fn covers(c: char) -> bool {
    FONT.glyph_id(c).0 != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pen advances by the font's own widths: "DMMTQL" is the sum of its glyphs'
    /// advances and kerning, with no gap of a rounded pixel between any pair.
    #[test]
    fn pen_positions_are_the_fonts_advances() {
        let l = Layout::new("DMMTQL", 1000.0);
        let font = &*FONT;
        let upem = f64::from(font.units_per_em().unwrap());
        let adv = |c| f64::from(font.h_advance_unscaled(font.glyph_id(c))) * 1000.0 / upem;
        assert!((l.glyphs[1].1 - adv('D')).abs() < 1e-9);
        let gaps: Vec<f64> = l.glyphs.windows(2).map(|w| w[1].1 - w[0].1).collect();
        // M to M and M to T step by M's advance (DejaVu has no kerning for these pairs).
        assert!((gaps[1] - adv('M')).abs() < 1e-9 && (gaps[2] - adv('M')).abs() < 1e-9);
        assert!((l.width - "DMMTQL".chars().map(adv).sum::<f64>()).abs() < 1e-6);
        // Text scales linearly: no per-glyph rounding.
        let small = Layout::new("DMMTQL", 10.0);
        assert!((small.width * 100.0 - l.width).abs() < 1e-6);
    }

    #[test]
    fn the_font_covers_the_figures_characters() {
        for c in (' '..='~').chain("±µ×–·°²…".chars()) {
            assert!(covers(c), "the bundled font has no glyph for {c:?}");
        }
    }

    #[test]
    fn outlines_start_each_contour_with_a_move() {
        let o = Layout::new("o", 10.0).outline();
        let moves = o.iter().filter(|s| matches!(s, Segment::Move(..))).count();
        assert_eq!(moves, 2, "an o has an outer and an inner contour");
        assert!(matches!(o[0], Segment::Move(..)));
    }
}
