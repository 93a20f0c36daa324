//! `amrlab run` and `amrlab check`.

use super::outdir::{self, Format, Opened, Out};
use super::progress::HeadlessObserver;
use super::signals::{self, StopSignals};
use super::{Failure, bad_input, failed};
use amrlab_engine::exec::{TickRecord, TraceWriter};
use amrlab_engine::experiment::bounds::MAX_RUNS;
use amrlab_engine::experiment::kinds::Kinds;
use amrlab_engine::experiment::runner::{self, Cancel, Job, Observer, RunOptions};
use amrlab_engine::experiment::store::commit::{check_writable_file, write_atomic};
use amrlab_engine::experiment::store::runlog::{Logged, Swept};
use amrlab_engine::experiment::sweep::{self, Shard, Sweep, parse_seeds, with_seed};
use amrlab_engine::experiment::{asrun, budget, grid, spec};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

/// Worker threads on the command line (more only cost stacks; results never depend on it).
pub const MAX_THREADS: usize = 256;

#[derive(clap::Args)]
pub struct RunArgs {
    /// The experiment definition (TOML).
    #[arg(value_name = "EXPERIMENT")]
    pub path: PathBuf,
    /// Runs per planner, 1..=100000 (overrides the file's `runs`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_RUNS as i64))]
    pub runs: Option<u32>,
    /// Experiment seed (overrides the file's `seed`).
    #[arg(long, conflicts_with = "seeds")]
    pub seed: Option<u64>,
    /// Run every seed of A..B (inclusive) or of a list A,B,C (at most 1000): tables per
    /// seed and pooled, files in DIR/seed-S/ and DIR/pooled/.
    #[arg(long, value_name = "SEEDS", value_parser = seed_list)]
    pub seeds: Option<SeedList>,
    /// Sweep a parameter: KEY=V1,V2,... with KEY a dotted key of the experiment file
    /// (planner.QL.alpha, execution.max_speed_mps); repeat for a grid. One folder per
    /// variant (DIR/variant-K/) and DIR/sweep.csv with a column per key. Joins the file's
    /// [sweep] table (a key in both takes these values).
    #[arg(long = "set", value_name = "KEY=V1,V2", value_parser = set_value)]
    pub set: Vec<Swept>,
    /// Run only part I of N of the (variant, seed, run) units (1 <= I <= N), into --out
    /// DIR's run log; `amrlab merge` combines the parts.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// What to print on stdout (with --seeds: the pooled results' CSV or JSON).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Append every finished run to DIR/runs.jsonl as it finishes, then write
    /// results.csv, results.json, curves.csv, paths.csv and map.map into DIR (checked
    /// writable before the first run).
    #[arg(long, value_name = "DIR", conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// With --out: replace what DIR holds (an unfinished run, or the finished run of this
    /// or of another experiment); without it such a folder is refused, or reported
    /// already complete.
    #[arg(long, requires = "out")]
    pub force: bool,
    /// Continue the interrupted run whose out folder is DIR (give the options it was
    /// started with): its finished runs are kept, the others run.
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Also draw the figures (SVG, PNG and PDF, as `amrlab plot`) into this folder.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// The run whose paths `--plots` draws (from 1).
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub plot_run: u32,
    /// Worker threads, 1..=256 (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=MAX_THREADS as i64))]
    pub threads: Option<u16>,
    /// Write every execution tick (time, poses, motor commands, sensor errors, mode)
    /// of every run to this CSV file.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Execute on the micro:bit relay at this serial port (overrides `[robot]`); it must
    /// exist.
    #[arg(long)]
    pub port: Option<PathBuf>,
    /// Drive the micro:bit link in lockstep with `amrlab emulate --lockstep` (the world
    /// advances only when amrlab says, so runs are deterministic).
    #[arg(long)]
    pub lockstep: bool,
}

/// A `--port` that cannot be a serial port is bad input, found before any planning.
fn check_port(port: &Path) -> Result<(), Failure> {
    match std::fs::metadata(port) {
        Ok(m) if m.is_dir() => Err(bad_input(format!(
            "--port {}: is a folder, not a serial port; `amrlab ports` lists the serial ports",
            port.display()
        ))),
        Ok(_) => Ok(()),
        Err(e) => Err(bad_input(format!(
            "--port {}: {e}; `amrlab ports` lists the serial ports (or start `amrlab emulate EXP.toml --link {}`)",
            port.display(),
            port.display()
        ))),
    }
}

