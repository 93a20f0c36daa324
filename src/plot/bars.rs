//! One bar chart per metric: each planner's mean over runs with its 95 % confidence
//! interval (Student's t on the runs' values; Wilson's interval for success rates, which
//! stays inside 0..1 and is not zero-width at 0 or 1).

use super::PlotError;
use super::data::{CompareIn, PaperValue, PlannerIn, PlotData, StatIn, SummaryIn};
use super::figure::{Figure, centred, draw_err, font, house_axes, pt, short, titled};
use super::keys::{self, Symbol};
use amrlab_engine::experiment::metrics::metric::Fold;
use amrlab_engine::experiment::metrics::{Level, Metric, t975};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A paper's value more than this many times our largest bar is drawn off the axis.
const OFF_SCALE: f64 = 3.0;

/// The size of the tests' text under the planners' names, points.
const TEST_PT: f64 = 8.5;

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
pub(crate) fn title(m: &Metric) -> String {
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

/// The factor and unit a metric reads best in: seconds below 1 as ms and below 1 ms as
/// µs, metres below 1 as mm (the word `s` or `m` in its unit); other units as they are.
pub(crate) fn display_unit(unit: &str, top: f64) -> (f64, String) {
    let words: Vec<&str> = unit.split_whitespace().collect();
    let base = |w: &str| w.trim_end_matches(',').to_string();
    let Some(i) = words.iter().position(|w| base(w) == "s" || base(w) == "m") else {
        return (1.0, unit.to_string());
    };
    let (factor, prefixed) = match (base(words[i]).as_str(), top) {
        ("s", t) if t > 0.0 && t < 1e-3 => (1e6, "µs"),
        ("s", t) if t > 0.0 && t < 1.0 => (1e3, "ms"),
        ("m", t) if t > 0.0 && t < 1.0 => (1e3, "mm"),
        _ => return (1.0, unit.to_string()),
    };
    let mut out: Vec<String> = words.iter().map(|w| w.to_string()).collect();
    out[i] = words[i].replacen(&base(words[i]), prefixed, 1);
    (factor, out.join(" "))
}

/// A linear axis tick with as many decimals as the axis' span needs.
pub(crate) fn tick(v: f64, span: f64) -> String {
    // About ten ticks: one decimal per factor of ten below a step of 1.
    let decimals = (-(span / 10.0).log10().floor()).clamp(0.0, 6.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    }
}

/// A p-value for a figure: three decimals, `< 0.001` below them.
fn p_text(p: f64) -> String {
    if p < 1e-3 {
        "p < 0.001".into()
    } else {
        format!("p = {p:.3}")
    }
}

/// The test against the reference marked on a bar. A mean is tested with Welch's t and
/// sized by Cohen's d (the bar shows the mean); a rate, whose runs are 0 or 1, by
/// Mann-Whitney U and Cliff's delta (which on 0/1 samples is the difference of the rates).
/// (Spelled out: the bundled font's subset has no Greek letters.)
fn against(c: &CompareIn, rate: bool) -> Option<String> {
    let (p, effect, name) = if rate {
        (c.mann_whitney_p, c.cliffs_delta, "delta")
    } else {
        (c.welch_p, c.cohens_d, "d")
    };
    match (p, effect) {
        (Some(p), Some(e)) => Some(format!("{}, {name} = {}", p_text(p), fixed2(e))),
        (Some(p), None) => Some(p_text(p)),
        (None, Some(e)) => Some(format!("{name} = {}", fixed2(e))),
        // No spread on either side (identical runs): nothing to test, said so.
        (None, None) => Some("p = n/a".into()),
    }
}

/// Two decimals, no "-0.00".
fn fixed2(v: f64) -> String {
    let s = format!("{v:.2}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0.00".into()
    } else {
        s
    }
}

/// The label over a bar: mean ± half-width, or a rate with its interval.
fn label(b: &Bar) -> String {
    let interval = b.lo.is_finite() && b.hi.is_finite();
    match (interval, b.symmetric) {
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
    }
}

pub struct BarsFigure<'a> {
    pub data: &'a PlotData,
    pub metric: &'a Metric,
}

