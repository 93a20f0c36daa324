//! One figure, any output: the figure draws itself once onto a [`Scene`] with plotters,
//! and each requested format renders that scene (`--format svg,png,pdf`, `--dpi`,
//! `--size`).

use super::PlotError;
use super::canvas::{Scene, UNITS_PER_INCH, pdf, raster, svg as svg_out};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// A figure: its natural size in figure units (1/100 inch) and how to draw it on an area
/// of any size.
pub trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

/// A drawing error as ours (plotters' errors carry the backend's type).
pub fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A file format of the figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Format {
    Svg,
    Png,
    Pdf,
}

impl Format {
    pub const ALL: [Format; 3] = [Format::Svg, Format::Png, Format::Pdf];

    pub fn extension(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
            Format::Pdf => "pdf",
        }
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Format::ALL
            .into_iter()
            .find(|f| f.extension().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("`{s}` is not a figure format; expected svg, png or pdf"))
    }
}

/// The physical size of a figure, in inches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Size {
    pub width_in: f64,
    pub height_in: f64,
}

/// The bounds of `--size`, in inches: a stamp to a poster.
pub const SIZE_IN: (f64, f64) = (1.0, 40.0);

impl std::str::FromStr for Size {
    type Err = String;
    /// `WxH` in inches, or with a unit: `16x12cm`, `160x120mm`, `6.4x4.8in`.
    fn from_str(s: &str) -> Result<Self, String> {
        let form = || {
            format!(
                "expected WIDTHxHEIGHT in inches, or with a unit cm, mm or in (like 6.4x4.8 or 16x12cm), each {}..={} in; found `{s}`",
                SIZE_IN.0, SIZE_IN.1
            )
        };
        let t = s.trim().to_ascii_lowercase();
        let (body, per_inch) = [("mm", 25.4), ("cm", 2.54), ("in", 1.0)]
            .into_iter()
            .find_map(|(u, k)| t.strip_suffix(u).map(|b| (b.to_string(), k)))
            .unwrap_or((t.clone(), 1.0));
        let (w, h) = body.split_once('x').ok_or_else(form)?;
        let parse = |v: &str| v.trim().parse::<f64>().ok().map(|v| v / per_inch);
        let (Some(w), Some(h)) = (parse(w), parse(h)) else {
            return Err(form());
        };
        let ok = |v: f64| v.is_finite() && (SIZE_IN.0..=SIZE_IN.1).contains(&v);
        if !ok(w) || !ok(h) {
            return Err(form());
        }
        Ok(Size {
            width_in: w,
            height_in: h,
        })
    }
}

impl Size {
    /// The size in figure units.
    pub fn units(self) -> (u32, u32) {
        (
            (self.width_in * UNITS_PER_INCH).round() as u32,
            (self.height_in * UNITS_PER_INCH).round() as u32,
        )
    }
}

/// The bounds of `--dpi`.
pub const DPI: (f64, f64) = (50.0, 1200.0);
/// The most pixels a PNG may have (a 40 x 40 in figure at 300 DPI is 144 Mpx).
pub const MAX_PIXELS: u64 = 150_000_000;

/// Which files each figure becomes.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    pub formats: Vec<Format>,
    /// The PNG's resolution (the SVG and PDF are vectors sized in inches).
    pub dpi: f64,
    /// Every figure at this size, else each at its own.
    pub size: Option<Size>,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            formats: Format::ALL.to_vec(),
            dpi: UNITS_PER_INCH,
            size: None,
        }
    }
}