/// A camera's calibration is read before any planning: a missing or unreadable one is
/// bad input naming the key, not a failed run after the first plan.
fn check_calibration(path: &Path, exp: &spec::Experiment) -> Result<(), Failure> {
    if !exp.tracking.is_camera() || exp.execution.is_none() {
        return Ok(());
    }
    let Some(file) = exp.tracking.calibration_path() else {
        return Ok(());
    };
    let key = if exp.tracking.calibration.is_some() {
        "tracking.calibration"
    } else {
        "tracking.calibration (absent: camera.toml of tracking.frames' folder)"
    };
    let shown = amrlab::tui::catalog::clean_path(&file);
    amrlab_engine::vision::Calibration::load(&file)
        .map(|_| ())
        .map_err(|e| {
            let why = e.to_string().replace(&file.display().to_string(), "");
            bad_input(format!(
                "{}: {key}: {}{why}; write it with `amrlab calibrate`, or start `amrlab emulate {} --camera-dir {}` first (it writes camera.toml there)",
                path.display(),
                shown.display(),
                path.display(),
                shown.parent().map_or_else(|| ".".into(), |d| d.display().to_string())
            ))
        })
}

/// The seeds of `--seeds`.
#[derive(Debug, Clone)]
pub struct SeedList(pub Vec<u64>);

fn seed_list(s: &str) -> Result<SeedList, String> {
    parse_seeds(s).map(SeedList)
}

fn set_value(s: &str) -> Result<Swept, String> {
    grid::parse_set(s)
}

/// The `--trace` CSV, in (planner, run, tick) order.
fn trace_csv(exp: &spec::Experiment, ticks: &[(usize, u32, TickRecord)]) -> csv::Result<Vec<u8>> {
    let mut w = TraceWriter::new(Vec::new());
    for (p, r, t) in ticks {
        w.write(&exp.planners[*p].name, *r, t)?;
    }
    w.finish()
}

/// The checks of the options against each other and the experiment, before anything runs.
fn check_options(args: &RunArgs, exp: &spec::Experiment, sweep: &Sweep) -> Result<(), Failure> {
    let variants = u64::from(sweep.variants());
    if variants * sweep.seeds.len() as u64 * u64::from(exp.runs) > u64::from(MAX_RUNS) {
        return Err(bad_input(format!(
            "{variants} variant(s) x {} seeds x {} runs is more than {MAX_RUNS} runs per planner; use fewer values, seeds or --runs",
            sweep.seeds.len(),
            exp.runs
        )));
    }
    if sweep.shard.is_some() && args.out.is_none() && args.resume.is_none() {
        return Err(bad_input(
            "--shard writes its runs for `amrlab merge`: give it --out DIR",
        ));
    }
    if args.plots.is_some() && !(1..=exp.runs).contains(&args.plot_run) {
        return Err(bad_input(format!(
            "--plot-run {}: the experiment has runs 1..={}",
            args.plot_run, exp.runs
        )));
    }
    if args.plots.is_some() && sweep.shard.is_some() {
        return Err(bad_input(
            "--plots draws the results of the whole run: draw them after `amrlab merge` (`amrlab plot DIR`)",
        ));
    }
    if let Some(file) = &args.trace {
        if exp.execution.is_none() {
            return Err(bad_input(format!(
                "--trace records execution ticks, but {} has no [execution] table",
                args.path.display()
            )));
        }
        if sweep.per_seed || sweep.variants() > 1 || args.resume.is_some() {
            return Err(bad_input(
                "--trace records the ticks of one seed's runs in this process: use it without --seeds, --set of several values and --resume",
            ));
        }
        check_writable_file(file)
            .map_err(|e| bad_input(format!("cannot write the trace {}: {e}", file.display())))?;
    }
    Ok(())
}

