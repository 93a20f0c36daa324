//! Drawing a map: the grid, the patrol lines, each planner's planned path in its colour
//! with the trail its robot travelled beside it, and the moving layers of [`GridOverlay`]
//! (robots with heading, dynamic obstacles, distorted cells, virtual target). The map
//! panel (`map.rs`) and the browser's thumbnail draw through [`render`].
//!
//! Two densities: level 0 draws each map cell as two screen columns with a glyph; level
//! k >= 1 draws each half of a screen cell (upper / lower half block) as a k x k block
//! of map cells, an obstacle if any of them is blocked, so a 512 x 512 map fits a
//! 110 x 52 panel at k = 5. Point marks (start, goal, robots, ...) are drawn on top as
//! characters in both densities.

use crate::tui::overlay::{GridOverlay, heading_arrow, segment_cells};
use crate::tui::theme;
use amrlab_engine::grid::{Cell, Grid};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use std::borrow::Cow;

/// A planner's layer: its planned path, and the trail its robot travelled, drawn beside
/// the path (the second column of a cell; under it when scaled), so it never hides it.
pub struct PathLayer<'a> {
    pub cells: Cow<'a, [Cell]>,
    pub colour: Color,
    pub glyph: char,
    /// Cell units; empty when nothing was driven.
    pub trail: Cow<'a, [(f64, f64)]>,
}

/// Everything one map shows, borrowed.
pub struct GridView<'a> {
    pub grid: &'a Grid,
    pub start: Option<Cell>,
    pub goal: Option<Cell>,
    /// The dynamic obstacles' patrol way-points, cell units (drawn while learning too).
    pub patrols: &'a [Vec<(f64, f64)>],
    /// Bottom first: the selected planner goes last, so its path and trail are on top.
    pub paths: &'a [PathLayer<'a>],
    pub overlay: &'a GridOverlay,
    /// 0: glyphs; k >= 1: k x k cells per half block.
    pub level: u32,
    /// Requested top-left map cell (clamped when drawn).
    pub scroll: (i32, i32),
}

/// The most detailed level at which the whole `gw x gh` map fits `w x h` screen cells.
pub fn fit_level(gw: usize, gh: usize, w: u16, h: u16) -> u32 {
    let (w, h) = (usize::from(w.max(1)), usize::from(h.max(1)));
    if gw * 2 <= w && gh <= h {
        return 0;
    }
    let mut k = 1usize;
    while gw.div_ceil(k) > w || gh.div_ceil(k) > 2 * h {
        k += 1;
    }
    k as u32
}

/// Map cells visible across and down at `level` in `w x h` screen cells.
pub fn visible_cells(level: u32, w: u16, h: u16) -> (i32, i32) {
    if level == 0 {
        (i32::from(w / 2), i32::from(h))
    } else {
        let k = level as i32;
        (i32::from(w) * k, i32::from(h) * 2 * k)
    }
}

/// The map cells a `w x h` panel shows at `level` from the requested top-left `scroll`:
/// (first x, first y, cells across, cells down), clamped to the map.
pub fn viewport(
    grid: &Grid,
    level: u32,
    scroll: (i32, i32),
    w: u16,
    h: u16,
) -> (i32, i32, i32, i32) {
    let (gw, gh) = (grid.width() as i32, grid.height() as i32);
    let (vw, vh) = visible_cells(level, w, h);
    let (vw, vh) = (vw.min(gw), vh.min(gh));
    let ox = scroll.0.clamp(0, (gw - vw).max(0));
    let oy = scroll.1.clamp(0, (gh - vh).max(0));
    (ox, oy, vw, vh)
}

/// Where the drawing goes: the clamped viewport and the centring pad.
struct Canvas<'b> {
    buf: &'b mut Buffer,
    level: u32,
    /// First visible map cell.
    ox: i32,
    oy: i32,
    /// Visible map cells.
    vw: i32,
    vh: i32,
    /// Screen origin of map cell (ox, oy).
    sx: u16,
    sy: u16,
    /// Screen columns and rows used.
    cols: u16,
    rows: u16,
    /// Half-block pixels (level >= 1): cols x (2 rows), colour or nothing.
    px: Vec<Option<Color>>,
}

