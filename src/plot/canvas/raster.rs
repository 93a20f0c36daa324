//! A scene in pixels, anti-aliased (tiny-skia), at any DPI: the figure's units scaled by
//! DPI / 100, text filled from its glyph outlines.

use super::{Paint, Point, Scene, Shape, UNITS_PER_INCH, text::Segment, text_outline};
use tiny_skia::{FillRule, LineJoin, PathBuilder, Pixmap, Stroke, Transform};

/// The pixel size of a scene at `dpi`.
pub(crate) fn pixel_size(scene: &Scene, dpi: f64) -> (u32, u32) {
    let s = dpi / UNITS_PER_INCH;
    (
        (f64::from(scene.size.0) * s).round().max(1.0) as u32,
        (f64::from(scene.size.1) * s).round().max(1.0) as u32,
    )
}

fn paint(p: &Paint) -> tiny_skia::Paint<'static> {
    let mut out = tiny_skia::Paint::default();
    let a = (p.alpha * 255.0).round() as u8;
    out.set_color_rgba8(p.rgb.0, p.rgb.1, p.rgb.2, a);
    out.anti_alias = true;
    out
}

fn polyline(points: &[Point], close: bool) -> Option<tiny_skia::Path> {
    let mut pb = PathBuilder::new();
    let (first, rest) = points.split_first()?;
    pb.move_to(first.0 as f32, first.1 as f32);
    for p in rest {
        pb.line_to(p.0 as f32, p.1 as f32);
    }
    if close {
        pb.close();
    }
    pb.finish()
}

fn outline(segments: &[Segment]) -> Option<tiny_skia::Path> {
    let mut pb = PathBuilder::new();
    for s in segments {
        match *s {
            Segment::Move(x, y) => {
                if !pb.is_empty() {
                    pb.close();
                }
                pb.move_to(x as f32, y as f32);
            }
            Segment::Line(x, y) => pb.line_to(x as f32, y as f32),
            Segment::Quad(a, b, x, y) => pb.quad_to(a as f32, b as f32, x as f32, y as f32),
            Segment::Cubic(a, b, c, d, x, y) => {
                pb.cubic_to(a as f32, b as f32, c as f32, d as f32, x as f32, y as f32)
            }
        }
    }
    if !pb.is_empty() {
        pb.close();
    }
    pb.finish()
}

/// Render the scene at `dpi`; `None` when the pixel size is zero or too large to allocate.
pub(crate) fn render(scene: &Scene, dpi: f64) -> Option<Pixmap> {
    let (w, h) = pixel_size(scene, dpi);
    let mut pixmap = Pixmap::new(w, h)?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let s = (dpi / UNITS_PER_INCH) as f32;
    let t = Transform::from_scale(s, s);
    for shape in &scene.shapes {
        match shape {
            Shape::Stroke {
                points,
                paint: p,
                width,
            } => {
                if let Some(path) = polyline(points, false) {
                    let stroke = Stroke {
                        width: *width as f32,
                        line_join: LineJoin::Round,
                        ..Stroke::default()
                    };
                    pixmap.stroke_path(&path, &paint(p), &stroke, t, None);
                }
            }
            Shape::Fill { points, paint: p } => {
                if let Some(path) = polyline(points, true) {
                    pixmap.fill_path(&path, &paint(p), FillRule::Winding, t, None);
                }
            }
            Shape::Circle {
                centre,
                radius,
                paint: p,
                width,
            } => {
                let Some(path) =
                    PathBuilder::from_circle(centre.0 as f32, centre.1 as f32, *radius as f32)
                else {
                    continue;
                };
                match width {
                    None => pixmap.fill_path(&path, &paint(p), FillRule::Winding, t, None),
                    Some(w) => {
                        let stroke = Stroke {
                            width: *w as f32,
                            ..Stroke::default()
                        };
                        pixmap.stroke_path(&path, &paint(p), &stroke, t, None);
                    }
                }
            }
            Shape::Text(text) => {
                if let Some(path) = outline(&text_outline(text)) {
                    pixmap.fill_path(&path, &paint(&text.paint), FillRule::Winding, t, None);
                }
            }
        }
    }
    Some(pixmap)
}

