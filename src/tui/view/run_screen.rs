//! The run view's panels, and what the map and the log read from its state. A new panel
//! is its file and its line in [`run_screen`].

use super::chart::ChartPanel;
use super::grid::PathLayer;
use super::legend::Legend;
use super::log::{LogPanel, LogSource};
use super::map::{MapLayers, MapPanel, MapSource};
use super::metrics::MetricsPanel;
use super::status::StatusBar;
use crate::tui::component::{Screen, Slot};
use crate::tui::model::{Log, patrol_line};
use crate::tui::run_view::RunView;
use crate::tui::theme;
use amrlab_engine::text::printable;
use std::borrow::Cow;

/// The run view: the map on the left, metrics, learning curve and log on the right, the
/// status bar below.
pub fn run_screen(view: RunView) -> Screen<RunView> {
    Screen::new(
        view,
        50,
        vec![
            (Slot::Map, Box::new(MapPanel::default())),
            (Slot::Side, Box::new(MetricsPanel::default())),
            (Slot::Side, Box::new(ChartPanel)),
            (Slot::Side, Box::new(LogPanel::default())),
            (Slot::Bar, Box::new(StatusBar)),
        ],
    )
}

impl MapSource for RunView {
    fn maps(&self) -> Vec<MapLayers<'_>> {
        let m = &self.model;
        let g = &self.exp.world.grid;
        let mut title = vec![format!(
            "{} {}x{}",
            printable(&self.exp.name),
            g.width(),
            g.height()
        )];
        if let Some(mode) = &m.overlay.mode {
            title.push(format!("mode: {mode}"));
        }
        let mut order: Vec<usize> = (0..m.planners.len())
            .filter(|&i| i != self.selected)
            .collect();
        order.push(self.selected);
        let paths = order
            .iter()
            .filter_map(|&i| {
                let p = m.planners.get(i)?;
                let (_, plan) = p.plan.as_ref()?;
                // The selected planner's own trail, and the one being driven now.
                let trail: &[(f64, f64)] = if i == self.selected || m.executing == Some(i) {
                    &p.trail
                } else {
                    &[]
                };
                Some(PathLayer {
                    cells: Cow::Borrowed(&plan.path[..]),
                    colour: theme::planner_colour(i),
                    glyph: theme::planner_glyph(i),
                    trail: Cow::Borrowed(trail),
                })
            })
            .collect();
        vec![MapLayers {
            title,
            grid: g,
            start: Some(self.exp.world.start),
            goal: Some(self.exp.world.goal),
            patrols: self
                .exp
                .obstacles
                .iter()
                .map(|o| patrol_line(&o.path))
                .collect(),
            paths,
            overlay: Cow::Borrowed(&m.overlay),
        }]
    }

    fn legend(&self) -> Legend {
        let planners = &self.model.planners;
        let kinds: Vec<String> = planners.iter().map(|p| p.kind.clone()).collect();
        Legend::of(
            planners
                .iter()
                .enumerate()
                .map(|(i, p)| (i, p.name.clone()))
                .collect(),
            &kinds,
            self.exp.execution.is_some(),
            !self.exp.obstacles.is_empty(),
            self.opts.plan_trace,
        )
    }
}

impl LogSource for RunView {
    fn log(&self) -> &Log {
        &self.model.log
    }
}
