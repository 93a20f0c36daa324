//! `amrlab rig latency` and `amrlab rig identify`: measure the camera's delay and each
//! car's drive train through the relay and the camera a run uses.

use super::{Failure, bad_input, failed};
use amrlab_engine::files::{Durability, replace_file};
use amrlab_engine::link::rig::identify::{CarFit, Drive, IdentifyOptions, identify};
use amrlab_engine::link::rig::latency::{LatencyOptions, measure};
use amrlab_engine::link::rig::{Rig, RigError};
use amrlab_engine::link::{MicrobitOptions, PortChoice};
use amrlab_engine::robot::Pose;
use amrlab_engine::robot::kinematics::DriveParams;
use amrlab_engine::vision::{Calibration, MarkerPair};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand)]
pub enum RigCommand {
    /// Flash a car's marker LEDs (front and rear swap colours, and back) and time when
    /// the camera sees each change; write the median as `latency_ms` into the
    /// calibration file, where runs read it. About a second per flash.
    Latency(LatencyArgs),
    /// Drive each car at a few motor levels and spin it at a few turn rates, measure its
    /// speed and turn rate from the camera, and fit the drive model (linear above a dead
    /// band): dead band, gain, top speed and wheel base, written as `[[robot.car_drive]]`
    /// tables. About 15 s per car.
    Identify(IdentifyArgs),
}

/// What both commands need: the relay, the camera, the cars' markers.
#[derive(clap::Args)]
pub struct RigArgs {
    /// Serial port of the relay; default: the micro:bit found by its USB id.
    #[arg(long)]
    pub port: Option<PathBuf>,
    /// The live camera: `http://HOST:PORT/PATH` (MJPEG, e.g. DroidCam), `pipe:COMMAND`
    /// (raw RGB24 frames of the calibration's size) or the `dir:` folder of `amrlab
    /// emulate --camera-dir`.
    #[arg(long, value_name = "SRC")]
    pub camera: String,
    /// The calibration file (`amrlab calibrate`); default: a `dir:` camera's camera.toml.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Each car's LED colours, front then rear, car 0 first: FRONT,REAR[;FRONT,REAR...].
    #[arg(long, default_value = "red,green")]
    pub markers: String,
    /// Drive `amrlab emulate --lockstep` (world time instead of the wall clock).
    #[arg(long)]
    pub lockstep: bool,
}

#[derive(clap::Args)]
pub struct LatencyArgs {
    #[command(flatten)]
    pub rig: RigArgs,
    /// The car whose LEDs flash.
    #[arg(long, default_value_t = 0)]
    pub car: usize,
    /// How many colour swaps to time (1..=100).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub flashes: u32,
    /// Measure and print only; leave the calibration file as it is.
    #[arg(long)]
    pub dry_run: bool,
}

#[derive(clap::Args)]
pub struct IdentifyArgs {
    #[command(flatten)]
    pub rig: RigArgs,
    /// The cars to identify, e.g. `0,2` (default: every car of --markers).
    #[arg(long, value_delimiter = ',')]
    pub cars: Vec<usize>,
    /// Motor levels of the straight drives, 1..=255.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "25,35,50,70,100,150,200,255"
    )]
    pub levels: Vec<i16>,
    /// Turn rates of the spins on the spot, rad/s.
    #[arg(long, value_delimiter = ',', default_value = "2,4")]
    pub turn_rates: Vec<f64>,
    /// Each straight drive aims at about this distance, m (the car needs twice that free
    /// ahead and behind).
    #[arg(long, default_value_t = 0.15)]
    pub travel_m: f64,
    /// The camera's delay, ms (default: the calibration's `latency_ms`, from `rig
    /// latency`).
    #[arg(long)]
    pub latency_ms: Option<f64>,
    /// Write the `[[robot.car_drive]]` tables here (to paste under the experiment's
    /// `[robot]`).
    #[arg(short, long, default_value = "car_drive.toml")]
    pub output: PathBuf,
}

pub fn cmd_rig(cmd: &RigCommand) -> Result<(), Failure> {
    match cmd {
        RigCommand::Latency(a) => cmd_latency(a),
        RigCommand::Identify(a) => cmd_identify(a),
    }
}