/// The pixels as 8-bit RGB (the background is opaque white, so nothing is lost).
pub(crate) fn rgb(pixmap: &Pixmap) -> Vec<u8> {
    pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// The scene as a PNG at `dpi`, with the DPI recorded in its pHYs chunk.
pub(crate) fn png(scene: &Scene, dpi: f64) -> Result<Vec<u8>, String> {
    let pixmap = render(scene, dpi).ok_or_else(|| {
        let (w, h) = pixel_size(scene, dpi);
        format!("a {w} x {h} px image is too large to draw")
    })?;
    let mut out = Vec::new();
    let mut enc = ::png::Encoder::new(&mut out, pixmap.width(), pixmap.height());
    enc.set_color(::png::ColorType::Rgb);
    enc.set_depth(::png::BitDepth::Eight);
    let per_metre = (dpi / 0.0254).round() as u32;
    enc.set_pixel_dims(Some(::png::PixelDimensions {
        xppu: per_metre,
        yppu: per_metre,
        unit: ::png::Unit::Meter,
    }));
    let mut writer = enc.write_header().map_err(|e| format!("PNG: {e}"))?;
    writer
        .write_image_data(&rgb(&pixmap))
        .map_err(|e| format!("PNG: {e}"))?;
    writer.finish().map_err(|e| format!("PNG: {e}"))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ink columns of a text rendered at `dpi`: where the glyphs put pixels.
    fn ink(text: &str, dpi: f64) -> Vec<bool> {
        let mut scene = Scene::new((300, 40));
        {
            let root = scene.area();
            root.draw(&plotters::element::Text::new(
                text.to_string(),
                (10, 5),
                ("sans-serif", 20.0),
            ))
            .unwrap();
        }
        let px = render(&scene, dpi).unwrap();
        let (w, h) = (px.width() as usize, px.height() as usize);
        let rgb = rgb(&px);
        (0..w)
            .map(|x| (0..h).any(|y| rgb[(y * w + x) * 3] < 128))
            .collect()
    }

    /// The blank runs between inked columns.
    fn gaps(cols: &[bool]) -> Vec<usize> {
        let first = cols.iter().position(|&c| c).unwrap();
        let last = cols.iter().rposition(|&c| c).unwrap();
        let mut gaps = Vec::new();
        let mut run = 0;
        for &c in &cols[first..=last] {
            if c {
                if run > 0 {
                    gaps.push(run);
                }
                run = 0;
            } else {
                run += 1;
            }
        }
        gaps
    }

    /// Each glyph sits at its pen position: a repeated letter repeats its gap (plotters'
    /// own text path dropped the side bearings and rounded every pen position down), and
    /// at 300 DPI every gap is three times the one at 100 DPI.
    #[test]
    fn letters_sit_at_their_pen_positions() {
        for dpi in [100.0, 300.0] {
            for word in ["MMMMM", "lllll", "DDDDD"] {
                let g = gaps(&ink(word, dpi));
                assert_eq!(g.len(), 4, "{word} at {dpi} DPI: {g:?}");
                let (lo, hi) = (g.iter().min().unwrap(), g.iter().max().unwrap());
                assert!(hi - lo <= 1, "{word} at {dpi} DPI: uneven gaps {g:?}");
            }
        }
        let (a, b) = (gaps(&ink("DMMTQL", 100.0)), gaps(&ink("DMMTQL", 300.0)));
        assert_eq!(a.len(), b.len(), "{a:?} {b:?}");
        for (x, y) in a.iter().zip(&b) {
            assert!((3 * x).abs_diff(*y) <= 3, "100 DPI {a:?}, 300 DPI {b:?}");
        }
    }

    #[test]
    fn png_has_the_size_and_dpi() {
        let scene = Scene::new((640, 480));
        let bytes = png(&scene, 300.0).unwrap();
        let reader = ::png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), (1920, 1440));
        let dims = info.pixel_dims.unwrap();
        assert_eq!(dims.xppu, 11811, "300 DPI in pixels per metre");
    }
}