/// The sweep the command line and the file's `[sweep]` table describe: the seeds of
/// `--seeds`, else `--seed`, else the table's, else the file's seed; the table's grid with
/// `--set`'s keys (a key in both takes `--set`'s values).
fn sweep_of(args: &RunArgs, exp: &spec::Experiment) -> Sweep {
    let (seeds, per_seed) = match (&args.seeds, args.seed, &exp.sweep.seeds) {
        (Some(s), _, _) => (s.0.clone(), true),
        (None, Some(s), _) => (vec![s], false),
        (None, None, Some(s)) => (s.clone(), true),
        (None, None, None) => (vec![exp.seed], false),
    };
    let mut grid = exp.sweep.grid.clone();
    for k in &args.set {
        match grid.iter_mut().find(|g| g.key == k.key) {
            Some(g) => g.values = k.values.clone(),
            None => grid.push(k.clone()),
        }
    }
    Sweep {
        seeds,
        per_seed,
        shard: args.shard,
        grid,
    }
}

pub fn cmd_run(args: &RunArgs) -> Result<(), Failure> {
    // Before anything else: a signal while the experiment loads (its A* optimum, the
    // budget, the out folder) cancels the run like one during it, instead of killing the
    // process without a word.
    let flag = Arc::new(AtomicBool::new(false));
    let stop =
        StopSignals::install(&flag).map_err(|e| failed(format!("cannot handle signals: {e}")))?;
    let mut exp = spec::load(&args.path).map_err(super::bad_input)?;
    if let Some(r) = args.runs {
        exp.runs = r;
    }
    if let Some(s) = args.seed {
        exp.seed = s;
    }
    if let Some(p) = &args.port {
        check_port(p)?;
        exp.robot = exp.robot.microbit_at(Some(p.clone()));
    }
    if args.lockstep {
        if exp.robot.is_sim() {
            return Err(bad_input(
                "--lockstep drives a micro:bit link; give --port PATH (or `[robot] backend = \"microbit\"`)",
            ));
        }
        exp.robot = exp.robot.with_lockstep(true);
    }
    check_calibration(&args.path, &exp)?;
    super::link::negotiate_lockstep(&mut exp);
    let sweep = sweep_of(args, &exp);
    exp.seed = sweep.seeds[0];
    let mut opts = RunOptions::default();
    if let Some(t) = args.threads {
        opts.threads = usize::from(t);
    }
    check_options(args, &exp, &sweep)?;
    let registry = Kinds::builtin();
    let variants: Vec<spec::Experiment> = if sweep.grid.is_empty() {
        vec![exp.clone()]
    } else {
        grid::variants(&sweep.grid)
            .iter()
            .map(|values| grid::variant(&registry, &exp, &sweep.grid, values))
            .collect::<Result<_, _>>()
            .map_err(bad_input)?
    };
    for v in &variants {
        budget::check(v, opts.threads)
            .map_err(|e| bad_input(format!("{}: {}", args.path.display(), e.message)))?;
    }

    let reread =
        |e: std::io::Error| bad_input(format!("cannot read {} again: {e}", args.path.display()));
    let header = sweep.header(&exp).map_err(reread)?;
    let copy = asrun::copy_files(&exp, &sweep).map_err(reread)?;
    let opened = match (&args.out, &args.resume) {
        (Some(d), _) => Some(outdir::fresh(d, &header, &copy, args.force)?),
        (None, Some(d)) => Some(outdir::resume(d, &header, &copy)?),
        (None, None) => None,
    };
    let out: Option<Out> = match opened {
        Some(Opened::Complete(records)) => {
            let mut outputs = sweep::outputs(&variants, &sweep, &records, true);
            let prov = outdir::provenance(&header);
            for (_, r) in &mut outputs {
                r.provenance = Some(prov.clone());
            }
            outdir::print(&sweep, &outputs, args.format, None);
            return Ok(());
        }
        Some(Opened::Ready(o)) => Some(o),
        None => None,
    };
    let replay = super::replay::recorder(out.as_ref(), &exp, &header, args.resume.is_some())?;
    let previous: &[Logged] = out.as_ref().map_or(&[], |o| &o.previous);
    let finished: HashSet<(u32, u64, usize, u32)> = previous.iter().map(Logged::key).collect();

    // One experiment per (variant, seed), in the units' order.
    let exps: Vec<spec::Experiment> = variants
        .iter()
        .flat_map(|v| sweep.seeds.iter().map(|&s| with_seed(v, s)))
        .collect();
    let of = |variant: u32, seed: u64| {
        let s = sweep.seeds.iter().position(|&x| x == seed).unwrap_or(0);
        &exps[(variant as usize - 1) * sweep.seeds.len() + s]
    };
    let variant_of = |e: &spec::Experiment| {
        exps.iter()
            .position(|x| std::ptr::eq(x, e))
            .map_or(1, |i| (i / sweep.seeds.len()) as u32 + 1)
    };
    let units = sweep.units(exp.runs);
    let jobs: Vec<Job> = units
        .iter()
        .flat_map(|&(v, s, run)| {
            let e = of(v, s);
            (0..exp.planners.len()).map(move |planner| Job {
                exp: e,
                planner,
                run,
            })
        })
        .filter(|j| !finished.contains(&(variant_of(j.exp), j.exp.seed, j.planner, j.run)))
        .collect();

    opts.cancel = Cancel::from(Arc::clone(&flag));
    let progress = HeadlessObserver::new(jobs.len() as u64, exp.name.clone(), args.trace.is_some());
    opts.episode_events = progress.wants_steps();
    opts.tick_events = progress.wants_steps() || args.trace.is_some() || replay.is_some();
    let append_error: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let log = out.as_ref().map(|o| &o.log);
    let recording = replay.as_ref().map(|r| r.observer(&progress));
    let observer: &dyn Observer = recording.as_ref().map_or(&progress, |r| r);
    let new = runner::run_jobs(&jobs, &opts, observer, &|job, record| {
        // The replay's line before the log's: a run without its log line runs again.
        let replayed = replay.as_ref().map(|r| r.append(job.exp.seed, record));
        if let Some(e) = replayed.and_then(Result::err) {
            append_error
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get_or_insert(e);
            opts.cancel.cancel();
            return;
        }
        if let Some(log) = log {
            let logged = Logged {
                variant: variant_of(job.exp),
                record: record.clone(),
            };
            if let Err(e) = log.append(&logged) {
                append_error
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .get_or_insert(e);
                opts.cancel.cancel();
            }
        }
    });
    drop(recording);
    progress.finish();

    let expected = units.len() * exp.planners.len();
    let mut records: Vec<Logged> = previous.to_vec();
    records.extend(new.into_iter().map(|(i, record)| Logged {
        variant: variant_of(jobs[i].exp),
        record,
    }));
    let done = records.len();
    let all_done = done == expected;
    let complete = all_done && sweep.shard.is_none();
    let mut outputs = sweep::outputs(&variants, &sweep, &records, complete);
    let prov = outdir::provenance(&header);
    for (_, r) in &mut outputs {
        r.provenance = Some(prov.clone());
    }

    // A file that cannot be written is reported after the tables are printed: what ran is
    // never lost from sight (and its records are in the run log).
    let mut write_failure = None;
    if let (Some(file), Some(ticks)) = (&args.trace, progress.ticks) {
        let mut ticks = ticks.into_inner().unwrap_or_else(|e| e.into_inner());
        // Runs finish in any order on many threads; the file is in (planner, run, tick) order.
        ticks.sort_by_key(|(p, r, t)| (*p, *r, t.tick));
        let written = trace_csv(&exp, &ticks)
            .map_err(|e| e.to_string())
            .and_then(|bytes| write_atomic(file, &bytes).map_err(|e| e.to_string()));
        match written {
            Ok(()) => eprintln!("wrote {} ({} ticks)", file.display(), ticks.len()),
            Err(e) => write_failure = Some(failed(format!("cannot write {}: {e}", file.display()))),
        }
    }
    if let (Some(o), None) = (&out, sweep.shard) {
        let replay_file = super::replay::canonical(replay.as_ref());
        if let Err(f) = replay_file.and_then(|f| outdir::write_results(&o.dir, &sweep, &outputs, f))
        {
            write_failure.get_or_insert(f);
        }
    }
    if let (Some(dir), Some((_, results))) = (&args.plots, outputs.last()) {
        let drawn = amrlab::plot::plot_results(
            results,
            dir,
            &amrlab::plot::PlotOptions {
                run: args.plot_run,
                // The trace, written above, gives the paths figure its patrols.
                ticks: args.trace.clone(),
                ..amrlab::plot::PlotOptions::default()
            },
        );
        match drawn {
            Ok(files) => super::plot::report_written(&files, dir),
            Err(e) => {
                write_failure.get_or_insert(super::plot::plot_failure(e));
            }
        }
    }
    let banner = if let Some(sh) = sweep.shard {
        Some(format!(
            "SHARD {sh}: {done} of the {expected} runs of this shard; the tables count these only (combine the shards with `amrlab merge`)"
        ))
    } else {
        (!complete).then(|| {
            format!("INCOMPLETE: {done} of {expected} runs finished; the tables count these only")
        })
    };
    outdir::print(&sweep, &outputs, args.format, banner.as_deref());
    // The run log's failure first: it stopped the run, and any later write failed of it.
    if let Some(e) = append_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(failed(format!(
            "cannot append to the run log, so the run was stopped: {e}; {done} of {expected} runs are kept"
        )));
    }
    if let Some(f) = write_failure {
        return Err(f);
    }
    if let Some(sig) = stop.received().filter(|_| !all_done) {
        let how = match (&args.out, &args.resume) {
            (Some(d), _) | (None, Some(d)) => format!(
                "; the finished runs are in {}, continue with the same command and --resume {}",
                d.join(amrlab_engine::experiment::store::runlog::RUN_LOG)
                    .display(),
                d.display()
            ),
            (None, None) => String::new(),
        };
        return Err(Failure {
            code: (128 + sig) as u8,
            message: format!(
                "interrupted by {}: {done} of {expected} runs finished{how}",
                signals::name(sig)
            ),
        });
    }
    warn_collisions(&exp, &outputs);
    link_failures(&outputs)
}