/// The calibration file a rig command reads.
fn calibration_path(a: &RigArgs) -> Result<PathBuf, Failure> {
    if let Some(p) = &a.calibration {
        return Ok(p.clone());
    }
    match a.camera.strip_prefix("dir:") {
        Some(d) => Ok(Path::new(d).join("camera.toml")),
        None => Err(bad_input(
            "--calibration is needed for a pipe: or http:// camera (write one with `amrlab \
             calibrate`)",
        )),
    }
}

fn open(a: &RigArgs) -> Result<(Rig, PathBuf), Failure> {
    let markers =
        MarkerPair::parse_list(&a.markers).map_err(|e| bad_input(format!("--markers: {e}")))?;
    amrlab_engine::vision::colour::check_distinct(&markers)
        .map_err(|e| bad_input(format!("--markers: {e}")))?;
    let path = calibration_path(a)?;
    let cal = Calibration::load(&path).map_err(bad_input)?;
    let mut link = MicrobitOptions::new(match &a.port {
        Some(p) => PortChoice::Path(p.clone()),
        None => PortChoice::Auto,
    });
    link.lockstep = a.lockstep;
    let camera = if a.camera.contains(':') {
        a.camera.clone()
    } else {
        format!("dir:{}", a.camera) // a bare folder, as `track` takes it
    };
    amrlab_engine::link::install_signal_stop();
    let rig = Rig::open(link, &camera, cal, markers).map_err(rig_failure)?;
    Ok((rig, path))
}

fn rig_failure(e: RigError) -> Failure {
    failed(e)
}

fn cmd_latency(a: &LatencyArgs) -> Result<(), Failure> {
    let (mut rig, path) = open(&a.rig)?;
    if a.car >= rig.cars() {
        return Err(bad_input(format!(
            "--car {}: --markers names cars 0..={}",
            a.car,
            rig.cars() - 1
        )));
    }
    let opts = LatencyOptions {
        car: a.car,
        flashes: a.flashes,
        ..LatencyOptions::default()
    };
    eprintln!(
        "flashing car {}'s LEDs {} times (the car stands still)...",
        a.car, a.flashes
    );
    let r = measure(&mut rig, &opts).map_err(rig_failure)?;
    drop(rig);
    for (i, f) in r.flashes.iter().enumerate() {
        println!(
            "flash {}: between {:.0} and {:.0} ms, estimate {:.0} ms",
            i + 1,
            1e3 * (f.last_old_s - f.changed_s),
            1e3 * (f.first_new_s - f.changed_s),
            1e3 * f.latency_s()
        );
    }
    println!(
        "latency_ms = {:.0} (median of {} flashes; frames every {:.0} ms)",
        r.latency_ms,
        r.flashes.len(),
        r.frame_interval_ms
    );
    if a.dry_run {
        return Ok(());
    }
    // Read again: the file may have changed while the flashes ran.
    let mut cal = Calibration::load(&path).map_err(bad_input)?;
    cal.latency_ms = Some(r.latency_ms.round());
    replace_file(&path, cal.to_toml().as_bytes(), Durability::Synced)
        .map_err(|e| failed(format!("{}: {e}", path.display())))?;
    println!(
        "wrote latency_ms = {:.0} into {} (an experiment's [tracking] latency_ms overrides it)",
        r.latency_ms.round(),
        path.display()
    );
    Ok(())
}

