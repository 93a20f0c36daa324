//! A run's paths over the map, one panel per planner, the panels in a grid with one key
//! under them: the form of the paper's Tables 5 and 12. Axes in metres (x right, y down
//! from the map's top-left corner, as the map file reads). The learned route (which
//! execution drives) black; on a dynamic map the planning level's walk among the patrols
//! dashed, a cross where it stopped short of the goal; the path the robot travelled in
//! vermillion, a triangle where a failed execution ended. Patrol lines dashed; with the
//! run's ticks (`--ticks`, or `trace.csv` beside the results), each patrol where it was
//! when the robot passed closest to it, and the robot at that moment.

use super::PlotError;
use super::data::{PlotData, RunId, RunPaths};
use super::figure::{Figure, draw_err, font, pt};
use super::keys::{self, Symbol};
use super::ticks::{Tick, closest_passes};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const LEARNED: RGBColor = RGBColor(0, 0, 0);
const WALK: RGBColor = RGBColor(230, 159, 0);
const TRAVELLED: RGBColor = RGBColor(213, 94, 0);
const PATROL_LINE: RGBColor = RGBColor(86, 180, 233);
const PATROL: RGBColor = RGBColor(0, 114, 178);
const START: RGBColor = RGBColor(0, 158, 115);
const GOAL: RGBColor = RGBColor(0, 0, 0);
const OBSTACLE: RGBColor = RGBColor(125, 125, 125);

/// The largest map box of a panel at the figure's own size, in figure units.
const MAP_BOX: (f64, f64) = (400.0, 320.0);
/// Around each map: the y axis' labels, the x axis' labels, the title, the padding.
const AXIS_L: u32 = 50;
const AXIS_B: u32 = 40;
/// The title and a line under it for what failed.
const TITLE: u32 = 38;
const PAD: u32 = 10;

pub struct PathsFigure<'a> {
    pub data: &'a PlotData,
    /// The run.
    pub id: RunId,
}

/// A panel's map box and decorations for `cols` columns of `n` panels in `area`: the
/// scale (figure units per metre) the maps get.
fn scale_for(area: (f64, f64), map_m: (f64, f64), n: usize, cols: usize) -> f64 {
    let rows = n.div_ceil(cols);
    let cell = (area.0 / cols as f64, area.1 / rows as f64);
    let w = cell.0 - f64::from(AXIS_L + 2 * PAD);
    let h = cell.1 - f64::from(AXIS_B + TITLE + 2 * PAD);
    (w / map_m.0).min(h / map_m.1).max(0.0)
}