/// On robots (the micro:bit link, real or emulated), a collision is something that hit
/// something: said on stderr as well as in the tables, so it is never missed in a log.
fn warn_collisions(
    exp: &spec::Experiment,
    outputs: &[(PathBuf, amrlab_engine::experiment::results::Results)],
) {
    let Some((_, results)) = outputs.last() else {
        return;
    };
    if exp.robot.is_sim() {
        return;
    }
    let hits: Vec<String> = results
        .records()
        .filter_map(|r| {
            let e = r.execution.as_ref().filter(|e| !e.collisions.is_empty())?;
            let why = e.failure.as_ref().map(ToString::to_string)?;
            Some(format!(
                "{} run {}: {why}",
                results.planners[r.planner].name, r.run
            ))
        })
        .collect();
    if hits.is_empty() {
        return;
    }
    eprintln!(
        "warning: {} execution(s) on the robots ended in a collision (the robots were stopped):",
        hits.len()
    );
    for h in hits {
        eprintln!("  {h}");
    }
}

/// A robot link that failed is not a result but a run that could not be carried out.
fn link_failures(
    outputs: &[(PathBuf, amrlab_engine::experiment::results::Results)],
) -> Result<(), Failure> {
    let Some((_, results)) = outputs.last() else {
        return Ok(());
    };
    let link_failures: Vec<String> = results
        .records()
        .filter_map(|r| {
            let e = r.execution.as_ref().filter(|e| e.link_failed())?;
            let why = e
                .failure
                .as_ref()
                .map_or_else(|| "link failure".to_string(), ToString::to_string);
            Some(format!(
                "{} run {}: {why}",
                results.planners[r.planner].name, r.run
            ))
        })
        .collect();
    if let Some(first) = link_failures.first() {
        return Err(failed(format!(
            "{} execution(s) failed on the robot link (results above are kept); first: {first}",
            link_failures.len()
        )));
    }
    Ok(())
}

pub fn cmd_check(path: &Path) -> Result<(), Failure> {
    let exp = spec::load(path).map_err(bad_input)?;
    let names: Vec<&str> = exp.planners.iter().map(|p| p.name.as_str()).collect();
    println!(
        "{}: ok. {}x{} map {}, start {}, goal {}, A* optimum {:.4} cells; planners {} (reference {}); {} runs, seed {}",
        path.display(),
        exp.world.grid.width(),
        exp.world.grid.height(),
        exp.map_path.display(),
        exp.world.start,
        exp.world.goal,
        exp.optimal_length,
        names.join(", "),
        exp.planners[exp.reference].name,
        exp.runs,
        exp.seed
    );
    Ok(())
}