impl BarsFigure<'_> {
    /// The key's line for the tests marked on the bars, when any is.
    fn tests_entry(reference: Option<&str>, rate: bool) -> (Symbol, String) {
        let tests = if rate {
            "Mann-Whitney p, Cliff's delta"
        } else {
            "Welch's t-test p, Cohen's d"
        };
        let against = reference.map_or_else(|| "the reference".to_string(), str::to_string);
        (
            Symbol::Text,
            format!("under the names: {tests} against {against} (two-sided)"),
        )
    }

    /// The key: the paper's marker and its tables, when the experiment has any.
    fn entries(papers: &[Option<PaperValue>], y1: f64, factor: f64) -> Vec<(Symbol, String)> {
        if papers.iter().all(Option::is_none) {
            return Vec::new();
        }
        let mut tables: Vec<u32> = papers.iter().flatten().filter_map(|p| p.table).collect();
        tables.sort_unstable();
        tables.dedup();
        let tables = match tables.as_slice() {
            [] => String::new(),
            [t] => format!(" (Table {t})"),
            ts => format!(
                " (Tables {})",
                ts.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
            ),
        };
        let (above, on): (Vec<f64>, Vec<f64>) = papers
            .iter()
            .flatten()
            .map(|p| p.value * factor)
            .partition(|&v| v > y1);
        let mut e = Vec::new();
        if !on.is_empty() {
            e.push((Symbol::Diamond, format!("the paper's value{tables}")));
        }
        if !above.is_empty() {
            let what = if on.is_empty() { tables } else { String::new() };
            e.push((
                Symbol::Triangle(BLACK),
                format!("the paper's value{what}, far above the axis"),
            ));
        }
        e
    }
}

