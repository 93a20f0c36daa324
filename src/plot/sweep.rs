//! Folders of folders: a `--seeds` folder (each seed's figures, the pooled ones, and each
//! metric against the seed) and a sweep (each variant's figures and each metric against
//! the swept value). The cross-folder figure: per planner, its mean and 95 % interval at
//! each seed or variant, joined by a line.

use super::bars::{self, Bar};
use super::data::PlotData;
use super::figure::{self, Figure, draw_err, house_axes};
use super::folders::{Seeds, Variant};
use super::keys::{self, Symbol};
use super::{PlotError, PlotOptions, Plotted, palette, plot_data, read_data};
use amrlab_engine::experiment::metrics::Metric;
use amrlab_engine::experiment::metrics::metric::Fold;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One metric over several results: a column per folder (seed or variant).
struct AcrossFigure<'a> {
    metric: &'static Metric,
    /// The x axis' title and each column's label.
    axis: String,
    columns: Vec<String>,
    /// Each column's results.
    data: &'a [PlotData],
}

impl AcrossFigure<'_> {
    fn planners(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for d in self.data {
            for p in &d.results.planners {
                if !names.contains(&p.name) {
                    names.push(p.name.clone());
                }
            }
        }
        names
    }
}

impl Figure for AcrossFigure<'_> {
    fn size(&self) -> (u32, u32) {
        ((200 + 70 * self.columns.len() as u32).clamp(640, 1400), 460)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let m = self.metric;
        let names = self.planners();
        let colours = palette::colours(&names);
        // series[p][c]: planner p's bar at column c.
        let series: Vec<Vec<Option<Bar>>> = names
            .iter()
            .map(|name| {
                self.data
                    .iter()
                    .map(|d| {
                        let p = d.results.planners.iter().find(|p| &p.name == name)?;
                        Bar::of_metric(p, m, d.results.runs)
                    })
                    .collect()
            })
            .collect();
        let top = series
            .iter()
            .flatten()
            .flatten()
            .map(|b| if b.hi.is_finite() { b.hi } else { b.value })
            .fold(0.0f64, f64::max);
        let (factor, unit) = bars::display_unit(m.unit, top);
        let y1 = if m.fold == Fold::Rate {
            1.0
        } else if top > 0.0 {
            top * factor * 1.1
        } else {
            1.0
        };
        let entries: Vec<(Symbol, String)> = names
            .iter()
            .zip(&colours)
            .map(|(n, &colour)| {
                (
                    Symbol::Line {
                        colour,
                        width: 2,
                        dashed: false,
                    },
                    n.clone(),
                )
            })
            .collect();
        let (w, h) = root.dim_in_pixel();
        let kh = keys::height(&entries, w).min(h / 3);
        let (plot, key) = root.split_vertically(h - kh);
        let n = self.columns.len().max(1);
        let plot = figure::titled(&plot, &format!("{} against {}", bars::title(m), self.axis))?;
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .margin_top(6)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d((0..n - 1).into_segmented(), 0.0..y1)
            .map_err(draw_err)?;
        let columns = &self.columns;
        house_axes(&mut chart.configure_mesh())
            .disable_x_mesh()
            .y_desc(unit)
            .x_desc(format!(
                "{}; mean and 95 % interval over each folder's runs",
                self.axis
            ))
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => columns.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .y_label_formatter(&|v| bars::tick(*v, y1))
            .draw()
            .map_err(draw_err)?;
        let k = names.len() as i32;
        for (p, (bars_p, &colour)) in series.iter().zip(&colours).enumerate() {
            // Planners side by side within a column, so their intervals do not overlap.
            let dx = (2 * p as i32 - (k - 1)) * 5;
            let px = |c: usize, v: f64| {
                let (x, y) = chart.backend_coord(&(SegmentValue::CenterOf(c), v.min(y1)));
                (x + dx, y)
            };
            let points: Vec<(i32, i32)> = bars_p
                .iter()
                .enumerate()
                .filter_map(|(c, b)| b.map(|b| px(c, b.value * factor)))
                .collect();
            root.draw(&PathElement::new(points.clone(), colour.stroke_width(2)))
                .map_err(draw_err)?;
            for (c, b) in bars_p.iter().enumerate() {
                let Some(b) = b else { continue };
                if b.lo.is_finite() && b.hi.is_finite() {
                    let (lo, hi) = (px(c, (b.lo * factor).max(0.0)), px(c, b.hi * factor));
                    root.draw(&PathElement::new([lo, hi], colour.stroke_width(2)))
                        .map_err(draw_err)?;
                }
                root.draw(&Circle::new(px(c, b.value * factor), 4, colour.filled()))
                    .map_err(draw_err)?;
            }
        }
        keys::draw(&key, &entries)?;
        Ok(())
    }
}