impl Canvas<'_> {
    fn visible(&self, c: Cell) -> bool {
        c.x >= self.ox && c.y >= self.oy && c.x < self.ox + self.vw && c.y < self.oy + self.vh
    }

    /// Screen position of a map cell (the first column at level 0).
    fn screen(&self, c: Cell) -> Option<(u16, u16)> {
        if !self.visible(c) {
            return None;
        }
        let (dx, dy) = (c.x - self.ox, c.y - self.oy);
        let (col, row) = if self.level == 0 {
            (dx * 2, dy)
        } else {
            let k = self.level as i32;
            (dx / k, dy / (2 * k))
        };
        let (col, row) = (col as u16, row as u16);
        (col < self.cols && row < self.rows).then(|| (self.sx + col, self.sy + row))
    }

    /// A layer cell: at level 0 a glyph in the first column (and, for `wide` area
    /// layers such as distorted cells, the second column too, so a path drawn over it
    /// still shows the area beside its glyph); a coloured pixel when scaled.
    fn fill(&mut self, c: Cell, glyph: char, colour: Color, wide: bool) {
        if self.level == 0 {
            if let Some((x, y)) = self.screen(c) {
                self.buf[(x, y)].set_char(glyph).set_fg(colour);
                if wide {
                    self.buf[(x + 1, y)].set_char(glyph).set_fg(colour);
                }
            }
        } else if self.visible(c) {
            let k = self.level as i32;
            let (px, py) = ((c.x - self.ox) / k, (c.y - self.oy) / k);
            let i = py as usize * usize::from(self.cols) + px as usize;
            if (px as u16) < self.cols
                && let Some(p) = self.px.get_mut(i)
            {
                *p = Some(colour);
            }
        }
    }

    /// A trail cell: at level 0 the second column of the cell, beside whatever the
    /// first holds (a path's glyph stays readable); a pixel when scaled.
    fn trail(&mut self, c: Cell) {
        if self.level == 0 {
            if let Some((x, y)) = self.screen(c) {
                self.buf[(x + 1, y)]
                    .set_char(theme::G_TRAJECTORY)
                    .set_fg(theme::TRAJECTORY);
            }
        } else {
            self.fill(c, theme::G_TRAJECTORY, theme::TRAJECTORY, false);
        }
    }

    /// A point mark: a character in both densities.
    fn mark(&mut self, c: Cell, ch: char, colour: Color) {
        if let Some((x, y)) = self.screen(c) {
            let cell = &mut self.buf[(x, y)];
            cell.set_char(ch).set_fg(colour).set_bg(Color::Reset);
        }
    }

    /// Turn the half-block pixels into characters.
    fn flush(&mut self) {
        if self.level == 0 {
            return;
        }
        let cols = usize::from(self.cols);
        for row in 0..self.rows {
            for col in 0..self.cols {
                let top = self.px[usize::from(row) * 2 * cols + usize::from(col)];
                let bottom = self.px[(usize::from(row) * 2 + 1) * cols + usize::from(col)];
                let cell = &mut self.buf[(self.sx + col, self.sy + row)];
                // Sparse obstacles shade a cell that nothing else fills ('░'), so they
                // read as clutter in text dumps too; next to a solid half they are empty.
                let sparse = |p: Option<Color>| p == Some(theme::OBSTACLE_SPARSE);
                let any_sparse = sparse(top) || sparse(bottom);
                let top = top.filter(|_| !sparse(top));
                let bottom = bottom.filter(|_| !sparse(bottom));
                if any_sparse && top.is_none() && bottom.is_none() {
                    cell.set_char('░').set_fg(theme::OBSTACLE_SPARSE);
                    continue;
                }
                match (top, bottom) {
                    (None, None) => {
                        cell.set_char(' ');
                    }
                    (Some(t), Some(b)) if t == b => {
                        cell.set_char('█').set_fg(t);
                    }
                    (Some(t), None) => {
                        cell.set_char('▀').set_fg(t);
                    }
                    (None, Some(b)) => {
                        cell.set_char('▄').set_fg(b);
                    }
                    (Some(t), Some(b)) => {
                        cell.set_char('▀').set_fg(t).set_bg(b);
                    }
                }
            }
        }
    }
}

