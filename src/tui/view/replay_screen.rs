//! The replay's panels, and what the map and the log read from its state. A new panel
//! is its file and its line in [`replay_screen`].

use super::grid::PathLayer;
use super::legend::Legend;
use super::log::{LogPanel, LogSource};
use super::map::{MapLayers, MapPanel, MapSource};
use super::runs::RunList;
use super::timeline::Timeline;
use crate::tui::component::{Screen, Slot};
use crate::tui::model::Log;
use crate::tui::overlay::{GridOverlay, RobotView};
use crate::tui::replay::ReplayView;
use crate::tui::theme;
use amrlab_engine::experiment::store::replay::ReplayRun;
use amrlab_engine::grid::Cell;
use amrlab_engine::text::printable;
use std::borrow::Cow;

/// The replay: the map (two side by side when comparing) on the left, the runs and the
/// shown runs' log on the right, the timeline below.
pub fn replay_screen(view: ReplayView) -> Screen<ReplayView> {
    Screen::new(
        view,
        66,
        vec![
            (Slot::Map, Box::new(MapPanel::default())),
            (Slot::Side, Box::new(RunList)),
            (Slot::Side, Box::new(LogPanel::default())),
            (Slot::Bar, Box::new(Timeline)),
        ],
    )
}

fn cells_of(v: &[[i32; 2]]) -> Vec<(f64, f64)> {
    v.iter()
        .map(|&[x, y]| (f64::from(x) + 0.5, f64::from(y) + 0.5))
        .collect()
}

impl ReplayView {
    /// The picture of run `r` at the tick shown (its last, once it ended).
    fn layers<'a>(&'a self, r: &'a ReplayRun) -> MapLayers<'a> {
        let h = &self.replay.header;
        let cs = h.cell_size_m;
        let name = h.planners.get(r.planner).map_or("?", String::as_str);
        let k = self.tick.min(r.ticks.len().saturating_sub(1));
        let view = |p: &amrlab_engine::robot::Pose| RobotView::from_pose(p, cs);
        let mut title = vec![format!(
            "{} run {} · seed {}",
            printable(name),
            r.run,
            r.seed
        )];
        let mut overlay = GridOverlay::default();
        match r.ticks.get(k) {
            None => title.push(match &r.outcome.failure {
                Some(why) => format!("not driven: {}", printable(why)),
                None => "not driven".into(),
            }),
            Some(t) => {
                let end = k + 1 == r.ticks.len();
                title.push(format!(
                    "t {:.2} s{}",
                    t.time_s,
                    if end { " (end)" } else { "" }
                ));
                if let Some((control, plan)) = r.modes_at(k) {
                    title.push(format!("{control} · {plan}"));
                }
                overlay.robots = t.poses.iter().take(1).map(view).collect();
                overlay.obstacles = t.poses.iter().skip(1).map(view).collect();
                overlay.distorted = r.distorted_at(k);
            }
        }
        let trail: Vec<(f64, f64)> = r.ticks[..r.ticks.len().min(k + 1)]
            .iter()
            .filter_map(|t| t.poses.first())
            .map(|p| (p.x_m / cs, p.y_m / cs))
            .collect();
        MapLayers {
            title,
            grid: &self.grid,
            start: Some(Cell::new(h.start[0], h.start[1])),
            goal: Some(Cell::new(h.goal[0], h.goal[1])),
            patrols: h.patrols.iter().map(|p| cells_of(p)).collect(),
            paths: vec![PathLayer {
                cells: Cow::Borrowed(&r.learned[..]),
                colour: theme::planner_colour(r.planner),
                glyph: theme::planner_glyph(r.planner),
                trail: Cow::Owned(trail),
            }],
            overlay: Cow::Owned(overlay),
        }
    }
}

impl MapSource for ReplayView {
    fn maps(&self) -> Vec<MapLayers<'_>> {
        let shown = self.shown();
        if shown.is_empty() {
            return vec![MapLayers {
                title: vec!["no run recorded".into()],
                grid: &self.grid,
                start: None,
                goal: None,
                patrols: Vec::new(),
                paths: Vec::new(),
                overlay: Cow::Owned(GridOverlay::default()),
            }];
        }
        shown.into_iter().map(|r| self.layers(r)).collect()
    }

    fn legend(&self) -> Legend {
        let h = &self.replay.header;
        let shown = self.shown();
        let name = |p: usize| printable(h.planners.get(p).map_or("?", String::as_str)).into_owned();
        let kinds: Vec<String> = shown
            .iter()
            .filter_map(|r| h.kinds.get(r.planner).cloned())
            .collect();
        Legend::of(
            shown.iter().map(|r| (r.planner, name(r.planner))).collect(),
            &kinds,
            true,
            !h.patrols.is_empty(),
            false,
        )
    }
}

impl LogSource for ReplayView {
    fn log(&self) -> &Log {
        &self.log
    }
}