impl Figure for BarsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (
            (160 + 120 * self.data.results.planners.len() as u32).max(560),
            440,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let d = self.data;
        let m = self.metric;
        let planners = &d.results.planners;
        let raw: Vec<Option<Bar>> = planners
            .iter()
            .map(|p| Bar::of_metric(p, m, d.results.runs))
            .collect();
        let papers: Vec<Option<PaperValue>> = planners.iter().map(|p| p.paper_value(m)).collect();
        let top_raw = raw.iter().flatten().map(|b| b.value).fold(0.0f64, f64::max);
        let (factor, unit) = display_unit(m.unit, top_raw);
        let scaled = |v: f64| v * factor;
        let bars: Vec<Option<Bar>> = raw
            .into_iter()
            .map(|b| {
                b.map(|b| Bar {
                    value: scaled(b.value),
                    lo: scaled(b.lo),
                    hi: scaled(b.hi),
                    ..b
                })
            })
            .collect();
        // A rate's axis is the whole of 0..1; any other starts at 0 with room above.
        let (y0, y1) = if m.fold == Fold::Rate {
            (0.0, 1.0)
        } else {
            let ours = bars
                .iter()
                .flatten()
                .map(|b| if b.hi.is_finite() { b.hi } else { b.value })
                .fold(0.0f64, f64::max);
            // The paper's values join the axis unless they would flatten our bars; those
            // far above are drawn at the top, with their value.
            let top = papers
                .iter()
                .flatten()
                .map(|p| scaled(p.value))
                .filter(|&v| ours <= 0.0 || v <= OFF_SCALE * ours)
                .fold(ours, f64::max);
            (0.0, if top > 0.0 { top * 1.15 } else { 1.0 })
        };
        let rate = m.fold == Fold::Rate;
        let reference = d.results.reference.as_deref();
        let mut tests: Vec<Option<String>> = planners
            .iter()
            .map(|p| {
                let c = d.results.comparison(&p.name, m)?;
                against(c, rate)
            })
            .collect();
        let tested = tests.iter().any(Option::is_some);
        if tested
            && let Some(r) = planners
                .iter()
                .position(|p| Some(p.name.as_str()) == reference)
        {
            tests[r] = Some("reference".into());
        }
        let mut entries = Self::entries(&papers, y1, factor);
        if tested {
            entries.push(Self::tests_entry(reference, rate));
        }
        let (w, h) = root.dim_in_pixel();
        let kh = keys::height(&entries, w).min(h / 3);
        let (plot, key) = root.split_vertically(h - kh);
        let n = bars.len().max(1);
        let plot = titled(&plot, &title(m))?;
        let test_line = (pt(TEST_PT) * 1.4).ceil() as u32;
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .margin_top(6)
            .x_label_area_size(44 + if tested { test_line } else { 0 })
            .y_label_area_size(64)
            .build_cartesian_2d((0..n - 1).into_segmented(), y0..y1)
            .map_err(draw_err)?;
        let names: Vec<String> = planners.iter().map(|p| p.name.clone()).collect();
        let over = if bars.iter().flatten().any(|b| !b.symmetric) {
            "rate and Wilson's 95 % interval"
        } else {
            "mean and 95 % confidence interval (Student's t)"
        };
        house_axes(&mut chart.configure_mesh())
            .disable_x_mesh()
            .y_desc(unit)
            .x_desc(format!("{over} over {} runs", d.results.runs))
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .y_label_formatter(&|v| tick(*v, y1 - y0))
            .draw()
            .map_err(draw_err)?;
        // Each test under its planner's name, between the name and the axis title.
        let (_, rows) = chart.plotting_area().get_pixel_range();
        let base = plot.get_base_pixel();
        for (i, text) in tests.iter().enumerate() {
            let Some(text) = text else { continue };
            let (x, _) = chart.backend_coord(&(SegmentValue::CenterOf(i), y0));
            let y = rows.end + (pt(9.0) * 1.3).round() as i32 + 8;
            plot.draw(&Text::new(
                text.clone(),
                (x - base.0, y - base.1),
                font(TEST_PT).pos(Pos::new(HPos::Center, VPos::Top)),
            ))
            .map_err(draw_err)?;
        }
        let plot_h = f64::from(chart.plotting_area().dim_in_pixel().1.max(1));
        // Data units per figure unit, to place labels a few units off what they label.
        let per = (y1 - y0) / plot_h;
        let label_h = pt(9.0) * 1.3 * per;
        for (i, bar) in bars.iter().enumerate() {
            let at = || SegmentValue::CenterOf(i);
            let Some(b) = bar else {
                chart
                    .draw_series([Text::new("n/a", (at(), y0 + 4.0 * per), centred(9.0))])
                    .map_err(draw_err)?;
                continue;
            };
            let mut rect = Rectangle::new(
                [
                    (SegmentValue::Exact(i), y0),
                    (SegmentValue::Exact(i + 1), b.value.min(y1)),
                ],
                d.colours[i].filled(),
            );
            rect.set_margin(0, 0, 16, 16);
            chart.draw_series([rect]).map_err(draw_err)?;
            let interval = b.lo.is_finite() && b.hi.is_finite();
            if interval {
                let (lo, hi) = (b.lo.max(y0), b.hi.min(y1));
                let whisker = PathElement::new([(at(), lo), (at(), hi)], BLACK.stroke_width(2));
                chart.draw_series([whisker]).map_err(draw_err)?;
                let cap = |y: f64| {
                    EmptyElement::at((at(), y))
                        + PathElement::new([(-8, 0), (8, 0)], BLACK.stroke_width(2))
                };
                chart.draw_series([cap(lo), cap(hi)]).map_err(draw_err)?;
            }
            if let Some(p) = papers[i] {
                let v = scaled(p.value);
                if v > y1 {
                    chart
                        .draw_series([EmptyElement::at((at(), y1))
                            + TriangleMarker::new((0, 8), 7, BLACK.filled())
                            + Text::new(
                                format!("paper: {}", short(v)),
                                (12, 8),
                                font(8.5).pos(Pos::new(HPos::Left, VPos::Center)),
                            )])
                        .map_err(draw_err)?;
                } else {
                    let corners = [(0, -7), (7, 0), (0, 7), (-7, 0)];
                    chart
                        .draw_series([EmptyElement::at((at(), v.max(y0)))
                            + Polygon::new(corners.to_vec(), WHITE.filled())
                            + PathElement::new(
                                [corners[0], corners[1], corners[2], corners[3], corners[0]],
                                BLACK.stroke_width(2),
                            )])
                        .map_err(draw_err)?;
                }
            }
            // Over the whisker when it fits under the axis' top, else inside the bar on a
            // white ground.
            let above = if interval { b.hi } else { b.value } + 3.0 * per;
            let text = label(b);
            if above + label_h <= y1 {
                chart
                    .draw_series([Text::new(text, (at(), above), centred(9.0))])
                    .map_err(draw_err)?;
            } else {
                // The label's baseline a line below the bar's top.
                let y = (b.value.min(y1) - 5.0 * per - label_h).max(y0 + label_h);
                let tw = super::canvas::text::Layout::new(&text, pt(9.0)).width;
                let half = (tw / 2.0 + 3.0).round() as i32;
                let lh = (label_h / per).round() as i32;
                chart
                    .draw_series([EmptyElement::at((at(), y))
                        + Rectangle::new([(-half, -lh), (half, 3)], WHITE.mix(0.85).filled())
                        + Text::new(text, (0, 0), centred(9.0))])
                    .map_err(draw_err)?;
            }
        }
        keys::draw(&key, &entries)?;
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
            display_unit("CPU s per decision", tiny[0].unwrap().value),
            (1e6, "CPU µs per decision".into())
        );
        assert_eq!(display_unit("cells", 2e-6), (1.0, "cells".into()));
        assert_eq!(
            display_unit("m, disc to disc", 0.08),
            (1e3, "mm, disc to disc".into())
        );
        assert_eq!(display_unit("m", 1.9), (1.0, "m".into()));
        assert_eq!(display_unit("s", 5.3), (1.0, "s".into()));
        assert_eq!(tick(-0.0001, 1.0), "0.0");
        let c = CompareIn {
            planner: "QL".into(),
            welch_p: Some(0.01234),
            mann_whitney_p: Some(0.0004),
            cohens_d: Some(-1.234),
            cliffs_delta: Some(-0.004),
        };
        assert_eq!(against(&c, false).as_deref(), Some("p = 0.012, d = -1.23"));
        assert_eq!(
            against(&c, true).as_deref(),
            Some("p < 0.001, delta = 0.00")
        );
        let none = CompareIn {
            welch_p: None,
            cohens_d: None,
            ..c
        };
        assert_eq!(against(&none, false).as_deref(), Some("p = n/a"));
        assert_eq!(
            (tick(40.0, 80.0), tick(0.4, 1.2), tick(0.02, 0.05)),
            ("40".into(), "0.4".into(), "0.020".into())
        );
    }
}
