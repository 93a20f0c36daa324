//! One bar chart per metric: each planner's mean over runs with its 95 % confidence
//! interval (Student's t on the runs' values; Wilson's interval for success rates, which
//! stays inside 0..1 and is not zero-width at 0 or 1).

use super::PlotError;
use super::data::{PlannerIn, PlotData, StatIn, SummaryIn};
use super::figure::{Figure, centred, draw_err, font, planner_colour, short};
use amrlab_engine::experiment::metrics::{Level, Metric, t975};
use plotters::coord::Shift;
use plotters::prelude::*;

/// A bar: the value and its interval (lo, hi); NaN bounds when there is none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bar {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
    /// Whether the interval is `value ± half` (Student) rather than skewed (Wilson).
    pub symmetric: bool,
}

impl Bar {
    /// Mean ± t(0.975, n - 1) s / sqrt(n).
    pub fn of_stat(s: &StatIn) -> Option<Bar> {
        let mean = s.mean?;
        let half = match s.std {
            Some(std) if s.n >= 2 => t975(s.n - 1) * std / f64::from(s.n).sqrt(),
            _ => f64::NAN,
        };
        Some(Bar {
            value: mean,
            lo: mean - half,
            hi: mean + half,
            symmetric: true,
        })
    }

    /// Wilson's 95 % interval of a rate measured over `n` runs.
    pub fn of_rate(rate: Option<f64>, n: u32) -> Option<Bar> {
        let p = rate?;
        if n == 0 {
            return None;
        }
        let (z, n) = (1.959_964f64, f64::from(n));
        let denom = 1.0 + z * z / n;
        let centre = (p + z * z / (2.0 * n)) / denom;
        let half = z / denom * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
        Some(Bar {
            value: p,
            lo: centre - half,
            hi: centre + half,
            symmetric: false,
        })
    }

    /// The bar of metric `m` for planner `p` of results with `runs` runs per planner.
    pub fn of_metric(p: &PlannerIn, m: &Metric, runs: u32) -> Option<Bar> {
        match p.summary(m)? {
            SummaryIn::Stat(s) => Bar::of_stat(&s),
            SummaryIn::Rate(rate) => {
                let n = match m.level {
                    Level::Planning => runs,
                    Level::Execution => p.execution.as_ref()?.executed,
                };
                Bar::of_rate(rate, n)
            }
        }
    }
}

/// Whether results of this kind have a bar figure of `m`.
pub fn drawn(m: &Metric, executes: bool, dynamic: bool) -> bool {
    m.figure && m.shown(dynamic) && (m.level == Level::Planning || executes)
}

/// The figure's title: the level, the metric and the runs it is over.
fn title(m: &Metric) -> String {
    let mut label = m.label.to_string();
    if let Some(first) = label.get(..1) {
        label.replace_range(..1, &first.to_lowercase());
    }
    let level = match m.level {
        Level::Planning => "Planning",
        Level::Execution => "Execution",
    };
    match m.over_text() {
        Some(over) => format!("{level}: {label}, {over}"),
        None => format!("{level}: {label}"),
    }
}

pub struct BarsFigure<'a> {
    pub data: &'a PlotData,
    pub metric: &'a Metric,
}

/// The factor and unit for a metric in seconds (the word `s` in its unit): ms or µs when
/// the largest value is below 1 s or 1 ms; other metrics stay as they are.
fn time_unit(unit: &str, bars: &[Option<Bar>]) -> (f64, String) {
    let top = bars
        .iter()
        .flatten()
        .map(|b| b.value)
        .fold(0.0f64, f64::max);
    let (factor, prefixed) = match top {
        t if t > 0.0 && t < 1e-3 => (1e6, "µs"),
        t if t > 0.0 && t < 1.0 => (1e3, "ms"),
        _ => (1.0, "s"),
    };
    if !unit.split_whitespace().any(|w| w == "s") {
        return (1.0, unit.to_string());
    }
    let words: Vec<&str> = unit
        .split_whitespace()
        .map(|w| if w == "s" { prefixed } else { w })
        .collect();
    (factor, words.join(" "))
}

/// A linear axis tick with as many decimals as the axis' span needs.
fn tick(v: f64, span: f64) -> String {
    // About ten ticks: one decimal per factor of ten below a step of 1.
    let decimals = (-(span / 10.0).log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{v:.decimals$}")
}

/// The y scale: linear from 0, or log10 when the values span more than two orders of
/// magnitude (a QL learning time beside A*'s would flatten every other bar).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Scale {
    Linear,
    Log,
}

impl Scale {
    fn of(bars: &[Option<Bar>]) -> Scale {
        let values: Vec<f64> = bars.iter().flatten().map(|b| b.value).collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(0.0f64, f64::max);
        if lo > 0.0 && hi / lo > 100.0 {
            Scale::Log
        } else {
            Scale::Linear
        }
    }

    /// Where a value goes on the axis.
    fn y(self, v: f64) -> f64 {
        match self {
            Scale::Linear => v,
            Scale::Log => v.log10(),
        }
    }
}

