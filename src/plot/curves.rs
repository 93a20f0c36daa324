//! Learning curves: moves per episode against the episode, per planner, on log-log axes
//! (QL's first episodes wander for thousands of moves over a thousand episodes, DMMTQL
//! learns in a few): the mean over runs as a line, the 10-90 % range of the runs as a
//! band.
//!
//! Runs stop learning at different episodes. A run that stopped is counted with the moves
//! of its last episode (its learned path) until the longest run ends, so every run counts
//! at every episode and the mean does not jump when a run drops out. Each run is first
//! smoothed by a centred moving average over [`window`] episodes: one episode's count is
//! mostly noise.

use super::PlotError;
use super::data::PlotData;
use super::figure::{Figure, draw_err, font, house_axes, titled};
use super::keys::{self, Symbol};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The moving-average window for curves of `len` episodes: 1 % of them, odd, at least 1.
pub fn window(len: usize) -> usize {
    (len / 100) | 1
}

/// A run's curve padded to `len` episodes with its last value, then smoothed.
fn smoothed(run: &[u32], len: usize, w: usize) -> Vec<f64> {
    let padded: Vec<f64> = (0..len)
        .map(|e| f64::from(*run.get(e).or(run.last()).unwrap_or(&0)))
        .collect();
    let half = w / 2;
    (0..len)
        .map(|e| {
            let (a, b) = (e.saturating_sub(half), (e + half + 1).min(len));
            padded[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

/// The `q` quantile (0..1) of sorted values, linearly interpolated.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + f * (next - sorted[i]),
        None => sorted[i],
    }
}

/// One episode's mean, 10 % quantile and 90 % quantile over the runs.
pub type Band = (f64, f64, f64);

/// Per episode: (mean, 10 % quantile, 90 % quantile) over the runs that learned.
pub fn mean_band(runs: &[Vec<u32>]) -> Vec<Band> {
    let live: Vec<&Vec<u32>> = runs.iter().filter(|r| !r.is_empty()).collect();
    let len = live.iter().map(|r| r.len()).max().unwrap_or(0);
    let w = window(len);
    let curves: Vec<Vec<f64>> = live.iter().map(|r| smoothed(r, len, w)).collect();
    (0..len)
        .map(|e| {
            let mut v: Vec<f64> = curves.iter().map(|c| c[e]).collect();
            v.sort_by(f64::total_cmp);
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            (mean, quantile(&v, 0.1), quantile(&v, 0.9))
        })
        .collect()
}

pub struct CurvesFigure<'a> {
    pub data: &'a PlotData,
}

impl Figure for CurvesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let d = self.data;
        let bands: Vec<(usize, Vec<Band>)> = d
            .curves
            .iter()
            .enumerate()
            .map(|(i, runs)| (i, mean_band(runs)))
            .filter(|(_, b)| !b.is_empty())
            .collect();
        let episodes = bands.iter().map(|(_, b)| b.len()).max().unwrap_or(1).max(2);
        let top = bands
            .iter()
            .flat_map(|(_, b)| b.iter().map(|&(_, _, hi)| hi))
            .fold(10.0f64, f64::max);
        let title = format!(
            "{}: moves per learning episode over {} run{}",
            d.results.experiment,
            d.results.runs,
            if d.results.runs == 1 { "" } else { "s" }
        );
        let plot = titled(root, &title)?;
        let mut chart = ChartBuilder::on(&plot)
            .margin(16)
            .margin_top(6)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (1.0..episodes as f64).log_scale(),
                (1.0..top * 1.5).log_scale(),
            )
            .map_err(draw_err)?;
        let w = window(episodes);
        house_axes(&mut chart.configure_mesh())
            .x_desc(format!(
                "episode (log); line: mean over runs, band: 10-90 % of runs; each run averaged over {w} episode{}",
                if w == 1 { "" } else { "s" }
            ))
            .y_desc("moves in the episode (log)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(draw_err)?;
        if bands.is_empty() {
            root.draw(&Text::new(
                "no planner learned in episodes (A* only)",
                (120, 240),
                font(10.0),
            ))
            .map_err(draw_err)?;
        }
        let mut entries = Vec::new();
        for (i, band) in &bands {
            let colour = d.colours[*i];
            let x = |e: usize| e as f64 + 1.0;
            let upper = band.iter().enumerate().map(|(e, &(_, _, hi))| (x(e), hi));
            let lower = band
                .iter()
                .enumerate()
                .rev()
                .map(|(e, &(_, lo, _))| (x(e), lo.max(1.0)));
            let outline: Vec<(f64, f64)> = upper.chain(lower).collect();
            chart
                .draw_series([Polygon::new(outline, colour.mix(0.2).filled())])
                .map_err(draw_err)?;
            let name = d.results.planners[*i].name.clone();
            chart
                .draw_series(LineSeries::new(
                    band.iter()
                        .enumerate()
                        .map(|(e, &(m, _, _))| (x(e), m.max(1.0))),
                    colour.stroke_width(2),
                ))
                .map_err(draw_err)?;
            entries.push((
                Symbol::Line {
                    colour,
                    width: 3,
                    dashed: false,
                },
                format!("{name} ({} episodes at most)", band.len()),
            ));
        }
        keys::boxed(&chart.plotting_area().strip_coord_spec(), &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{mean_band, window};

    #[test]
    fn finished_runs_count_with_their_last_episode() {
        // Three episodes: window 1, no smoothing.
        let band = mean_band(&[vec![10, 4], vec![8, 6, 2], vec![]]);
        assert_eq!(band.len(), 3);
        assert_eq!(band[0].0, 9.0);
        assert_eq!(band[2].0, 3.0, "run 1 counts 4, its last episode");
        assert!((band[0].1 - 8.2).abs() < 1e-12 && (band[0].2 - 9.8).abs() < 1e-12);
        assert!(mean_band(&[]).is_empty());
    }

    #[test]
    fn runs_are_smoothed_over_one_percent() {
        assert_eq!((window(3), window(250), window(1000)), (1, 3, 11));
        let run: Vec<u32> = (0..300).map(|e| if e % 2 == 0 { 10 } else { 20 }).collect();
        let band = mean_band(&[run]);
        assert!((band[150].0 - 15.0).abs() < 10.0 / 3.0, "{:?}", band[150]);
    }
}