/// The cross-folder figures (`{prefix}-<metric>`) of `data`, one per bar metric.
fn across(
    prefix: &str,
    axis: &str,
    columns: Vec<String>,
    data: &[PlotData],
    out: &Path,
    opts: &PlotOptions,
) -> Result<Vec<std::path::PathBuf>, PlotError> {
    let Some(first) = data.first() else {
        return Ok(Vec::new());
    };
    let mut files = Vec::new();
    for metric in super::bar_metrics(first) {
        let fig = AcrossFigure {
            metric,
            axis: axis.to_string(),
            columns: columns.clone(),
            data,
        };
        let stem = metric.figure_stem().replacen("bars", prefix, 1);
        files.extend(figure::write(&fig, out, &stem, &opts.output)?);
    }
    Ok(files)
}

/// A `--seeds` folder: `OUT/pooled/`, `OUT/seed-N/`, and `OUT/seeds-<metric>`.
pub fn plot_seeds(seeds: &Seeds, out: &Path, opts: &PlotOptions) -> Result<Plotted, PlotError> {
    let mut done = Plotted::default();
    let pooled = read_data(&seeds.pooled, opts)?;
    done.files
        .extend(plot_data(&pooled, &out.join("pooled"), opts)?);
    done.notes.push(format!(
        "{}: pooled over seeds {} -> {}",
        seeds.pooled.display(),
        seeds
            .seeds
            .iter()
            .map(|(s, _)| s.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        out.join("pooled").display()
    ));
    let mut per = Vec::new();
    // `--seed` picks among the pooled runs; a seed's folder has its own alone.
    let own = PlotOptions {
        seed: None,
        ..opts.clone()
    };
    for (seed, dir) in &seeds.seeds {
        let data = read_data(dir, &own)?;
        let to = out.join(format!("seed-{seed}"));
        done.files.extend(plot_data(&data, &to, &own)?);
        done.notes.push(format!(
            "{}: seed {seed} -> {}",
            dir.display(),
            to.display()
        ));
        per.push(data);
    }
    let columns = seeds.seeds.iter().map(|(s, _)| s.to_string()).collect();
    done.files
        .extend(across("seeds", "seed", columns, &per, out, opts)?);
    Ok(done)
}

/// A sweep: each variant's figures in `OUT/<variant>/`, and `OUT/sweep-<metric>`.
pub fn plot_sweep(
    variants: &[Variant],
    out: &Path,
    opts: &PlotOptions,
) -> Result<Plotted, PlotError> {
    let mut done = Plotted::default();
    let mut data = Vec::new();
    for v in variants {
        let to = out.join(&v.name);
        match &v.seeds {
            Some(s) => {
                let sub = plot_seeds(s, &to, opts)?;
                done.files.extend(sub.files);
                done.notes.extend(sub.notes);
            }
            None => {
                done.files
                    .extend(plot_data(&read_data(&v.results, opts)?, &to, opts)?);
                done.notes.push(format!(
                    "{}: variant -> {}",
                    v.results.display(),
                    to.display()
                ));
            }
        }
        data.push(read_data(&v.results, opts)?);
    }
    // One key: its values on the axis, in numeric order when they are numbers.
    let keys: Vec<String> = variants
        .first()
        .map(|v| v.values.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let label = |v: &Variant| {
        if v.values.len() == 1 {
            v.values[0].1.clone()
        } else {
            v.values
                .iter()
                .map(|(k, x)| format!("{}={x}", k.rsplit('.').next().unwrap_or(k)))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let mut order: Vec<usize> = (0..variants.len()).collect();
    let numeric: Option<Vec<f64>> = variants
        .iter()
        .map(|v| match v.values.as_slice() {
            [(_, x)] => x.parse::<f64>().ok(),
            _ => None,
        })
        .collect();
    if let Some(xs) = &numeric {
        order.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]));
    }
    let columns: Vec<String> = order.iter().map(|&i| label(&variants[i])).collect();
    let mut sorted = Vec::with_capacity(data.len());
    let mut slots: Vec<Option<PlotData>> = data.into_iter().map(Some).collect();
    for &i in &order {
        if let Some(d) = slots[i].take() {
            sorted.push(d);
        }
    }
    let axis = if keys.is_empty() {
        "variant".to_string()
    } else {
        keys.join(", ")
    };
    done.files
        .extend(across("sweep", &axis, columns, &sorted, out, opts)?);
    Ok(done)
}
