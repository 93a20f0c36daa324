//! The figures' canvas: plotters draws a figure once onto a [`Scene`], a list of the
//! shapes and texts it asked for in figure units (1/100 inch, so a 640 x 480 figure is
//! 6.4 x 4.8 in), and each output format renders that one list: SVG ([`svg`]), PDF
//! ([`pdf`]) and pixels ([`raster`], for PNG and GIF frames) at any DPI. The formats cannot
//! disagree about a figure, and text is set once, by [`text`], for all of them.

pub(crate) mod pdf;
pub(crate) mod raster;
pub(crate) mod svg;
pub(crate) mod text;

use plotters::prelude::{DrawingArea, DrawingBackend, IntoDrawingArea};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontTransform,
    text_anchor::{HPos, VPos},
};

/// Figure units per inch: the DPI at which a figure's pixels are its units.
pub(crate) const UNITS_PER_INCH: f64 = 100.0;

/// A colour with its opacity (0..1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Paint {
    pub rgb: (u8, u8, u8),
    pub alpha: f64,
}

impl From<BackendColor> for Paint {
    fn from(c: BackendColor) -> Self {
        Paint {
            rgb: c.rgb,
            alpha: c.alpha.clamp(0.0, 1.0),
        }
    }
}

pub(crate) type Point = (f64, f64);

/// One thing drawn, in figure units (x right, y down from the top-left corner).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Shape {
    /// An open polyline.
    Stroke {
        points: Vec<Point>,
        paint: Paint,
        width: f64,
    },
    /// A filled polygon.
    Fill {
        points: Vec<Point>,
        paint: Paint,
    },
    Circle {
        centre: Point,
        radius: f64,
        paint: Paint,
        /// The outline's width; `None`: filled.
        width: Option<f64>,
    },
    Text(Text),
}

/// A line of text: where its anchor is and how it hangs from it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Text {
    pub text: String,
    /// The baseline's start, before rotation about `origin`.
    pub baseline: Point,
    /// The point the text turns about (its anchor).
    pub origin: Point,
    /// Clockwise, in degrees (screen y grows down): 0, 90, 180 or 270.
    pub angle: f64,
    pub size: f64,
    pub paint: Paint,
    /// Where the anchor is along the text (what SVG's `text-anchor` says).
    pub h: Anchor,
}

/// Where a text's anchor is along it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Anchor {
    Start,
    Middle,
    End,
}

impl Text {
    /// The layout of the text at its size.
    pub(crate) fn layout(&self) -> text::Layout {
        text::Layout::new(&self.text, self.size)
    }

    /// The text's left end on its baseline, before rotation.
    pub(crate) fn left(&self, width: f64) -> f64 {
        match self.h {
            Anchor::Start => self.baseline.0,
            Anchor::Middle => self.baseline.0 - width / 2.0,
            Anchor::End => self.baseline.0 - width,
        }
    }
}

/// What plotters drew: a figure's size in figure units and its shapes in drawing order.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Scene {
    pub size: (u32, u32),
    pub shapes: Vec<Shape>,
}

impl Scene {
    pub(crate) fn new(size: (u32, u32)) -> Scene {
        Scene {
            size,
            shapes: Vec::new(),
        }
    }

    /// Draw on the scene with plotters.
    pub(crate) fn area(&mut self) -> DrawingArea<&mut Scene, plotters::coord::Shift> {
        self.into_drawing_area()
    }

    fn push(&mut self, s: Shape) {
        let visible = match &s {
            Shape::Stroke { paint, .. }
            | Shape::Fill { paint, .. }
            | Shape::Circle { paint, .. } => paint.alpha > 0.0,
            Shape::Text(t) => t.paint.alpha > 0.0 && !t.text.is_empty(),
        };
        if visible {
            self.shapes.push(s);
        }
    }
}

/// Scenes do not fail.
#[derive(Debug)]
pub(crate) enum Never {}

impl std::fmt::Display for Never {
    fn fmt(&self, _: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {}
    }
}

impl std::error::Error for Never {}

type Done = Result<(), DrawingErrorKind<Never>>;

fn pt(c: BackendCoord) -> Point {
    (f64::from(c.0), f64::from(c.1))
}

/// The centre of the unit square at `c`: plotters' coordinates name pixels, and a line
/// through pixel centres is crisp at 100 DPI and at every whole multiple of it.
fn mid(c: BackendCoord) -> Point {
    (f64::from(c.0) + 0.5, f64::from(c.1) + 0.5)
}

fn width<S: BackendStyle>(s: &S) -> f64 {
    f64::from(s.stroke_width().max(1))
}

impl DrawingBackend for &mut Scene {
    type ErrorType = Never;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Done {
        Ok(())
    }

    fn present(&mut self) -> Done {
        Ok(())
    }