fn cmd_identify(a: &IdentifyArgs) -> Result<(), Failure> {
    if let Some(c) = a.levels.iter().find(|c| !(1..=255).contains(*c)) {
        return Err(bad_input(format!(
            "--levels: {c} is not a motor level in 1..=255"
        )));
    }
    if let Some(r) = a
        .turn_rates
        .iter()
        .find(|r| !(r.is_finite() && **r > 0.0 && **r <= 30.0))
    {
        return Err(bad_input(format!(
            "--turn-rates: {r} is not in (0, 30] rad/s"
        )));
    }
    if !(a.travel_m > 0.0 && a.travel_m <= 2.0) {
        return Err(bad_input(format!(
            "--travel-m must be in (0, 2], found {}",
            a.travel_m
        )));
    }
    if let Some(l) = a.latency_ms.filter(|l| !(0.0..=5000.0).contains(l)) {
        return Err(bad_input(format!(
            "--latency-ms must be in 0..=5000, found {l}"
        )));
    }
    let (mut rig, _) = open(&a.rig)?;
    let cars: Vec<usize> = if a.cars.is_empty() {
        (0..rig.cars()).collect()
    } else {
        a.cars.clone()
    };
    if let Some(k) = cars.iter().find(|k| **k >= rig.cars()) {
        return Err(bad_input(format!(
            "--cars {k}: --markers names cars 0..={}",
            rig.cars() - 1
        )));
    }
    let latency_ms = match a.latency_ms.or(rig.calibration().latency_ms) {
        Some(l) => l,
        None => {
            eprintln!(
                "note: the calibration has no latency_ms (run `amrlab rig latency` first); \
                 waiting 300 ms more after each stop instead"
            );
            300.0
        }
    };
    let opts = IdentifyOptions {
        levels: a.levels.clone(),
        turn_rates: a.turn_rates.clone(),
        travel_m: a.travel_m,
        latency_s: latency_ms * 1e-3,
        ..IdentifyOptions::default()
    };
    // The emulator puts the cars on a line across the map's middle, with room either way.
    let (w, h) = (rig.calibration().width_m, rig.calibration().height_m);
    let n = rig.cars();
    let line: Vec<Pose> = (0..n)
        .map(|k| Pose {
            x_m: w / 2.0,
            y_m: h * (k + 1) as f64 / (n + 1) as f64,
            heading_rad: 0.0,
        })
        .collect();
    if !rig.place(&line).map_err(rig_failure)? {
        eprintln!(
            "the relay cannot place cars: each car must stand with {:.2} m free ahead and \
             behind it",
            2.5 * a.travel_m
        );
    }
    let mut fits = Vec::new();
    for &k in &cars {
        eprintln!(
            "car {k}: {} drives and {} spins...",
            2 * a.levels.len(),
            2 * a.turn_rates.len()
        );
        let mut show = |d: &Drive| {
            eprintln!(
                "  ({:>4},{:>4}) for {:.2} s: {:+.3} m/s, {:+.2} rad/s",
                d.left, d.right, d.duration_s, d.speed_mps, d.turn_rad_s
            )
        };
        fits.push(identify(&mut rig, k, &opts, &mut show).map_err(rig_failure)?);
    }
    rig.stop();
    drop(rig);
    let base = DriveParams::default();
    let text = car_drive_toml(&fits, &base);
    for f in &fits {
        println!(
            "car {}: dead band {:.1}, gain {:.5} m/s per unit, top speed {:.3} m/s, wheel base \
             {}, rms {:.4} m/s over {} drives",
            f.car,
            f.fit.dead_band,
            f.fit.gain,
            f.fit.top_speed_mps,
            f.wheel_base_m
                .map_or("not measured".into(), |b| format!("{b:.4} m")),
            f.fit.rms_mps,
            f.straight.len()
        );
    }
    replace_file(&a.output, text.as_bytes(), Durability::Synced)
        .map_err(|e| failed(format!("{}: {e}", a.output.display())))?;
    println!(
        "wrote {} (paste its tables under the experiment's [robot])",
        a.output.display()
    );
    Ok(())
}

/// The fits as `[[robot.car_drive]]` tables.
fn car_drive_toml(fits: &[CarFit], base: &DriveParams) -> String {
    let mut s = String::from(
        "# `amrlab rig identify`: each car's drive train, fitted to the linear model with a\n\
         # dead band (v = gain x (|command| - dead_band), top speed at 255). Paste under the\n\
         # experiment's [robot].\n",
    );
    for f in fits {
        let d = f.drive(base);
        let _ = write!(
            s,
            "\n[[robot.car_drive]]\ncar = {}\ndead_band = {}        # fitted {:.2} motor units\n\
             max_speed_mps = {:.4}  # gain {:.6} m/s per motor unit\n",
            f.car, d.dead_band, f.fit.dead_band, d.max_speed_mps, f.fit.gain
        );
        if f.wheel_base_m.is_some() {
            let _ = writeln!(s, "wheel_base_m = {:.4}", d.wheel_base_m);
        }
    }
    s
}
