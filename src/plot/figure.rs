//! One figure, two files: the same drawing code runs on plotters' SVG backend and on its
//! bitmap backend, whose RGB buffer is encoded as PNG with the `png` crate (plotters' own
//! encoder would bring in the `image` crate). Text is laid out and rasterised with the
//! bundled DejaVu Sans subset through plotters' `ab_glyph` feature, so no system font is
//! needed; the SVG names the family `sans-serif` and leaves the glyphs to the viewer.

use super::PlotError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The font of every label (see assets/fonts/LICENSE-DejaVu.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");

/// The family name the figures ask for.
pub const FAMILY: &str = "sans-serif";

fn register_font() -> Result<(), PlotError> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok();
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw("the bundled font does not load".into()))
    }
}

/// A figure: its size in pixels and how to draw it on any backend.
pub trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

/// A drawing error as ours (plotters' errors carry the backend's type).
pub fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The figure as SVG text.
pub fn svg(fig: &impl Figure) -> Result<String, PlotError> {
    register_font()?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, fig.size()).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    Ok(text)
}

/// The figure as PNG bytes (8-bit RGB).
pub fn png(fig: &impl Figure) -> Result<Vec<u8>, PlotError> {
    register_font()?;
    let (w, h) = fig.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    let mut out = Vec::new();
    let mut enc = ::png::Encoder::new(&mut out, w, h);
    enc.set_color(::png::ColorType::Rgb);
    enc.set_depth(::png::BitDepth::Eight);
    let mut writer = enc
        .write_header()
        .map_err(|e| PlotError::Draw(format!("PNG: {e}")))?;
    writer
        .write_image_data(&rgb)
        .map_err(|e| PlotError::Draw(format!("PNG: {e}")))?;
    writer
        .finish()
        .map_err(|e| PlotError::Draw(format!("PNG: {e}")))?;
    Ok(out)
}

/// Write `stem.svg` and `stem.png` into `dir`; returns both paths.
pub fn write(fig: &impl Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    let files = [
        (format!("{stem}.svg"), svg(fig)?.into_bytes()),
        (format!("{stem}.png"), png(fig)?),
    ];
    files
        .into_iter()
        .map(|(name, bytes)| {
            let path = dir.join(name);
            amrlab_engine::experiment::report::write_atomic(&path, &bytes)
                .map_err(|e| PlotError::Io(format!("cannot write {}: {e}", path.display())))?;
            Ok(path)
        })
        .collect()
}

/// Planner i's colour (Tableau 10, cycled): the same planner has the same colour in every
/// figure.
pub fn planner_colour(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
    ];
    C[i % C.len()]
}

/// The series legend every figure draws: a framed, mostly opaque box at `pos`.
pub fn legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    pos: SeriesLabelPosition,
    size: f64,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .label_font(font(size))
        .position(pos)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)
}

/// Label text in the figures' font.
pub fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().into()
}

/// Label text centred above its anchor.
pub fn centred(size: f64) -> TextStyle<'static> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    font(size).pos(Pos::new(HPos::Center, VPos::Bottom))
}

/// A number for a label: 3 significant digits, no exponent for everyday magnitudes.
pub fn short(v: f64) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else if a >= 1e-3 {
        let decimals = (2.0 - a.log10().floor()) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn short_numbers() {
        assert_eq!(short(674.4), "674");
        assert_eq!(short(63.44), "63.4");
        assert_eq!(short(4.9), "4.90");
        assert_eq!(short(0.0785), "0.0785");
        assert_eq!(short(0.5655), "0.566");
        assert_eq!(short(0.000047), "4.70e-5");
        assert_eq!(short(f64::NAN), "n/a");
    }
}