impl PathsFigure<'_> {
    fn map_m(&self) -> (f64, f64) {
        let (g, cs) = (&self.data.grid, self.data.cell_m());
        (g.width() as f64 * cs, g.height() as f64 * cs)
    }

    fn panels(&self) -> usize {
        self.data.results.planners.len().max(1)
    }

    /// The key's entries: what the panels draw.
    fn entries(&self) -> Vec<(Symbol, String)> {
        let d = self.data;
        let runs: Vec<&RunPaths> = d.paths.iter().filter_map(|p| p.get(&self.id)).collect();
        let line = |colour, dashed| Symbol::Line {
            colour,
            width: 2,
            dashed,
        };
        let mut e = vec![
            (
                Symbol::Dot {
                    colour: START,
                    radius: 5,
                },
                "start".to_string(),
            ),
            (
                Symbol::Ring {
                    colour: GOAL,
                    radius: 6,
                },
                "goal".to_string(),
            ),
            (Symbol::Square(OBSTACLE), "obstacle".to_string()),
        ];
        if !d.results.patrols.is_empty() {
            e.push((line(PATROL_LINE, true), "patrol line".into()));
        }
        if runs.iter().any(|p| !p.learned.is_empty()) {
            e.push((line(LEARNED, false), "learned route (driven)".into()));
        }
        if runs.iter().any(|p| !p.walked.is_empty()) {
            e.push((line(WALK, true), "grid walk (planning)".into()));
        }
        if runs.iter().any(|p| self.walk_stop(p).is_some()) {
            e.push((Symbol::Cross(WALK), "walk stopped (plan failed)".into()));
        }
        if runs.iter().any(|p| !p.travelled.is_empty()) {
            e.push((line(TRAVELLED, false), "travelled".into()));
        }
        if (0..d.results.planners.len()).any(|i| self.ticks(i).is_some()) {
            e.push((
                Symbol::Dot {
                    colour: PATROL,
                    radius: 5,
                },
                "patrol at the robot's closest pass".into(),
            ));
            e.push((
                Symbol::Ring {
                    colour: TRAVELLED,
                    radius: 4,
                },
                "robot at that moment".into(),
            ));
        }
        if (0..d.results.planners.len()).any(|i| self.execution_failure(i).is_some()) {
            e.push((Symbol::Triangle(TRAVELLED), "execution failed".into()));
        }
        e
    }

    /// Where the walk stopped short of the goal, if it did.
    fn walk_stop(&self, p: &RunPaths) -> Option<(f64, f64)> {
        let cs = self.data.cell_m();
        let g = self.data.results.goal;
        let goal = ((f64::from(g.x) + 0.5) * cs, (f64::from(g.y) + 0.5) * cs);
        // paths.csv rounds to 0.1 mm: the end is the goal's centre within that.
        p.walked
            .last()
            .copied()
            .filter(|e| (e.0 - goal.0).hypot(e.1 - goal.1) > 2e-4)
    }

    fn ticks(&self, planner: usize) -> Option<&[Tick]> {
        let name = &self.data.results.planners[planner].name;
        // A trace is of one seed's runs: the results' own.
        if self.id.seed != self.data.results.seed {
            return None;
        }
        self.data.ticks.as_ref()?.of(name, self.id.run)
    }

    fn execution_failure(&self, planner: usize) -> Option<String> {
        let run = self.data.results.planners[planner].run(self.id)?;
        let e = run.execution.as_ref().filter(|e| !e.success)?;
        Some(e.failure.clone().unwrap_or_else(|| "failed".into()))
    }

    /// The panel's title and, for a run that failed, what failed (one line, fitted to
    /// the panel by the caller).
    fn title(&self, planner: usize) -> (String, Option<String>) {
        let p = &self.data.results.planners[planner];
        let title = if self.data.seeds().len() > 1 {
            format!("{}, seed {} run {}", p.name, self.id.seed, self.id.run)
        } else {
            format!("{}, run {}", p.name, self.id.run)
        };
        let mut notes = Vec::new();
        if let Some(r) = p.run(self.id).filter(|r| !r.planning.success) {
            notes.push(match &r.planning.failure {
                Some(f) => format!("plan failed: {f}"),
                None => "plan failed".into(),
            });
        }
        if let Some(f) = self.execution_failure(planner) {
            notes.push(format!("execution failed: {f}"));
        }
        (title, (!notes.is_empty()).then(|| notes.join("; ")))
    }

    /// Columns for `n` panels: the most map per panel in `area`, or at the figure's own
    /// size the grid nearest a 3:2 landscape.
    fn columns(&self, area: Option<(f64, f64)>) -> usize {
        let n = self.panels();
        let m = self.map_m();
        let candidates = 1..=n.min(4);
        match area {
            Some(a) => candidates
                .max_by(|&x, &y| scale_for(a, m, n, x).total_cmp(&scale_for(a, m, n, y)))
                .unwrap_or(1),
            None => {
                let (pw, ph) = self.panel_size();
                candidates
                    .min_by(|&x, &y| {
                        let aspect = |c: usize| {
                            let r = n.div_ceil(c);
                            ((c as f64 * pw) / (r as f64 * ph) / 1.5).ln().abs()
                        };
                        aspect(x).total_cmp(&aspect(y))
                    })
                    .unwrap_or(1)
            }
        }
    }

    /// A panel's size at the figure's own scale.
    fn panel_size(&self) -> (f64, f64) {
        let m = self.map_m();
        let s = (MAP_BOX.0 / m.0).min(MAP_BOX.1 / m.1);
        (
            m.0 * s + f64::from(AXIS_L + 2 * PAD),
            m.1 * s + f64::from(AXIS_B + TITLE + 2 * PAD),
        )
    }

    fn panel<DB: DrawingBackend>(
        &self,
        cell: &DrawingArea<DB, Shift>,
        planner: usize,
        scale: f64,
    ) -> Result<(), PlotError> {
        let d = self.data;
        let (mw, mh) = self.map_m();
        let (cw, ch) = cell.dim_in_pixel();
        let (bw, bh) = (
            (mw * scale).floor() as u32 + AXIS_L,
            (mh * scale).floor() as u32 + AXIS_B + TITLE,
        );
        // The map keeps its aspect: the chart is centred in the cell at the scale given.
        let left = (cw.saturating_sub(bw) / 2) as i32;
        let top = (ch.saturating_sub(bh) / 2) as i32;
        let area = cell.clone().shrink((left, top), (bw.min(cw), bh.min(ch)));
        let centre = |size| font(size).pos(Pos::new(HPos::Center, VPos::Center));
        let mid = (AXIS_L + (bw - AXIS_L) / 2) as i32;
        let (title, note) = self.title(planner);
        area.draw(&Text::new(title, (mid, 11), centre(10.0)))
            .map_err(draw_err)?;
        if let Some(note) = note {
            let note = fit(&note, pt(8.0), f64::from(bw - AXIS_L));
            area.draw(&Text::new(note, (mid, 28), centre(8.0).color(&TRAVELLED)))
                .map_err(draw_err)?;
        }
        let chart_area = area.clone().shrink((0, TITLE as i32), (bw, bh - TITLE));
        let mut chart = ChartBuilder::on(&chart_area)
            .x_label_area_size(AXIS_B)
            .y_label_area_size(AXIS_L)
            .build_cartesian_2d(0.0..mw, mh..0.0)
            .map_err(draw_err)?;
        let step = tick_step(mw.max(mh));
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(((mw / step) as usize + 1).max(2))
            .y_labels(((mh / step) as usize + 1).max(2))
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(font(8.0))
            .axis_desc_style(font(9.0))
            .x_label_formatter(&|v| format!("{v:.decimals$}"))
            .y_label_formatter(&|v| format!("{v:.decimals$}"))
            .draw()
            .map_err(draw_err)?;
        draw_map(&mut chart, d)?;
        let cs = d.cell_m();
        let centre = |c: &amrlab_engine::grid::Cell| {
            ((f64::from(c.x) + 0.5) * cs, (f64::from(c.y) + 0.5) * cs)
        };
        let paths = d.paths[planner].get(&self.id);
        if let Some(p) = paths {
            chart
                .draw_series(LineSeries::new(
                    p.learned.iter().copied(),
                    LEARNED.stroke_width(2),
                ))
                .map_err(draw_err)?;
            if !p.walked.is_empty() {
                let walk = WALK.stroke_width(2);
                chart
                    .draw_series(DashedLineSeries::new(p.walked.iter().copied(), 5, 3, walk))
                    .map_err(draw_err)?;
                if let Some(end) = self.walk_stop(p) {
                    chart
                        .draw_series([Cross::new(end, 6, WALK.stroke_width(3))])
                        .map_err(draw_err)?;
                }
            }
            chart
                .draw_series(LineSeries::new(
                    p.travelled.iter().copied(),
                    TRAVELLED.stroke_width(2),
                ))
                .map_err(draw_err)?;
            if let (Some(_), Some(&end)) = (self.execution_failure(planner), p.travelled.last()) {
                chart
                    .draw_series([TriangleMarker::new(end, 7, TRAVELLED.filled())])
                    .map_err(draw_err)?;
            }
        }
        if let Some(ticks) = self.ticks(planner) {
            for (j, at) in closest_passes(ticks).into_iter().enumerate() {
                let Some(t) = at.map(|i| &ticks[i]) else {
                    continue;
                };
                let (Some(a), Some(b)) = (t.poses[0], t.poses.get(j + 1).copied().flatten()) else {
                    continue;
                };
                chart
                    .draw_series([PathElement::new(
                        [(a.0, a.1), (b.0, b.1)],
                        RGBColor(110, 110, 110).stroke_width(1),
                    )])
                    .map_err(draw_err)?;
                chart
                    .draw_series([
                        Circle::new((b.0, b.1), 5, PATROL.filled()),
                        Circle::new((a.0, a.1), 4, TRAVELLED.stroke_width(2)),
                    ])
                    .map_err(draw_err)?;
                // The time beyond the patrol, away from the robot and its path.
                let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                let len = dx.hypot(dy).max(1e-9);
                let (ux, uy) = (dx / len, dy / len);
                let h = if ux >= 0.0 { HPos::Left } else { HPos::Right };
                let at = ((ux * 9.0).round() as i32, (uy * 9.0).round() as i32);
                chart
                    .draw_series([EmptyElement::at((b.0, b.1))
                        + Text::new(
                            format!("{:.1} s", t.time_s),
                            at,
                            font(7.5).pos(Pos::new(h, VPos::Center)),
                        )])
                    .map_err(draw_err)?;
            }
        }
        chart
            .draw_series([
                Circle::new(centre(&d.results.start), 5, START.filled()),
                Circle::new(centre(&d.results.goal), 6, GOAL.stroke_width(2)),
            ])
            .map_err(draw_err)?;
        if paths.is_none() {
            chart_area
                .draw(&Text::new(
                    "no paths recorded for this run",
                    (AXIS_L as i32 + 10, 10),
                    font(9.0),
                ))
                .map_err(draw_err)?;
        }
        Ok(())
    }
}