/// The figure drawn at `size` (figure units), or at its own.
pub(crate) fn scene(fig: &impl Figure, size: Option<(u32, u32)>) -> Result<Scene, PlotError> {
    let mut scene = Scene::new(size.unwrap_or_else(|| fig.size()));
    {
        let root = scene.area();
        fig.draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    Ok(scene)
}

/// The figure as SVG text, at its own size.
pub fn svg(fig: &impl Figure) -> Result<String, PlotError> {
    Ok(svg_out::render(&scene(fig, None)?))
}

/// The bytes of `scene` as `format`.
pub(crate) fn encode(scene: &Scene, format: Format, dpi: f64) -> Result<Vec<u8>, PlotError> {
    Ok(match format {
        Format::Svg => svg_out::render(scene).into_bytes(),
        Format::Pdf => pdf::render(scene),
        Format::Png => {
            let (w, h) = raster::pixel_size(scene, dpi);
            if u64::from(w) * u64::from(h) > MAX_PIXELS {
                return Err(PlotError::BadInput(format!(
                    "a {w} x {h} px PNG is more than {} Mpx: lower --dpi or --size",
                    MAX_PIXELS / 1_000_000
                )));
            }
            raster::png(scene, dpi).map_err(PlotError::Draw)?
        }
    })
}

/// Write `stem.<ext>` for each format into `dir`; returns the paths.
pub fn write(
    fig: &impl Figure,
    dir: &Path,
    stem: &str,
    out: &Output,
) -> Result<Vec<PathBuf>, PlotError> {
    let scene = scene(fig, out.size.map(Size::units))?;
    write_scene(&scene, dir, stem, out)
}

/// Write a drawn scene as every format of `out`.
pub(crate) fn write_scene(
    scene: &Scene,
    dir: &Path,
    stem: &str,
    out: &Output,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = Vec::new();
    for &f in &out.formats {
        let path = dir.join(format!("{stem}.{}", f.extension()));
        save(&path, &encode(scene, f, out.dpi)?)?;
        files.push(path);
    }
    Ok(files)
}

/// Write one file atomically.
pub fn save(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    amrlab_engine::experiment::report::write_atomic(path, bytes)
        .map_err(|e| PlotError::Io(format!("cannot write {}: {e}", path.display())))
}

/// Points to figure units: text sizes are given in points, as in a word processor.
pub fn pt(points: f64) -> f64 {
    points * UNITS_PER_INCH / 72.0
}

/// Text of `points` size in the figures' font (the canvas sets every text in it).
pub fn font(points: f64) -> TextStyle<'static> {
    ("sans-serif", pt(points)).into_font().into()
}

/// Draw `title` centred in a strip across the top of `area`; returns the area under it.
/// (plotters' own caption leaves no room between the title and the plot's top label.)
pub fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let size = pt(11.0);
    let strip = (size * 2.2).round() as u32;
    let (w, _) = area.dim_in_pixel();
    area.draw(&Text::new(
        title.to_string(),
        ((w / 2) as i32, (size * 1.2).round() as i32),
        font(11.0).pos(Pos::new(HPos::Center, VPos::Center)),
    ))
    .map_err(draw_err)?;
    let (_, rest) = area.split_vertically(strip);
    Ok(rest)
}

/// The axes every chart shares: tick labels at 9 pt, axis titles at 9.5 pt, a faint grid
/// at the labelled ticks only.
pub fn house_axes<'m, 'a, 'b, X, Y, DB>(
    mesh: &'m mut plotters::chart::MeshStyle<'a, 'b, X, Y, DB>,
) -> &'m mut plotters::chart::MeshStyle<'a, 'b, X, Y, DB>
where
    X: plotters::coord::ranged1d::Ranged,
    Y: plotters::coord::ranged1d::Ranged,
    DB: DrawingBackend,
{
    mesh.label_style(font(9.0))
        .axis_desc_style(font(9.5))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(TRANSPARENT)
}

/// Label text centred above its anchor.
pub fn centred(points: f64) -> TextStyle<'static> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    font(points).pos(Pos::new(HPos::Center, VPos::Bottom))
}

/// A number for a label: 3 significant digits, no exponent for everyday magnitudes, no
/// "-0".
pub fn short(v: f64) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    let a = v.abs();
    let s = if a < 5e-13 {
        return "0".into();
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
    };
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers() {
        assert_eq!(short(674.4), "674");
        assert_eq!(short(63.44), "63.4");
        assert_eq!(short(4.9), "4.90");
        assert_eq!(short(0.0785), "0.0785");
        assert_eq!(short(0.5655), "0.566");
        assert_eq!(short(0.000047), "4.70e-5");
        assert_eq!(short(-0.4), "-0.400");
        assert_eq!(short(-1e-16), "0");
        assert_eq!(short(f64::NAN), "n/a");
    }

    #[test]
    fn sizes_and_formats_parse() {
        let s: Size = "6.4x4.8".parse().unwrap();
        assert_eq!(s.units(), (640, 480));
        let cm: Size = "16x12cm".parse().unwrap();
        assert!((cm.width_in - 16.0 / 2.54).abs() < 1e-12);
        assert_eq!("89x60mm".parse::<Size>().unwrap().units(), (350, 236));
        for bad in ["6.4", "0.5x3", "6x", "ax4", "6x4px", "100x4"] {
            let e = bad.parse::<Size>().unwrap_err();
            assert!(e.contains("WIDTHxHEIGHT") && e.contains(bad), "{e}");
        }
        assert_eq!("PDF".parse::<Format>(), Ok(Format::Pdf));
        assert!(
            "jpeg"
                .parse::<Format>()
                .unwrap_err()
                .contains("svg, png or pdf")
        );
    }
}
