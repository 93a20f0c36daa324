//! A screen as an SVG picture, colours and all (the README's console screenshot is made
//! this way: `amrlab tui EXP --script KEYS --screen-dump console.svg`). Each run of cells
//! of one style is a `<tspan>` stretched to its columns, so the picture keeps the grid
//! whatever monospace font the viewer has.

use ratatui::buffer::Buffer;
use ratatui::style::{Color, Modifier};
use std::fmt::Write;

/// One cell's size, px.
const CELL_W: f64 = 8.4;
const CELL_H: f64 = 17.0;
const FONT_PX: f64 = 14.0;
const BACKGROUND: &str = "#1c1c1c";
const FOREGROUND: &str = "#d4d4d4";

/// A terminal palette (dark), as the named colours usually render.
fn hex(c: Color) -> Option<String> {
    let named = match c {
        Color::Reset => return None,
        Color::Black => "#000000",
        Color::Red => "#cd3131",
        Color::Green => "#0dbc79",
        Color::Yellow => "#e5e510",
        Color::Blue => "#2472c8",
        Color::Magenta => "#bc3fbc",
        Color::Cyan => "#11a8cd",
        Color::Gray => "#bbbbbb",
        Color::DarkGray => "#666666",
        Color::LightRed => "#f14c4c",
        Color::LightGreen => "#23d18b",
        Color::LightYellow => "#f5f543",
        Color::LightBlue => "#3b8eea",
        Color::LightMagenta => "#d670d6",
        Color::LightCyan => "#29b8db",
        Color::White => "#ffffff",
        Color::Rgb(r, g, b) => return Some(format!("#{r:02x}{g:02x}{b:02x}")),
        Color::Indexed(i) => return Some(format!("#{0:02x}{0:02x}{0:02x}", i)),
    };
    Some(named.to_string())
}

/// A length in px, one decimal at most.
fn px(v: f64) -> String {
    let t = format!("{v:.1}");
    t.strip_suffix(".0").map_or(t.clone(), str::to_string)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A cell's drawn colours and font, reversal applied.
#[derive(PartialEq, Clone)]
struct Look {
    fg: String,
    bg: Option<String>,
    bold: bool,
    dim: bool,
    underline: bool,
}

fn look(cell: &ratatui::buffer::Cell) -> Look {
    let m = cell.modifier;
    let (mut fg, mut bg) = (hex(cell.fg), hex(cell.bg));
    if m.contains(Modifier::REVERSED) {
        let f = fg.take().unwrap_or_else(|| FOREGROUND.into());
        fg = Some(bg.take().unwrap_or_else(|| BACKGROUND.into()));
        bg = Some(f);
    }
    Look {
        fg: fg.unwrap_or_else(|| FOREGROUND.into()),
        bg,
        bold: m.contains(Modifier::BOLD),
        dim: m.contains(Modifier::DIM),
        underline: m.contains(Modifier::UNDERLINED),
    }
}

/// `buf` as an SVG document.
pub fn svg(buf: &Buffer) -> String {
    let a = buf.area;
    let (w, h) = (
        px(f64::from(a.width) * CELL_W),
        px(f64::from(a.height) * CELL_H),
    );
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="'DejaVu Sans Mono', Menlo, Consolas, monospace" font-size="{FONT_PX}">"#
    );
    let _ = writeln!(
        out,
        r#"<rect width="100%" height="100%" fill="{BACKGROUND}"/>"#
    );
    for row in 0..a.height {
        let y = f64::from(row) * CELL_H;
        let cells: Vec<(&ratatui::buffer::Cell, Look)> = (0..a.width)
            .map(|col| {
                let c = &buf[(a.x + col, a.y + row)];
                (c, look(c))
            })
            .collect();
        // Backgrounds, a rectangle per run of one colour.
        let mut col = 0;
        while col < cells.len() {
            let bg = cells[col].1.bg.clone();
            let start = col;
            while col < cells.len() && cells[col].1.bg == bg {
                col += 1;
            }
            if let Some(bg) = bg {
                let _ = writeln!(
                    out,
                    r#"<rect x="{}" y="{}" width="{}" height="{CELL_H}" fill="{bg}"/>"#,
                    px(start as f64 * CELL_W),
                    px(y),
                    px((col - start) as f64 * CELL_W)
                );
            }
        }
        // Text, a stretched span per run of one look; blanks, whose colour shows nowhere,
        // join the run they are in, and are left off its end.
        let base = y + CELL_H * 0.78;
        let _ = write!(out, r#"<text y="{}" xml:space="preserve">"#, px(base));
        let blank = |c: &ratatui::buffer::Cell| c.symbol().trim().is_empty();
        let mut col = 0;
        while col < cells.len() {
            if blank(cells[col].0) {
                col += 1;
                continue;
            }
            let l = cells[col].1.clone();
            let start = col;
            let mut end = col;
            while col < cells.len() && (blank(cells[col].0) || cells[col].1 == l) {
                if !blank(cells[col].0) {
                    end = col + 1;
                }
                col += 1;
            }
            col = end;
            let text: String = cells[start..end].iter().map(|(c, _)| c.symbol()).collect();
            let mut attrs = format!(r#"fill="{}""#, l.fg);
            if l.bold {
                attrs.push_str(r#" font-weight="bold""#);
            }
            if l.dim {
                attrs.push_str(r#" opacity="0.6""#);
            }
            if l.underline {
                attrs.push_str(r#" text-decoration="underline""#);
            }
            let _ = write!(
                out,
                r#"<tspan x="{}" textLength="{}" lengthAdjust="spacingAndGlyphs" {attrs}>{}</tspan>"#,
                px(start as f64 * CELL_W),
                px((end - start) as f64 * CELL_W),
                escape(&text)
            );
        }
        let _ = writeln!(out, "</text>");
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::layout::Rect;
    use ratatui::style::Style;

    #[test]
    fn runs_of_one_look_become_one_span_each() {
        let mut buf = Buffer::empty(Rect::new(0, 0, 10, 1));
        buf.set_string(0, 0, "a b<c", Style::new().fg(Color::Red));
        buf.set_string(6, 0, "de", Style::new().add_modifier(Modifier::REVERSED));
        let s = svg(&buf);
        assert!(s.starts_with("<svg"), "{s}");
        // One span over the blank between `a` and `b`, none for the blank after `c`.
        assert!(
            s.contains(r##"<tspan x="0" textLength="42" lengthAdjust="spacingAndGlyphs" fill="#cd3131">a b&lt;c</tspan>"##),
            "{s}"
        );
        // Reversed: the default colours swapped, the background drawn.
        assert!(
            s.contains(r##"<rect x="50.4" y="0" width="16.8" height="17" fill="#d4d4d4"/>"##),
            "{s}"
        );
        assert!(s.contains(r##"fill="#1c1c1c">de</tspan>"##), "{s}");
        assert_eq!(s.matches("<tspan").count(), 2);
    }
}