/// Draw `view` into `area` of `buf`.
pub fn render(view: &GridView, area: Rect, buf: &mut Buffer) {
    buf.set_style(area, Style::reset());
    for y in area.top()..area.bottom() {
        for x in area.left()..area.right() {
            buf[(x, y)].set_char(' ');
        }
    }
    if area.width < 2 || area.height < 1 {
        return;
    }
    let grid = view.grid;
    let (ox, oy, vw, vh) = viewport(grid, view.level, view.scroll, area.width, area.height);
    let (cols, rows) = if view.level == 0 {
        (vw * 2, vh)
    } else {
        let k = view.level as i32;
        ((vw + k - 1) / k, (vh + 2 * k - 1) / (2 * k))
    }
    .into_pair();
    let cols = cols.min(area.width);
    let rows = rows.min(area.height);
    let sx = area.x + (area.width - cols) / 2;
    let sy = area.y + (area.height - rows) / 2;
    let px = if view.level == 0 {
        Vec::new()
    } else {
        vec![None; usize::from(cols) * usize::from(rows) * 2]
    };
    let mut cv = Canvas {
        buf,
        level: view.level,
        ox,
        oy,
        vw,
        vh,
        sx,
        sy,
        cols,
        rows,
        px,
    };

    // Layer 1: the map. Scaled, a pixel is an obstacle when at least half its cells are
    // blocked and a sparse obstacle (darker) when fewer are, so thin walls and random
    // clutter both stay visible.
    let mut blocked = vec![0u32; cv.px.len()];
    for y in oy..oy + vh {
        for x in ox..ox + vw {
            let c = Cell::new(x, y);
            let is_blocked = grid.is_blocked(c);
            if cv.level == 0 {
                if let Some((sx, sy)) = cv.screen(c) {
                    let (g, col) = if is_blocked {
                        (theme::G_OBSTACLE, theme::OBSTACLE)
                    } else {
                        (theme::G_FREE, theme::FREE_DOT)
                    };
                    cv.buf[(sx, sy)].set_char(g).set_fg(col);
                    cv.buf[(sx + 1, sy)]
                        .set_char(if is_blocked { g } else { ' ' })
                        .set_fg(col);
                }
            } else if is_blocked {
                let k = cv.level as i32;
                let (px, py) = ((x - ox) / k, (y - oy) / k);
                if (px as u16) < cv.cols
                    && let Some(n) =
                        blocked.get_mut(py as usize * usize::from(cv.cols) + px as usize)
                {
                    *n += 1;
                }
            }
        }
    }
    if cv.level > 0 {
        let k2 = cv.level * cv.level;
        for (p, &n) in cv.px.iter_mut().zip(&blocked) {
            if n * 2 >= k2 {
                *p = Some(theme::OBSTACLE);
            } else if n > 0 {
                *p = Some(theme::OBSTACLE_SPARSE);
            }
        }
    }
    let ov = view.overlay;
    // Layer 2: patrol lines, distorted cells.
    for line in view.patrols {
        for w in line.windows(2) {
            for c in segment_cells(w[0], w[1]) {
                cv.fill(c, theme::G_PATROL, theme::PATROL, true);
            }
        }
    }
    for &c in &ov.distorted {
        cv.fill(c, theme::G_DISTORTED, theme::DISTORTED, true);
    }
    // Layer 3: the trails, then each planner's path over them (scaled, a pixel shows one
    // colour: the plan's), the selected planner last.
    for p in view.paths {
        for w in p.trail.windows(2) {
            for c in segment_cells(w[0], w[1]) {
                cv.trail(c);
            }
        }
    }
    for p in view.paths {
        for &c in p.cells.iter() {
            cv.fill(c, p.glyph, p.colour, false);
        }
    }
    cv.flush();
    // Layer 4: point marks.
    if let Some(c) = ov.virtual_target {
        cv.mark(c, theme::G_VIRTUAL_TARGET, theme::VIRTUAL_TARGET);
    }
    for o in &ov.obstacles {
        cv.mark(o.cell(), theme::G_DYN_OBSTACLE, theme::DYN_OBSTACLE);
    }
    if let Some(c) = view.start {
        cv.mark(c, theme::G_START, theme::START);
    }
    if let Some(c) = view.goal {
        cv.mark(c, theme::G_GOAL, theme::GOAL);
    }
    for r in &ov.robots {
        cv.mark(r.cell(), heading_arrow(r.heading_rad), theme::ROBOT);
    }
}

