//! `amrlab plot DIR --animate K`: one execution as an animated GIF, a frame per N ticks
//! (`--every N`): the map, the patrol lines, the learned route and the grid walk, the path
//! travelled so far, the robot and the patrols where they were. The ticks come from the
//! CSV of `amrlab run --trace FILE` (`--ticks FILE`, else `trace.csv` in DIR); frame i shows
//! the last tick of ticks i*N .. (i+1)*N - 1, so the last frame is the end of the run, and
//! each frame lasts as long as its N ticks took (at least 20 ms, what viewers honour).

use super::PlotError;
use super::canvas::{Scene, raster};
use super::data::{PlotData, RunId};
use super::figure::{Figure, Size, draw_err, font};
use super::paths::draw_map;
use super::ticks::Tick;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What to animate.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimateOptions {
    /// The run, from 1.
    pub run: u32,
    /// The planner whose run it is (default: the first of the results).
    pub planner: Option<String>,
    /// Ticks per frame.
    pub every: u32,
    pub dpi: f64,
    pub size: Option<Size>,
    /// The trace (else `trace.csv` in the results folder).
    pub ticks: Option<PathBuf>,
}

/// The bounds of `--every`.
pub const EVERY: (u32, u32) = (1, 10_000);
/// The most frames a GIF gets (a long run wants a larger `--every`).
pub const MAX_FRAMES: usize = 2000;

const TRAVELLED: RGBColor = RGBColor(213, 94, 0);
const PATROL: RGBColor = RGBColor(0, 114, 178);

/// One frame: the state after tick `upto` (an index into `ticks`).
struct Frame<'a> {
    data: &'a PlotData,
    planner: usize,
    run: u32,
    ticks: &'a [Tick],
    upto: usize,
}

impl Frame<'_> {
    fn map_m(&self) -> (f64, f64) {
        let (g, cs) = (&self.data.grid, self.data.cell_m());
        (g.width() as f64 * cs, g.height() as f64 * cs)
    }
}

impl Figure for Frame<'_> {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.map_m();
        let s = (560.0 / w).min(440.0 / h);
        ((w * s) as u32 + 70, (h * s) as u32 + 80)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let d = self.data;
        let (mw, mh) = self.map_m();
        let (w, h) = root.dim_in_pixel();
        // The map keeps its aspect inside whatever size the frame has.
        let s = (f64::from(w.saturating_sub(70)) / mw).min(f64::from(h.saturating_sub(80)) / mh);
        let (bw, bh) = ((mw * s) as u32 + 60, (mh * s) as u32 + 70);
        let area = root.clone().shrink(
            (
                (w.saturating_sub(bw) / 2) as i32,
                (h.saturating_sub(bh) / 2) as i32,
            ),
            (bw.min(w), bh.min(h)),
        );
        let now = &self.ticks[self.upto];
        let name = &d.results.planners[self.planner].name;
        let title = format!(
            "{name}, run {}: t = {:.2} s, tick {} of {}",
            self.run,
            now.time_s,
            self.upto + 1,
            self.ticks.len()
        );
        area.draw(&Text::new(
            title,
            ((bw / 2) as i32, 12),
            font(10.0).pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(draw_err)?;
        let chart_area = area.clone().shrink((0, 26), (bw, bh - 26));
        let mut chart = ChartBuilder::on(&chart_area)
            .x_label_area_size(34)
            .y_label_area_size(44)
            .margin_right(6)
            .build_cartesian_2d(0.0..mw, mh..0.0)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(font(8.0))
            .axis_desc_style(font(9.0))
            .draw()
            .map_err(draw_err)?;
        draw_map(&mut chart, d)?;
        let id = RunId {
            seed: d.results.seed,
            run: self.run,
        };
        if let Some(p) = d.paths[self.planner].get(&id) {
            chart
                .draw_series(LineSeries::new(
                    p.learned.iter().copied(),
                    BLACK.stroke_width(1),
                ))
                .map_err(draw_err)?;
            if !p.walked.is_empty() {
                let walk = RGBColor(230, 159, 0).stroke_width(1);
                chart
                    .draw_series(DashedLineSeries::new(p.walked.iter().copied(), 4, 3, walk))
                    .map_err(draw_err)?;
            }
        }
        let trail: Vec<(f64, f64)> = self.ticks[..=self.upto]
            .iter()
            .filter_map(|t| t.poses.first().copied().flatten().map(|p| (p.0, p.1)))
            .collect();
        chart
            .draw_series(LineSeries::new(trail, TRAVELLED.stroke_width(2)))
            .map_err(draw_err)?;
        let cs = d.cell_m();
        let r_px = ((cs * 0.45) * s).round().max(3.0) as i32;
        for (i, pose) in now.poses.iter().enumerate() {
            let Some((x, y, heading)) = *pose else {
                continue;
            };
            let colour = if i == 0 { TRAVELLED } else { PATROL };
            let nose = (
                (heading.cos() * f64::from(r_px) * 1.6).round() as i32,
                (heading.sin() * f64::from(r_px) * 1.6).round() as i32,
            );
            chart
                .draw_series([EmptyElement::at((x, y))
                    + Circle::new((0, 0), r_px, colour.filled())
                    + PathElement::new([(0, 0), nose], BLACK.stroke_width(2))])
                .map_err(draw_err)?;
        }
        let centre = |c: &amrlab_engine::grid::Cell| {
            ((f64::from(c.x) + 0.5) * cs, (f64::from(c.y) + 0.5) * cs)
        };
        chart
            .draw_series([
                Circle::new(centre(&d.results.start), 4, RGBColor(0, 158, 115).filled()),
                Circle::new(centre(&d.results.goal), 5, BLACK.stroke_width(2)),
            ])
            .map_err(draw_err)?;
        Ok(())
    }
}

