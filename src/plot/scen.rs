//! For `amrlab scen` reports: the cost of a query (mean CPU time per problem) against the
//! map's size (free cells), one point per scenario file, one series per planner, both axes
//! logarithmic (the bundled maps run from 400 to 250 000 free cells).

use super::PlotError;
use super::data::ScenIn;
use super::figure::{Figure, draw_err, font, house_axes, short, titled};
use super::keys::{self, Symbol};
use super::palette;
use plotters::coord::Shift;
use plotters::prelude::*;

pub struct ScenFigure<'a> {
    pub reports: &'a [ScenIn],
}

/// A scenario's short name: its file name without `.scen` (and `.map`).
fn short_name(path: &str) -> String {
    let file = path.rsplit(['/', '\\']).next().unwrap_or(path);
    file.trim_end_matches(".scen")
        .trim_end_matches(".map")
        .to_string()
}

impl Figure for ScenFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let xs = self.reports.iter().map(|r| r.free_cells.max(1) as f64);
        let ys = self.reports.iter().map(|r| r.mean_time_us.max(1e-3));
        let (x0, x1) = xs.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
        let (y0, y1) = ys.fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
        let plot = titled(root, "Query cost against map size (amrlab scen)")?;
        let mut chart = ChartBuilder::on(&plot)
            .margin(16)
            .margin_top(6)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (x0 / 2.0..x1 * 2.0).log_scale(),
                (y0 / 2.0..y1 * 3.0).log_scale(),
            )
            .map_err(draw_err)?;
        house_axes(&mut chart.configure_mesh())
            .x_desc("free cells of the map (log)")
            .y_desc("mean CPU time per query, µs (log)")
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
            .draw()
            .map_err(draw_err)?;
        let mut planners: Vec<&str> = self.reports.iter().map(|r| r.planner.as_str()).collect();
        planners.sort_unstable();
        planners.dedup();
        let colours = palette::colours(&planners);
        let mut entries = Vec::new();
        for (planner, &colour) in planners.iter().zip(&colours) {
            let mut mine: Vec<&ScenIn> = self
                .reports
                .iter()
                .filter(|r| r.planner == *planner)
                .collect();
            mine.sort_by_key(|r| r.free_cells);
            let points: Vec<(f64, f64)> = mine
                .iter()
                .map(|r| (r.free_cells.max(1) as f64, r.mean_time_us.max(1e-3)))
                .collect();
            chart
                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(1)))
                .map_err(draw_err)?;
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 5, colour.filled())))
                .map_err(draw_err)?;
            entries.push((Symbol::Dot { colour, radius: 5 }, planner.to_string()));
            chart
                .draw_series(mine.iter().zip(&points).map(|(r, &p)| {
                    let label = format!(
                        "{} ({}/{} solved)",
                        short_name(&r.scenario),
                        r.solved,
                        r.problems
                    );
                    EmptyElement::at(p) + Text::new(label, (8, -14), font(7.5))
                }))
                .map_err(draw_err)?;
        }
        keys::boxed(&chart.plotting_area().strip_coord_spec(), &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::short_name;

    #[test]
    fn names() {
        assert_eq!(short_name("maps/movingai/arena.map.scen"), "arena");
        assert_eq!(short_name("x.scen"), "x");
    }
}