/// The map under a chart in metres: obstacles (a rectangle per run of blocked cells in a
/// row), its border and the patrol lines.
pub(crate) fn draw_map<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    d: &PlotData,
) -> Result<(), PlotError> {
    let (mw, mh) = (
        d.grid.width() as f64 * d.cell_m(),
        d.grid.height() as f64 * d.cell_m(),
    );
    let g = &d.grid;
    let cs = d.cell_m();
    // One rectangle per run of blocked cells in a row.
    let mut blocked = Vec::new();
    for y in 0..g.height() as i32 {
        let mut x = 0;
        while x < g.width() as i32 {
            if g.is_blocked(amrlab_engine::grid::Cell::new(x, y)) {
                let x0 = x;
                while x < g.width() as i32 && g.is_blocked(amrlab_engine::grid::Cell::new(x, y)) {
                    x += 1;
                }
                let (a, b) = (f64::from(x0) * cs, f64::from(x) * cs);
                let (t, u) = (f64::from(y) * cs, f64::from(y + 1) * cs);
                blocked.push(Rectangle::new([(a, t), (b, u)], OBSTACLE.filled()));
            } else {
                x += 1;
            }
        }
    }
    chart.draw_series(blocked).map_err(draw_err)?;
    chart
        .draw_series([Rectangle::new(
            [(0.0, 0.0), (mw, mh)],
            RGBColor(90, 90, 90).stroke_width(1),
        )])
        .map_err(draw_err)?;
    let centre =
        |c: &amrlab_engine::grid::Cell| ((f64::from(c.x) + 0.5) * cs, (f64::from(c.y) + 0.5) * cs);
    for patrol in &d.results.patrols {
        let line: Vec<(f64, f64)> = patrol.iter().map(centre).collect();
        chart
            .draw_series(DashedLineSeries::new(
                line,
                6,
                4,
                PATROL_LINE.stroke_width(2),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// `text` cut at the end, with an ellipsis, to at most `width` units at `size`.
fn fit(text: &str, size: f64, width: f64) -> String {
    use super::canvas::text::Layout;
    if Layout::new(text, size).width <= width {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    (1..chars.len())
        .rev()
        .map(|n| format!("{}…", chars[..n].iter().collect::<String>().trim_end()))
        .find(|t| Layout::new(t, size).width <= width)
        .unwrap_or_else(|| "…".into())
}

/// A tick step of 1, 2 or 5 times a power of ten giving about five ticks over `span`.
fn tick_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

impl Figure for PathsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let n = self.panels();
        let cols = self.columns(None);
        let (pw, ph) = self.panel_size();
        let w = (pw * cols as f64).ceil() as u32;
        let h = (ph * n.div_ceil(cols) as f64).ceil() as u32;
        (w, h + keys::height(&self.entries(), w))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let (w, h) = root.dim_in_pixel();
        let entries = self.entries();
        let kh = keys::height(&entries, w).min(h / 2);
        let (grid, key) = root.split_vertically(h - kh);
        let n = self.panels();
        let area = (f64::from(w), f64::from(h - kh));
        let cols = self.columns(Some(area));
        let scale = scale_for(area, self.map_m(), n, cols);
        let cells = grid.split_evenly((n.div_ceil(cols), cols));
        for (i, cell) in cells
            .iter()
            .enumerate()
            .take(self.data.results.planners.len())
        {
            self.panel(cell, i, scale)?;
        }
        keys::draw(&key, &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_and_columns() {
        assert_eq!(tick_step(1.85), 0.5);
        assert_eq!(tick_step(1.0), 0.2);
        assert_eq!(tick_step(12.0), 5.0);
        // Four 37 x 29 maps in a 6.4 x 4.8 in area: two by two.
        let m = (1.85, 1.45);
        let best = (1..=4)
            .max_by(|&a, &b| {
                scale_for((640.0, 480.0), m, 4, a).total_cmp(&scale_for((640.0, 480.0), m, 4, b))
            })
            .unwrap();
        assert_eq!(best, 2);
    }
}