/// The frames' tick indices: the last tick of each block of `every`.
pub fn frame_ticks(ticks: usize, every: u32) -> Vec<usize> {
    let n = every.max(1) as usize;
    (0..ticks.div_ceil(n))
        .map(|i| ((i + 1) * n - 1).min(ticks - 1))
        .collect()
}

/// At most 256 colours for all frames: the most frequent ones, every other pixel to its
/// nearest (anti-aliased edges are blends of the figure's few colours).
fn palette(frames: &[Vec<u8>]) -> (Vec<[u8; 3]>, HashMap<[u8; 3], u8>) {
    let mut count: HashMap<[u8; 3], u64> = HashMap::new();
    for f in frames {
        for p in f.chunks_exact(3) {
            *count.entry([p[0], p[1], p[2]]).or_default() += 1;
        }
    }
    let mut by: Vec<([u8; 3], u64)> = count.into_iter().collect();
    // Most frequent first; equal counts by colour, so the palette is the same every time.
    by.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let colours: Vec<[u8; 3]> = by.iter().take(256).map(|c| c.0).collect();
    let near = |c: [u8; 3]| -> u8 {
        let d = |p: &[u8; 3]| {
            (0..3)
                .map(|k| (i32::from(p[k]) - i32::from(c[k])).pow(2))
                .sum::<i32>()
        };
        colours
            .iter()
            .enumerate()
            .min_by_key(|(i, p)| (d(p), *i))
            .map_or(0, |(i, _)| i as u8)
    };
    let index: HashMap<[u8; 3], u8> = by.iter().map(|(c, _)| (*c, near(*c))).collect();
    (colours, index)
}