trait IntoPair {
    fn into_pair(self) -> (u16, u16);
}

impl IntoPair for (i32, i32) {
    fn into_pair(self) -> (u16, u16) {
        (
            self.0.clamp(0, i32::from(u16::MAX)) as u16,
            self.1.clamp(0, i32::from(u16::MAX)) as u16,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::overlay::RobotView;

    fn text(buf: &Buffer) -> Vec<String> {
        let a = buf.area;
        (a.top()..a.bottom())
            .map(|y| {
                (a.left()..a.right())
                    .map(|x| buf[(x, y)].symbol())
                    .collect::<String>()
            })
            .collect()
    }

    #[test]
    fn fit_levels() {
        assert_eq!(fit_level(37, 29, 80, 30), 0);
        assert_eq!(fit_level(37, 29, 60, 30), 1);
        assert_eq!(fit_level(512, 512, 110, 52), 5);
        assert_eq!(visible_cells(5, 110, 52), (550, 520));
    }

    #[test]
    fn glyph_layers_stack_in_order() {
        let grid = Grid::from_ascii(&["......", "..#...", "......"]);
        let path = [Cell::new(0, 0), Cell::new(1, 0), Cell::new(2, 0)];
        let ov = GridOverlay {
            robots: vec![RobotView {
                x: 1.5,
                y: 0.5,
                heading_rad: 0.0,
            }],
            obstacles: vec![RobotView {
                x: 5.5,
                y: 2.5,
                heading_rad: 0.0,
            }],
            distorted: vec![Cell::new(4, 1)],
            virtual_target: Some(Cell::new(5, 0)),
            ..GridOverlay::default()
        };
        let paths = [PathLayer {
            cells: Cow::Borrowed(&path[..]),
            colour: Color::Cyan,
            glyph: '•',
            trail: Cow::Owned(vec![(0.5, 0.5), (2.5, 0.5), (3.5, 1.5)]),
        }];
        let view = GridView {
            grid: &grid,
            start: Some(Cell::new(0, 0)),
            goal: Some(Cell::new(5, 1)),
            patrols: &[vec![(3.5, 2.5), (5.5, 2.5)]],
            paths: &paths,
            overlay: &ov,
            level: 0,
            scroll: (0, 0),
        };
        let mut buf = Buffer::empty(Rect::new(0, 0, 12, 3));
        render(&view, buf.area, &mut buf);
        // The trail runs beside the path, in each cell's second column: no glyph of the
        // plan is hidden.
        assert_eq!(
            text(&buf),
            vec!["S+→+•+· · ◎ ", "· · ██·+▒▒G ", "· · · ░░░░●░"]
        );
    }

    #[test]
    fn scaled_map_uses_half_blocks() {
        let ov = GridOverlay::default();
        let draw = |rows: &[&str]| {
            let grid = Grid::from_ascii(rows);
            let view = GridView {
                grid: &grid,
                start: None,
                goal: None,
                patrols: &[],
                paths: &[],
                overlay: &ov,
                level: 2,
                scroll: (0, 0),
            };
            let mut buf = Buffer::empty(Rect::new(0, 0, 2, 1));
            render(&view, buf.area, &mut buf);
            text(&buf)
        };
        // Half or more of a 2x2 block blocked: a solid half block.
        assert_eq!(draw(&["##..", "....", "...#", "...#"]), vec!["▀▄"]);
        // Fewer: shaded clutter.
        assert_eq!(draw(&["#...", "....", "....", "...."]), vec!["░ "]);
    }
}