    fn draw_pixel(&mut self, at: BackendCoord, colour: BackendColor) -> Done {
        let (x, y) = pt(at);
        self.push(Shape::Fill {
            points: vec![(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)],
            paint: colour.into(),
        });
        Ok(())
    }

    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, s: &S) -> Done {
        self.push(Shape::Stroke {
            points: vec![mid(from), mid(to)],
            paint: s.color().into(),
            width: width(s),
        });
        Ok(())
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
        fill: bool,
    ) -> Done {
        let ((x0, y0), (x1, y1)) = (pt(a), pt(b));
        let corners = vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
        let paint = s.color().into();
        self.push(if fill {
            Shape::Fill {
                points: corners,
                paint,
            }
        } else {
            let (x0, y0, x1, y1) = (x0 + 0.5, y0 + 0.5, x1 + 0.5, y1 + 0.5);
            let points = vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)];
            Shape::Stroke {
                points,
                paint,
                width: width(s),
            }
        });
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> Done {
        let points: Vec<Point> = path.into_iter().map(mid).collect();
        if points.len() >= 2 {
            self.push(Shape::Stroke {
                points,
                paint: s.color().into(),
                width: width(s),
            });
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        centre: BackendCoord,
        radius: u32,
        s: &S,
        fill: bool,
    ) -> Done {
        self.push(Shape::Circle {
            centre: mid(centre),
            radius: f64::from(radius),
            paint: s.color().into(),
            width: (!fill).then(|| width(s)),
        });
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        s: &S,
    ) -> Done {
        let points: Vec<Point> = vert.into_iter().map(pt).collect();
        if points.len() >= 3 {
            self.push(Shape::Fill {
                points,
                paint: s.color().into(),
            });
        }
        Ok(())
    }

    fn draw_text<T: BackendTextStyle>(&mut self, text: &str, s: &T, pos: BackendCoord) -> Done {
        let size = s.size();
        let layout = text::Layout::new(text, size);
        // Vertical anchors by the font's line box (ascent above the baseline, descent
        // below), as plotters sizes label areas by `estimate_text_size`.
        let anchor = s.anchor();
        let dy = match anchor.v_pos {
            VPos::Top => layout.ascent,
            VPos::Center => (layout.ascent - layout.descent) / 2.0,
            VPos::Bottom => -layout.descent,
        };
        let origin = pt(pos);
        self.push(Shape::Text(Text {
            text: text.to_string(),
            baseline: (origin.0, origin.1 + dy),
            origin,
            angle: match s.transform() {
                FontTransform::None => 0.0,
                FontTransform::Rotate90 => 90.0,
                FontTransform::Rotate180 => 180.0,
                FontTransform::Rotate270 => 270.0,
            },
            size,
            paint: s.color().into(),
            h: match anchor.h_pos {
                HPos::Left => Anchor::Start,
                HPos::Center => Anchor::Middle,
                HPos::Right => Anchor::End,
            },
        }));
        Ok(())
    }

    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        text: &str,
        s: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<Never>> {
        let l = text::Layout::new(text, s.size());
        Ok((l.width.ceil() as u32, l.height().ceil() as u32))
    }
}

/// Rotate `p` clockwise by `angle` degrees about `o` (screen coordinates, y down).
pub(crate) fn rotate(p: Point, o: Point, angle: f64) -> Point {
    if angle == 0.0 {
        return p;
    }
    let (s, c) = angle.to_radians().sin_cos();
    let (dx, dy) = (p.0 - o.0, p.1 - o.1);
    (o.0 + dx * c - dy * s, o.1 + dx * s + dy * c)
}

/// A text's glyph outlines placed in figure units (rotation applied), for the outputs
/// that draw text as shapes.
pub(crate) fn text_outline(t: &Text) -> Vec<text::Segment> {
    use text::Segment::*;
    let layout = t.layout();
    let (x0, y0) = (t.left(layout.width), t.baseline.1);
    let at = |x: f64, y: f64| rotate((x0 + x, y0 + y), t.origin, t.angle);
    layout
        .outline()
        .into_iter()
        .map(|s| match s {
            Move(x, y) => {
                let p = at(x, y);
                Move(p.0, p.1)
            }
            Line(x, y) => {
                let p = at(x, y);
                Line(p.0, p.1)
            }
            Quad(a, b, x, y) => {
                let (c, p) = (at(a, b), at(x, y));
                Quad(c.0, c.1, p.0, p.1)
            }
            Cubic(a, b, c, d, x, y) => {
                let (c1, c2, p) = (at(a, b), at(c, d), at(x, y));
                Cubic(c1.0, c1.1, c2.0, c2.1, p.0, p.1)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn plotters_draws_onto_the_scene() {
        let mut scene = Scene::new((200, 100));
        {
            let root = scene.area();
            root.fill(&WHITE).unwrap();
            root.draw(&plotters::element::Text::new(
                "DMMTQL",
                (10, 20),
                ("sans-serif", 20.0),
            ))
            .unwrap();
            root.draw(&Circle::new((50, 50), 5, RED.filled())).unwrap();
        }
        assert_eq!(scene.shapes.len(), 3);
        let Shape::Text(t) = &scene.shapes[1] else {
            panic!("a text: {:?}", scene.shapes[1]);
        };
        // The anchor is the text's top-left: the baseline sits one ascent below it.
        let l = t.layout();
        assert!((t.baseline.1 - (20.0 + l.ascent)).abs() < 1e-9);
        assert_eq!((t.text.as_str(), t.size), ("DMMTQL", 20.0));
    }

    #[test]
    fn rotation_is_clockwise_on_screen() {
        let p = rotate((1.0, 0.0), (0.0, 0.0), 270.0);
        assert!(p.0.abs() < 1e-12 && (p.1 + 1.0).abs() < 1e-12, "{p:?}: up");
    }
}