/// Write the animation of one execution into `out`; returns the file.
pub fn animate(dir: &Path, out: &Path, opts: &AnimateOptions) -> Result<PathBuf, PlotError> {
    if !(EVERY.0..=EVERY.1).contains(&opts.every) {
        return Err(PlotError::BadInput(format!(
            "--every {}: expected {}..={} ticks per frame",
            opts.every, EVERY.0, EVERY.1
        )));
    }
    let dir = &one_results_folder(dir, opts.run)?;
    let mut data = PlotData::read(dir)?;
    if let Some(t) = &opts.ticks {
        data.ticks = Some(super::ticks::Ticks::read(t)?);
    }
    let Some(trace) = data.ticks.as_ref() else {
        return Err(PlotError::BadInput(format!(
            "--animate needs the run's ticks: {} has no trace.csv; record them with `amrlab run EXP.toml --out DIR --trace DIR/trace.csv`, or give `--ticks FILE`",
            dir.display()
        )));
    };
    let planners = &data.results.planners;
    let planner = match &opts.planner {
        None => 0,
        Some(name) => planners
            .iter()
            .position(|p| &p.name == name)
            .ok_or_else(|| {
                PlotError::BadInput(format!(
                    "--planner {name}: the results have {}",
                    planners
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?,
    };
    let name = planners
        .get(planner)
        .map(|p| p.name.clone())
        .ok_or_else(|| PlotError::BadInput("the results have no planners".into()))?;
    let ticks = trace.of(&name, opts.run).ok_or_else(|| {
        PlotError::BadInput(format!(
            "{}: no ticks of {name} run {}; it has {}",
            trace.source,
            opts.run,
            trace.contents()
        ))
    })?;
    let at = frame_ticks(ticks.len(), opts.every);
    if at.len() > MAX_FRAMES {
        return Err(PlotError::BadInput(format!(
            "--every {} makes {} frames of {} ticks; at most {MAX_FRAMES}: use --every {} or more",
            opts.every,
            at.len(),
            ticks.len(),
            ticks.len().div_ceil(MAX_FRAMES)
        )));
    }
    let mut frames = Vec::with_capacity(at.len());
    let mut size = (0, 0);
    for &upto in &at {
        let frame = Frame {
            data: &data,
            planner,
            run: opts.run,
            ticks,
            upto,
        };
        let scene: Scene = super::figure::scene(&frame, opts.size.map(Size::units))?;
        let px = raster::render(&scene, opts.dpi).ok_or_else(|| {
            PlotError::BadInput(format!("a frame at {} DPI is too large", opts.dpi))
        })?;
        size = (px.width(), px.height());
        frames.push(raster::rgb(&px));
    }
    let (w, h) = (
        u16::try_from(size.0).map_err(|_| {
            PlotError::BadInput("a GIF is at most 65535 px wide: lower --dpi".into())
        })?,
        u16::try_from(size.1).map_err(|_| {
            PlotError::BadInput("a GIF is at most 65535 px high: lower --dpi".into())
        })?,
    );
    let (colours, index) = palette(&frames);
    let flat: Vec<u8> = colours.iter().flatten().copied().collect();
    let mut bytes = Vec::new();
    {
        let gif_err = |e: gif::EncodingError| PlotError::Draw(format!("GIF: {e}"));
        let mut enc = gif::Encoder::new(&mut bytes, w, h, &flat).map_err(gif_err)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
        let mut prev_t = ticks[0].time_s;
        let mut prev: Option<Vec<u8>> = None;
        for (k, rgb) in frames.iter().enumerate() {
            let t = ticks[at[k]].time_s;
            // A frame lasts as long as its ticks took, in hundredths of a second.
            let delay = if k == 0 { 0.0 } else { t - prev_t };
            prev_t = t;
            let indexed: Vec<u8> = rgb
                .chunks_exact(3)
                .map(|p| index.get(&[p[0], p[1], p[2]]).copied().unwrap_or(0))
                .collect();
            // After the first frame only the box that changed is stored, over the last.
            let (x0, y0, fw, fh) = match &prev {
                None => (0, 0, w, h),
                Some(p) => changed_box(p, &indexed, w, h),
            };
            let mut pixels = Vec::with_capacity(usize::from(fw) * usize::from(fh));
            for y in y0..y0 + fh {
                let row = usize::from(y) * usize::from(w);
                pixels
                    .extend_from_slice(&indexed[row + usize::from(x0)..row + usize::from(x0 + fw)]);
            }
            let mut f = gif::Frame::from_indexed_pixels(fw, fh, pixels, None);
            f.left = x0;
            f.top = y0;
            f.dispose = gif::DisposalMethod::Keep;
            f.delay = ((delay * 100.0).round() as u16).max(2);
            enc.write_frame(&f).map_err(gif_err)?;
            prev = Some(indexed);
        }
    }
    std::fs::create_dir_all(out)
        .map_err(|e| PlotError::Io(format!("cannot create {}: {e}", out.display())))?;
    let file = out.join(format!("animate-{}-run{}.gif", stem_part(&name), opts.run));
    super::figure::save(&file, &bytes)?;
    Ok(file)
}

/// The results folder of `dir`: itself, or, for a folder of folders, an error that names
/// the folders to give instead (one execution is of one seed's run).
fn one_results_folder(dir: &Path, run: u32) -> Result<PathBuf, PlotError> {
    use super::folders::{Layout, classify};
    let pick = |what: &str, options: Vec<PathBuf>| {
        let shown: Vec<String> = options
            .iter()
            .take(4)
            .map(|p| p.display().to_string())
            .collect();
        PlotError::BadInput(format!(
            "{} is {what}: --animate {run} draws one seed's run; give one of its results folders ({}{})",
            dir.display(),
            shown.join(", "),
            if options.len() > 4 { ", ..." } else { "" }
        ))
    };
    match classify(dir)? {
        Layout::Results(r) => Ok(r),
        Layout::Seeds(s) => Err(pick(
            "a --seeds folder",
            s.seeds.into_iter().map(|(_, p)| p).collect(),
        )),
        Layout::Sweep(vs) => Err(pick(
            "a sweep",
            vs.into_iter()
                .flat_map(|v| match v.seeds {
                    Some(s) => s.seeds.into_iter().map(|(_, p)| p).collect(),
                    None => vec![v.results],
                })
                .collect(),
        )),
        Layout::Scen(_) => Err(PlotError::BadInput(format!(
            "{} holds scenario reports; --animate needs the results of `amrlab run EXP.toml --out DIR --trace DIR/trace.csv`",
            dir.display()
        ))),
    }
}

/// The smallest box (left, top, width, height) holding every pixel that differs between
/// two frames; one pixel when none does (a GIF frame cannot be empty).
fn changed_box(a: &[u8], b: &[u8], w: u16, h: u16) -> (u16, u16, u16, u16) {
    let (w_, h_) = (usize::from(w), usize::from(h));
    let (mut x0, mut y0, mut x1, mut y1) = (w_, h_, 0, 0);
    for y in 0..h_ {
        let (ra, rb) = (&a[y * w_..(y + 1) * w_], &b[y * w_..(y + 1) * w_]);
        if ra == rb {
            continue;
        }
        let first = ra.iter().zip(rb).position(|(p, q)| p != q).unwrap_or(0);
        let last = ra.iter().zip(rb).rposition(|(p, q)| p != q).unwrap_or(0);
        (x0, x1, y0, y1) = (x0.min(first), x1.max(last), y0.min(y), y1.max(y));
    }
    if x0 > x1 || y0 > y1 {
        return (0, 0, 1, 1);
    }
    // Every index fits: the box lies inside a frame of u16 sides.
    let c = |v: usize| v as u16;
    (c(x0), c(y0), c(x1 - x0 + 1), c(y1 - y0 + 1))
}

/// A planner name as part of a file name: `A*` as `Astar`, other non-alphanumerics `_`.
fn stem_part(name: &str) -> String {
    name.replace('*', "star")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_per_block_of_ticks_ending_at_the_last() {
        assert_eq!(
            frame_ticks(110, 10),
            vec![9, 19, 29, 39, 49, 59, 69, 79, 89, 99, 109]
        );
        assert_eq!(frame_ticks(111, 10).len(), 12);
        assert_eq!(frame_ticks(111, 10).last(), Some(&110));
        assert_eq!(frame_ticks(3, 1), vec![0, 1, 2]);
        assert_eq!(stem_part("A*"), "Astar");
        let (a, mut b) = (vec![0u8; 12], vec![0u8; 12]);
        assert_eq!(changed_box(&a, &b, 4, 3), (0, 0, 1, 1));
        b[5] = 1; // (1, 1)
        b[10] = 2; // (2, 2)
        assert_eq!(changed_box(&a, &b, 4, 3), (1, 1, 2, 2));
        assert_eq!(stem_part("DMMTQL no target"), "DMMTQL_no_target");
    }
}
