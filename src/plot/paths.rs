//! A run's paths over the map, one panel per planner: the form of the paper's Tables 5
//! and 12 (the learned route black, the path the robot travelled red). On a dynamic map
//! the planning level's walk among the patrols is dashed orange, a cross where it stopped
//! short of the goal. Obstacles dark grey, patrol lines of the dynamic obstacles dashed
//! blue, start a green dot, goal a red ring.

use super::PlotError;
use super::data::PlotData;
use super::figure::{Figure, draw_err, font, legend};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Screen pixels per map cell, so a 37 x 29 map gets a panel of about 480 x 380.
fn cell_px(w: usize, h: usize) -> f64 {
    (480.0 / w as f64).min(420.0 / h as f64).clamp(1.0, 24.0)
}

pub struct PathsFigure<'a> {
    pub data: &'a PlotData,
    /// The run (from 1).
    pub run: u32,
}

const MARGIN: u32 = 30;
/// The grid walk's colour.
const WALK: RGBColor = RGBColor(230, 130, 0);
const TITLE: u32 = 30;

impl PathsFigure<'_> {
    fn panel_size(&self) -> (u32, u32) {
        let g = &self.data.grid;
        let px = cell_px(g.width(), g.height());
        (
            (g.width() as f64 * px) as u32 + 2 * MARGIN,
            (g.height() as f64 * px) as u32 + 2 * MARGIN + TITLE,
        )
    }

    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        planner: usize,
    ) -> Result<(), PlotError> {
        let d = self.data;
        let g = &d.grid;
        let (w, h) = (g.width() as f64, g.height() as f64);
        let name = &d.results.planners[planner].name;
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{name}, run {}", self.run), font(18.0))
            .margin(8)
            .x_label_area_size(18)
            .y_label_area_size(24)
            .build_cartesian_2d(0.0..w, h..0.0)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(6)
            .y_labels(6)
            .label_style(font(11.0))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(draw_err)?;
        let blocked = (0..g.height() as i32)
            .flat_map(|y| (0..g.width() as i32).map(move |x| amrlab_engine::grid::Cell::new(x, y)))
            .filter(|&c| g.is_blocked(c))
            .map(|c| {
                let (x, y) = (f64::from(c.x), f64::from(c.y));
                Rectangle::new([(x, y), (x + 1.0, y + 1.0)], RGBColor(90, 90, 90).filled())
            });
        chart.draw_series(blocked).map_err(draw_err)?;
        chart
            .draw_series([Rectangle::new(
                [(0.0, 0.0), (w, h)],
                RGBColor(150, 150, 150).stroke_width(1),
            )])
            .map_err(draw_err)?;
        let centre = |c: &amrlab_engine::grid::Cell| (f64::from(c.x) + 0.5, f64::from(c.y) + 0.5);
        for patrol in &d.results.patrols {
            let line: Vec<(f64, f64)> = patrol.iter().map(centre).collect();
            chart
                .draw_series(DashedLineSeries::new(
                    line,
                    6,
                    4,
                    ShapeStyle::from(&RGBColor(60, 110, 220)).stroke_width(2),
                ))
                .map_err(draw_err)?;
        }
        let paths = d.paths[planner].get(&self.run);
        if let Some(p) = paths {
            chart
                .draw_series(LineSeries::new(
                    p.learned.iter().copied(),
                    BLACK.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label("learned route (driven)")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.stroke_width(2)));
            if !p.walked.is_empty() {
                let walk = ShapeStyle::from(&WALK).stroke_width(2);
                chart
                    .draw_series(DashedLineSeries::new(p.walked.iter().copied(), 5, 3, walk))
                    .map_err(draw_err)?
                    .label("grid walk (planning)")
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], walk));
                // A walk that stops short of the goal met a patrol (or ran out of steps).
                let goal = centre(&d.results.goal);
                // paths.csv rounds to 0.1 mm: the end is the goal's centre within that.
                let short = |e: &(f64, f64)| (e.0 - goal.0).hypot(e.1 - goal.1) > 0.01;
                if let Some(&end) = p.walked.last().filter(|e| short(e)) {
                    chart
                        .draw_series([Cross::new(end, 6, WALK.stroke_width(3))])
                        .map_err(draw_err)?
                        .label("walk stopped")
                        .legend(|(x, y)| Cross::new((x + 8, y), 5, WALK.stroke_width(2)));
                }
            }
            chart
                .draw_series(LineSeries::new(
                    p.travelled.iter().copied(),
                    RED.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label("travelled")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED.stroke_width(2)));
        }
        let (s, t) = (centre(&d.results.start), centre(&d.results.goal));
        chart
            .draw_series([Circle::new(s, 5, RGBColor(0, 150, 0).filled())])
            .map_err(draw_err)?;
        chart
            .draw_series([Circle::new(t, 6, RED.stroke_width(2))])
            .map_err(draw_err)?;
        if paths.is_some() {
            legend(&mut chart, SeriesLabelPosition::LowerRight, 12.0)?;
        } else {
            area.draw(&Text::new(
                "no paths recorded for this run",
                (MARGIN as i32, TITLE as i32 + 10),
                font(14.0),
            ))
            .map_err(draw_err)?;
        }
        Ok(())
    }
}

impl Figure for PathsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.panel_size();
        (w * self.data.results.planners.len().max(1) as u32, h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let n = self.data.results.planners.len().max(1);
        let panels = root.split_evenly((1, n));
        for (i, area) in panels
            .iter()
            .enumerate()
            .take(self.data.results.planners.len())
        {
            self.panel(area, i)?;
        }
        Ok(())
    }
}