impl Figure for BarsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (
            (160 + 130 * self.data.results.planners.len() as u32).max(560),
            460,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let d = self.data;
        let bars: Vec<Option<Bar>> = d
            .results
            .planners
            .iter()
            .map(|p| Bar::of_metric(p, self.metric, d.results.runs))
            .collect();
        // Seconds far below one read better in ms or µs.
        let (factor, unit) = time_unit(self.metric.unit, &bars);
        let title = title(self.metric);
        let bars: Vec<Option<Bar>> = bars
            .into_iter()
            .map(|b| {
                b.map(|b| Bar {
                    value: b.value * factor,
                    lo: b.lo * factor,
                    hi: b.hi * factor,
                    ..b
                })
            })
            .collect();
        let scale = Scale::of(&bars);
        let tops = bars
            .iter()
            .flatten()
            .map(|b| if b.hi.is_finite() { b.hi } else { b.value });
        let (y0, y1) = match scale {
            Scale::Linear => {
                let top = tops.fold(0.0f64, f64::max);
                (0.0, if top > 0.0 { top * 1.2 } else { 1.0 })
            }
            Scale::Log => {
                let lo = bars
                    .iter()
                    .flatten()
                    .map(|b| if b.lo > 0.0 { b.lo } else { b.value })
                    .fold(f64::INFINITY, f64::min);
                let top = tops.fold(0.0f64, f64::max);
                ((lo.log10() - 0.5).floor(), top.log10() + 0.4)
            }
        };
        let n = bars.len().max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(title, font(17.0))
            .margin(14)
            .x_label_area_size(34)
            .y_label_area_size(70)
            .build_cartesian_2d((0..n - 1).into_segmented(), y0..y1)
            .map_err(draw_err)?;
        let names: Vec<String> = d.results.planners.iter().map(|p| p.name.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc(format!(
                "{unit}{}",
                if scale == Scale::Log { " (log)" } else { "" },
            ))
            .x_desc(format!(
                "mean and 95 % confidence interval over {} runs{}",
                d.results.runs,
                if bars.iter().flatten().any(|b| !b.symmetric) {
                    " (Wilson's for a rate)"
                } else {
                    ""
                }
            ))
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .y_label_formatter(&|v| match scale {
                Scale::Linear => tick(*v, y1 - y0),
                Scale::Log => short(10f64.powf(*v)),
            })
            .label_style(font(13.0))
            .axis_desc_style(font(13.0))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(draw_err)?;
        let pad = (y1 - y0) * 0.02;
        for (i, bar) in bars.iter().enumerate() {
            let at = || SegmentValue::CenterOf(i);
            let Some(b) = bar else {
                chart
                    .draw_series([Text::new("n/a", (at(), y0 + 3.0 * pad), centred(14.0))])
                    .map_err(draw_err)?;
                continue;
            };
            let mut rect = Rectangle::new(
                [
                    (SegmentValue::Exact(i), y0),
                    (SegmentValue::Exact(i + 1), scale.y(b.value)),
                ],
                planner_colour(i).mix(0.85).filled(),
            );
            rect.set_margin(0, 0, 18, 18);
            chart.draw_series([rect]).map_err(draw_err)?;
            let interval = b.lo.is_finite() && b.hi.is_finite();
            if interval {
                let lo = scale.y(b.lo.max(0.0)).max(y0);
                let hi = scale.y(b.hi);
                let whisker = PathElement::new([(at(), lo), (at(), hi)], BLACK.stroke_width(2));
                chart.draw_series([whisker]).map_err(draw_err)?;
                let cap = |y: f64| {
                    EmptyElement::at((at(), y))
                        + PathElement::new([(-8, 0), (8, 0)], BLACK.stroke_width(2))
                };
                chart.draw_series([cap(lo), cap(hi)]).map_err(draw_err)?;
            }
            let label = match (interval, b.symmetric) {
                (true, true) => {
                    // Identical runs leave rounding noise (1e-15) as their spread.
                    let half = b.hi - b.value;
                    let half = if half <= 1e-9 * b.value.abs().max(1.0) {
                        0.0
                    } else {
                        half
                    };
                    format!("{} ± {}", short(b.value), short(half))
                }
                (true, false) => format!("{} [{}, {}]", short(b.value), short(b.lo), short(b.hi)),
                (false, _) => short(b.value),
            };
            let y = scale.y(if interval { b.hi } else { b.value });
            chart
                .draw_series([Text::new(label, (at(), y + pad), centred(13.0))])
                .map_err(draw_err)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals() {
        let b = Bar::of_stat(&StatIn {
            n: 2,
            mean: Some(2.0),
            std: Some(2f64.sqrt()),
        })
        .expect("a bar");
        assert!((b.hi - b.value - 12.706).abs() < 1e-9);
        let one = Bar::of_stat(&StatIn {
            n: 1,
            mean: Some(2.0),
            std: None,
        })
        .expect("a bar");
        assert!(one.hi.is_nan(), "one run: no interval");
        // Wilson, 30 of 30: the interval is (0.886, 1.0), not zero-width.
        let r = Bar::of_rate(Some(1.0), 30).expect("a bar");
        assert!((r.lo - 0.886).abs() < 1e-3 && (r.hi - 1.0).abs() < 1e-9);
        assert_eq!(Bar::of_rate(None, 30), None);
        let tiny = [Some(Bar {
            value: 2e-6,
            lo: 1e-6,
            hi: 3e-6,
            symmetric: true,
        })];
        assert_eq!(
            time_unit("CPU s per decision", &tiny),
            (1e6, "CPU µs per decision".into())
        );
        assert_eq!(time_unit("cells", &tiny), (1.0, "cells".into()));
        assert_eq!(
            (tick(40.0, 80.0), tick(0.4, 1.2), tick(0.02, 0.05)),
            ("40".into(), "0.4".into(), "0.020".into())
        );
    }
}
