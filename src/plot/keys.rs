//! A figure-wide key: symbols and their labels in rows under the panels (one key for all
//! the panels of a figure, rather than a box over each map).

use super::PlotError;
use super::canvas::text::Layout;
use super::figure::{draw_err, font, pt};
use plotters::coord::Shift;
use plotters::prelude::*;

/// How an entry looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Symbol {
    Line {
        colour: RGBColor,
        width: u32,
        dashed: bool,
    },
    Dot {
        colour: RGBColor,
        radius: u32,
    },
    Ring {
        colour: RGBColor,
        radius: u32,
    },
    Square(RGBColor),
    Cross(RGBColor),
    Triangle(RGBColor),
    /// The paper's value: a white diamond outlined in black.
    Diamond,
    /// No symbol: a line of text that explains what the figure marks in words.
    Text,
}

impl Symbol {
    /// Draw the symbol centred on `at` (pixels of the area), at most 22 wide.
    pub fn draw<DB: DrawingBackend>(
        self,
        area: &DrawingArea<DB, Shift>,
        at: (i32, i32),
    ) -> Result<(), PlotError> {
        let (x, y) = at;
        match self {
            Symbol::Line {
                colour,
                width,
                dashed,
            } => {
                let style = colour.stroke_width(width);
                if dashed {
                    for k in 0..3 {
                        let x0 = x - 11 + 8 * k;
                        area.draw(&PathElement::new([(x0, y), (x0 + 5, y)], style))
                            .map_err(draw_err)?;
                    }
                } else {
                    area.draw(&PathElement::new([(x - 11, y), (x + 11, y)], style))
                        .map_err(draw_err)?;
                }
            }
            Symbol::Dot { colour, radius } => {
                area.draw(&Circle::new(at, radius, colour.filled()))
                    .map_err(draw_err)?;
            }
            Symbol::Ring { colour, radius } => {
                area.draw(&Circle::new(at, radius, colour.stroke_width(2)))
                    .map_err(draw_err)?;
            }
            Symbol::Square(colour) => {
                area.draw(&Rectangle::new(
                    [(x - 6, y - 6), (x + 6, y + 6)],
                    colour.filled(),
                ))
                .map_err(draw_err)?;
            }
            Symbol::Cross(colour) => {
                area.draw(&Cross::new(at, 5, colour.stroke_width(3)))
                    .map_err(draw_err)?;
            }
            Symbol::Diamond => {
                let c = [(x, y - 7), (x + 7, y), (x, y + 7), (x - 7, y)];
                area.draw(&Polygon::new(c.to_vec(), WHITE.filled()))
                    .map_err(draw_err)?;
                area.draw(&PathElement::new(
                    [c[0], c[1], c[2], c[3], c[0]],
                    BLACK.stroke_width(2),
                ))
                .map_err(draw_err)?;
            }
            Symbol::Triangle(colour) => {
                area.draw(&TriangleMarker::new(at, 7, colour.filled()))
                    .map_err(draw_err)?;
            }
            Symbol::Text => {}
        }
        Ok(())
    }
}

/// The size of the key's text, in points.
const TEXT_PT: f64 = 8.5;
const SYMBOL_W: i32 = 28;
const GAP: i32 = 18;

/// The rows of entries that fit in `width` units (measured as the canvas sets the text).
fn rows(entries: &[(Symbol, String)], width: i32) -> Vec<Vec<(usize, i32)>> {
    let mut rows: Vec<Vec<(usize, i32)>> = vec![Vec::new()];
    let mut used = 0;
    for (i, (_, label)) in entries.iter().enumerate() {
        let w = Layout::new(label, pt(TEXT_PT)).width.ceil() as i32 + SYMBOL_W;
        let last = rows.last_mut().expect("one row at least");
        if !last.is_empty() && used + GAP + w > width {
            rows.push(vec![(i, w)]);
            used = w;
        } else {
            used += if last.is_empty() { w } else { GAP + w };
            last.push((i, w));
        }
    }
    rows
}

/// The height a key of `entries` needs across `width` units.
pub fn height(entries: &[(Symbol, String)], width: u32) -> u32 {
    if entries.is_empty() {
        return 0;
    }
    rows(entries, width as i32 - 16).len() as u32 * row_height() + 8
}

fn row_height() -> u32 {
    pt(TEXT_PT).ceil() as u32 + 10
}

/// Draw the entries centred in rows across `area`.
pub fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Symbol, String)],
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let rh = row_height() as i32;
    for (r, row) in rows(entries, w as i32 - 16).iter().enumerate() {
        let total: i32 = row.iter().map(|(_, w)| w).sum::<i32>() + GAP * (row.len() as i32 - 1);
        let mut x = (w as i32 - total) / 2;
        let y = 4 + r as i32 * rh + rh / 2;
        for &(i, width) in row {
            let (symbol, label) = &entries[i];
            symbol.draw(area, (x + 11, y))?;
            let style = font(TEXT_PT).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            ));
            area.draw(&Text::new(label.clone(), (x + SYMBOL_W, y), style))
                .map_err(draw_err)?;
            x += width + GAP;
        }
    }
    Ok(())
}

/// The entries one per line in a framed box in the upper left corner of `area` (a chart's
/// plotting area), sized by the canvas' own text measure (plotters' own legend box is
/// sized by a guess at the text's width).
pub fn boxed<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Symbol, String)],
) -> Result<(), PlotError> {
    if entries.is_empty() {
        return Ok(());
    }
    let rh = row_height() as i32;
    let text_w = entries
        .iter()
        .map(|(_, l)| Layout::new(l, pt(TEXT_PT)).width.ceil() as i32)
        .max()
        .unwrap_or(0);
    let (w, h) = (text_w + SYMBOL_W + 16, rh * entries.len() as i32 + 8);
    let (x0, y0) = (10, 10);
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        WHITE.mix(0.9).filled(),
    ))
    .map_err(draw_err)?;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        RGBColor(150, 150, 150).stroke_width(1),
    ))
    .map_err(draw_err)?;
    let style = font(TEXT_PT).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Center,
    ));
    for (i, (symbol, label)) in entries.iter().enumerate() {
        let y = y0 + 4 + i as i32 * rh + rh / 2;
        symbol.draw(area, (x0 + 8 + 11, y))?;
        area.draw(&Text::new(
            label.clone(),
            (x0 + 8 + SYMBOL_W, y),
            style.clone(),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}
