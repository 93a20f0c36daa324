//! `amrlab plot`.

use super::{Failure, bad_input, failed};
use amrlab::plot::animate::{AnimateOptions, animate};
use amrlab::plot::figure::{DPI, Format, Output, Size};
use amrlab::plot::{PlotError, PlotOptions, plot_dir};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct PlotArgs {
    /// A folder written by `amrlab run EXP.toml --out DIR` (with `--seeds`: its pooled/ and
    /// seed-N/ folders; a folder of such folders: a sweep, one per variant), or holding
    /// `amrlab scen FILE.scen --format json` reports (*.json).
    #[arg(value_name = "RESULTS_DIR")]
    pub dir: PathBuf,
    /// Where the figures go (default: RESULTS_DIR/plots).
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The run whose paths are drawn (from 1).
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub run: u32,
    /// The seed of that run, for pooled results (default: their first).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// The files of each figure: any of svg, png, pdf, comma-separated.
    #[arg(
        long,
        value_name = "LIST",
        default_value = "svg,png,pdf",
        value_delimiter = ','
    )]
    pub format: Vec<Format>,
    /// The PNG's (and GIF's) resolution, 50..=1200 dots per inch; SVG and PDF are vectors.
    #[arg(long, default_value_t = 100.0, value_name = "N")]
    pub dpi: f64,
    /// Every figure at this size: WIDTHxHEIGHT in inches, or with cm, mm or in (6.4x4.8,
    /// 16x12cm); default: each figure at its own (a bar chart 5.6 x 4.4 in).
    #[arg(long, value_name = "WxH")]
    pub size: Option<Size>,
    /// The execution ticks (the CSV of `amrlab run --trace FILE`) for the patrols'
    /// positions in the paths figure and for --animate (default: trace.csv in
    /// RESULTS_DIR, when it has one).
    #[arg(long, value_name = "FILE")]
    pub ticks: Option<PathBuf>,
    /// Write only an animated GIF of run K's execution (robot, patrols, planned and
    /// travelled path), from the ticks.
    #[arg(long, value_name = "K")]
    pub animate: Option<u32>,
    /// The planner whose run --animate draws (default: the first).
    #[arg(long, value_name = "NAME", requires = "animate")]
    pub planner: Option<String>,
    /// Ticks per frame of --animate, 1..=10000.
    #[arg(long, default_value_t = 5, value_name = "N", requires = "animate")]
    pub every: u32,
}

/// A plot failure with its exit code: bad input 2, anything else 1.
pub fn plot_failure(e: PlotError) -> Failure {
    match e {
        PlotError::BadInput(m) => bad_input(m),
        other => failed(other),
    }
}

/// Say what was written, in one line.
pub fn report_written(files: &[PathBuf], out: &Path) {
    let mut kinds: Vec<&str> = files
        .iter()
        .filter_map(|f| f.extension()?.to_str())
        .collect();
    kinds.sort_unstable();
    kinds.dedup();
    eprintln!(
        "wrote {} figure files ({}) to {}",
        files.len(),
        kinds.join(", ").to_uppercase(),
        out.display()
    );
}

pub fn cmd_plot(args: &PlotArgs) -> Result<(), Failure> {
    if !(DPI.0..=DPI.1).contains(&args.dpi) {
        return Err(bad_input(format!(
            "--dpi {}: expected {}..={} dots per inch",
            args.dpi, DPI.0, DPI.1
        )));
    }
    let out = args.out.clone().unwrap_or_else(|| args.dir.join("plots"));
    if let Some(run) = args.animate {
        let opts = AnimateOptions {
            run,
            planner: args.planner.clone(),
            every: args.every,
            dpi: args.dpi,
            size: args.size,
            ticks: args.ticks.clone(),
        };
        let file = animate(&args.dir, &out, &opts).map_err(plot_failure)?;
        println!("{}", file.display());
        return Ok(());
    }
    let mut formats = args.format.clone();
    formats.sort_unstable();
    formats.dedup();
    let opts = PlotOptions {
        run: args.run,
        seed: args.seed,
        output: Output {
            formats,
            dpi: args.dpi,
            size: args.size,
        },
        ticks: args.ticks.clone(),
    };
    let done = plot_dir(&args.dir, &out, &opts).map_err(plot_failure)?;
    for f in &done.files {
        println!("{}", f.display());
    }
    for n in &done.notes {
        eprintln!("{n}");
    }
    report_written(&done.files, &out);
    Ok(())
}
