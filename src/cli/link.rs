//! `amrlab ports` and `amrlab emulate`.

use super::{Failure, bad_input, failed};
use amrlab_engine::experiment::spec;
use std::path::PathBuf;
use std::time::Duration;

/// The options of `amrlab emulate`.
#[derive(clap::Args)]
pub struct EmulateArgs {
    /// The experiment whose map and robots to simulate.
    pub experiment: PathBuf,
    /// Path of the symlink to create to the pseudo-terminal (give it as the port).
    #[arg(long)]
    pub link: PathBuf,
    /// Advance the world only when the host says (`[robot] lockstep = true`).
    #[arg(long)]
    pub lockstep: bool,
    /// Probability that a frame is lost, each direction.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub drop: f64,
    /// Probability that a byte of a frame is changed, each direction.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub corrupt: f64,
    /// Delay every reply by this many milliseconds (0..=10000).
    #[arg(long, default_value = "0", value_parser = parse_delay_ms, allow_negative_numbers = true)]
    pub delay_ms: Duration,
    /// Go silent after this many frames from the host.
    #[arg(long)]
    pub disconnect_after_frames: Option<u64>,
    /// Go silent this many seconds after the start (0..=86400).
    #[arg(long, value_parser = parse_seconds, allow_negative_numbers = true)]
    pub disconnect_after_s: Option<Duration>,
    /// On disconnect also close the pseudo-terminal (a USB unplug).
    #[arg(long)]
    pub hang_up: bool,
    /// Seed of the fault generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Radio group the emulated relay reports.
    #[arg(long, default_value_t = amrlab_engine::link::DEFAULT_RADIO_GROUP)]
    pub radio_group: u8,
    /// Telemetry frames per second per robot (real-time mode).
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub telemetry_hz: f64,
    /// Film the arena with a ceiling camera instead of sending pose telemetry: one PNG a
    /// `T` frame (lockstep; 30 a second in real time) in DIR, with DIR/camera.toml (its
    /// calibration), DIR/frames.csv and DIR/truth.csv. The host must track
    /// (`[tracking] source = "camera"`, `frames = "dir:DIR"`).
    #[arg(long, value_name = "DIR")]
    pub camera_dir: Option<PathBuf>,
    /// The camera without a lab's troubles: straight down, no lens distortion, LEDs on
    /// the floor, no look-alikes, no delay, and its exact calibration written. By default
    /// it films as a phone on a ceiling mount does (tilt, barrel distortion, LEDs 4 cm
    /// up, stickers of the markers' colours, 150 ms delay) and writes the calibration
    /// fitted to the map's 3x3 lattice.
    #[arg(long, requires = "camera_dir")]
    pub camera_exact: bool,
    /// The camera's delay, ms (what a frame shows is this much older than when it is
    /// written; default 150).
    #[arg(long, requires = "camera_dir", value_parser = parse_delay_ms)]
    pub camera_delay_ms: Option<Duration>,
    /// Give car K a drive train of its own, for `amrlab rig identify` to find: its dead
    /// band (motor units), its speed at full command (m/s) and optionally its wheel base
    /// (m); repeat for more cars. Default: every car as the experiment's `[robot]` says.
    #[arg(long, value_name = "K:DEADBAND,TOP_M_S[,BASE_M]", value_parser = parse_car_drive)]
    pub car_drive: Vec<amrlab_engine::robot::kinematics::CarDrive>,
    /// The camera's image size, WIDTHxHEIGHT pixels (default 640x480).
    #[arg(long, requires = "camera_dir", value_parser = parse_camera_size)]
    pub camera_size: Option<(u32, u32)>,
    /// Lying telemetry: from this world time on, robot 0's reported pose stays put.
    #[arg(long, value_parser = parse_seconds)]
    pub freeze_pose_after_s: Option<Duration>,
    /// Lying telemetry: robot 0's reported pose drifts along +x at this speed, m/s ...
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = parse_drift)]
    pub drift_m_s: f64,
    /// ... from this world time on.
    #[arg(long, default_value = "0", value_parser = parse_seconds)]
    pub drift_after_s: Duration,
}

fn parse_car_drive(s: &str) -> Result<amrlab_engine::robot::kinematics::CarDrive, String> {
    use amrlab_engine::robot::kinematics::CarDrive;
    let form = "expected K:DEADBAND,TOP_M_S[,BASE_M], like 1:30,1.1";
    let (k, rest) = s
        .split_once(':')
        .ok_or_else(|| format!("{form}, found `{s}`"))?;
    let car: u8 = k
        .trim()
        .parse()
        .ok()
        .filter(|k| *k < 255)
        .ok_or_else(|| format!("the car K must be 0..=254, found `{k}`"))?;
    let v: Vec<&str> = rest.split(',').map(str::trim).collect();
    if !(2..=3).contains(&v.len()) {
        return Err(format!("{form}, found `{s}`"));
    }
    let dead_band: i16 = v[0]
        .parse()
        .ok()
        .filter(|d| (0..=254).contains(d))
        .ok_or_else(|| {
            format!(
                "the dead band must be 0..=254 motor units, found `{}`",
                v[0]
            )
        })?;
    let positive = |x: &str, what: &str, max: f64| {
        x.parse::<f64>()
            .ok()
            .filter(|x| *x > 0.0 && *x <= max)
            .ok_or_else(|| format!("{what} must be in (0, {max}], found `{x}`"))
    };
    let top = positive(v[1], "the top speed (m/s)", 100.0)?;
    let base = v
        .get(2)
        .map(|b| positive(b, "the wheel base (m)", 10.0))
        .transpose()?;
    Ok(CarDrive {
        car,
        max_speed_mps: Some(top),
        wheel_base_m: base,
        dead_band: Some(dead_band),
    })
}

fn parse_camera_size(s: &str) -> Result<(u32, u32), String> {
    amrlab_engine::vision::mapimg::parse_size(s, 8192, "--camera-size (pixels)")
        .map(|(w, h)| (w as u32, h as u32))
        .map_err(|e| e.to_string())
}

fn parse_drift(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= 10.0 => Ok(v),
        _ => Err(format!("expected a speed in -10..=10 m/s, found `{s}`")),
    }
}

/// The options of `amrlab cars`.
#[derive(clap::Args)]
pub struct CarsArgs {
    /// Serial port of the relay; default: the micro:bit found by its USB id.
    #[arg(long)]
    pub port: Option<PathBuf>,
    /// Listen this long, seconds.
    #[arg(long, default_value = "1.5", value_parser = parse_seconds)]
    pub listen_s: Duration,
}

/// Longest `--disconnect-after-s`: a day (any longer and the fault never comes).
const MAX_DISCONNECT_S: f64 = 86_400.0;
/// Longest `--delay-ms`: far beyond any reply budget.
const MAX_DELAY_MS: u64 = 10_000;

fn parse_seconds(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number of seconds, found `{s}`"))?;
    if !(0.0..=MAX_DISCONNECT_S).contains(&v) {
        return Err(format!(
            "must be a finite number of seconds in 0..={MAX_DISCONNECT_S}, found `{s}`"
        ));
    }
    Ok(Duration::from_secs_f64(v))
}

fn parse_delay_ms(s: &str) -> Result<Duration, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected whole milliseconds, found `{s}`"))?;
    if v > MAX_DELAY_MS {
        return Err(format!("must be at most {MAX_DELAY_MS} ms, found `{s}`"));
    }
    Ok(Duration::from_millis(v))
}

impl EmulateArgs {
    fn options(&self) -> amrlab_engine::link::EmulatorOptions {
        let mut opts = amrlab_engine::link::EmulatorOptions::new(&self.link);
        opts.lockstep = self.lockstep;
        opts.telemetry_hz = self.telemetry_hz;
        opts.radio_group = self.radio_group;
        opts.faults = amrlab_engine::link::Faults {
            drop_prob: self.drop,
            corrupt_prob: self.corrupt,
            delay: self.delay_ms,
            disconnect_after_frames: self.disconnect_after_frames,
            disconnect_after: self.disconnect_after_s,
            hang_up: self.hang_up,
            seed: self.seed,
            freeze_pose_after_s: self.freeze_pose_after_s.map(|d| d.as_secs_f64()),
            drift_m_s: self.drift_m_s,
            drift_after_s: self.drift_after_s.as_secs_f64(),
        };
        opts
    }
}

pub fn cmd_ports() -> Result<(), Failure> {
    let ports = amrlab_engine::link::list_ports();
    if ports.is_empty() {
        println!(
            "no serial ports found (a micro:bit shows as USB 0D28:0204; try `amrlab emulate` without one)"
        );
    }
    for p in ports {
        println!("{p}");
    }
    Ok(())
}

/// `amrlab cars`: the cars the relay hears, with their serial numbers and firmware.
pub fn cmd_cars(args: &CarsArgs) -> Result<(), Failure> {
    use amrlab_engine::link::{MicrobitBackend, MicrobitOptions, PortChoice};
    use amrlab_engine::robot::Backend;
    let port = match &args.port {
        Some(p) => PortChoice::Path(p.clone()),
        None => PortChoice::Auto,
    };
    let mut b = MicrobitBackend::open(MicrobitOptions::new(port)).map_err(failed)?;
    b.advance(args.listen_s.as_secs_f64()).map_err(failed)?;
    let cars = b.cars();
    let heard: Vec<_> = cars.iter().filter(|c| c.age.is_some()).collect();
    println!(
        "relay on {}: {} car(s) heard in {:.1} s",
        b.port_path().display(),
        heard.len(),
        args.listen_s.as_secs_f64()
    );
    if heard.is_empty() {
        println!(
            "(none: are the cars on, each with its id chosen with its buttons, on the relay's \
             radio group and band?)"
        );
        return Ok(());
    }
    println!("id  serial    firmware  heartbeats  last heard  note");
    for c in heard {
        let (serial, version) = match c.identity {
            Some(i) => (format!("{:08X}", i.serial), i.version.to_string()),
            None => ("-".into(), "1 (old)".into()),
        };
        let note = match c.also_claimed_by.as_slice() {
            [] => String::new(),
            others => format!(
                "id also claimed by {}: give each car its own id",
                others
                    .iter()
                    .map(|s| format!("{s:08X}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        println!(
            "{:<3} {serial:<9} {version:<9} {:<11} {:<11} {note}",
            c.robot,
            c.heartbeats,
            format!("{:.2} s ago", c.age.unwrap_or_default().as_secs_f64())
        );
    }
    Ok(())
}

pub fn cmd_emulate(args: &EmulateArgs) -> Result<(), Failure> {
    let opts = args.options();
    opts.validate().map_err(bad_input)?;
    let mut exp = spec::load(&args.experiment).map_err(bad_input)?;
    let robots = 1 + exp.obstacles.len();
    if let Some(c) = args.car_drive.iter().find(|c| usize::from(c.car) >= robots) {
        return Err(bad_input(format!(
            "--car-drive {}: {} has only robots 0..={}",
            c.car,
            args.experiment.display(),
            robots - 1
        )));
    }
    exp.robot
        .car_drive_mut()
        .extend(args.car_drive.iter().cloned());
    let world = amrlab_engine::experiment::emulated_world(&exp);
    let mut opts = opts;
    if let Some(dir) = &args.camera_dir {
        let robots = 1 + exp.obstacles.len();
        let markers = if exp.tracking.is_camera() {
            exp.tracking.markers.clone()
        } else if robots <= amrlab_engine::link::camera::DEFAULT_MARKERS.len() {
            amrlab_engine::link::camera::default_markers(robots)
        } else {
            return Err(bad_input(format!(
                "--camera-dir: {} has {robots} robots; give each a marker pair in \
                 [tracking] markers",
                args.experiment.display()
            )));
        };
        let mut camera = amrlab_engine::link::CameraOptions::new(
            dir.clone(),
            exp.world.grid.clone(),
            exp.cell_size_m,
            markers.iter().map(|m| [m.front.rgb, m.rear.rgb]).collect(),
        );
        if let Some(size) = args.camera_size {
            camera.size = size;
        }
        if args.camera_exact {
            camera.realism = amrlab_engine::link::CameraRealism::exact();
        }
        if let Some(d) = args.camera_delay_ms {
            camera.realism.delay_s = d.as_secs_f64();
        }
        opts.camera = Some(camera);
    }
    let stop = opts.stop.clone();
    install_stop_flag(stop);
    eprintln!(
        "emulating {} robot(s) of {} at {} ({}); Ctrl-C stops",
        1 + exp.obstacles.len(),
        exp.name,
        opts.link.display(),
        if opts.lockstep {
            "lockstep"
        } else {
            "real time"
        }
    );
    if let Some(dir) = &args.camera_dir {
        eprintln!(
            "camera frames (no pose telemetry) in {}: [tracking] source = \"camera\", frames = \"dir:{}\"",
            dir.display(),
            dir.display()
        );
    }
    let report = amrlab_engine::link::run_emulator(opts, Box::new(world)).map_err(failed)?;
    eprintln!("{}", summary(&report));
    Ok(())
}

/// What the emulator did, in a few lines (after Ctrl-C, or when the host hung up).
fn summary(r: &amrlab_engine::link::EmulatorReport) -> String {
    let mut s = format!(
        "emulator stopped: {} lines from the host ({} valid frames, {} refused), {} frames sent",
        r.lines_in, r.frames_valid, r.frames_bad, r.frames_out
    );
    s.push_str(&format!(
        "\n  {} motor frames, {} world ticks, {} placements, {} heartbeats",
        r.motor_frames, r.ticks, r.placements, r.heartbeats
    ));
    let injected = r.dropped_in + r.dropped_out + r.corrupted_in + r.corrupted_out;
    if injected > 0 || r.overflow_bytes > 0 {
        s.push_str(&format!(
            "\n  faults injected: dropped {} in / {} out, corrupted {} in / {} out; {} bytes the host did not read",
            r.dropped_in, r.dropped_out, r.corrupted_in, r.corrupted_out, r.overflow_bytes
        ));
    }
    if !r.watchdog_stops.is_empty() {
        s.push_str(&format!(
            "\n  watchdog stopped a robot {} time(s)",
            r.watchdog_stops.len()
        ));
    }
    if r.disconnected_at.is_some() {
        s.push_str("\n  the link was cut (fault injection)");
    }
    if r.camera_frames > 0 {
        s.push_str(&format!("\n  {} camera frames filmed", r.camera_frames));
    }
    s
}

/// Ctrl-C (SIGINT) and SIGTERM set `stop`, so the emulator closes its pseudo-terminal and
/// removes its link before it exits.
fn install_stop_flag(stop: std::sync::Arc<std::sync::atomic::AtomicBool>) {
    static FLAG: std::sync::OnceLock<std::sync::Arc<std::sync::atomic::AtomicBool>> =
        std::sync::OnceLock::new();
    if FLAG.set(stop).is_err() {
        return;
    }
    extern "C" fn on_signal(_: libc::c_int) {
        if let Some(f) = FLAG.get() {
            f.store(true, std::sync::atomic::Ordering::SeqCst);
        }
    }
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

/// The emulator's lockstep made visible to the host: before any planning, a run that
/// would drive a micro:bit link in real time asks the link whether it is an emulator in
/// lockstep, and if so drives it in lockstep (as `--lockstep`), which is what such an
/// emulator needs: it sends poses only when asked. A link that cannot be opened now is
/// left to the run, which reports it as it would have.
pub fn negotiate_lockstep(exp: &mut spec::Experiment) {
    use amrlab_engine::exec::RobotSpec;
    let RobotSpec::Microbit(m) = &exp.robot else {
        return;
    };
    if m.lockstep || exp.execution.is_none() {
        return;
    }
    let Ok(mut link) = amrlab_engine::link::MicrobitBackend::open(m.options()) else {
        return;
    };
    if link.is_lockstep_emulator().unwrap_or(false) {
        let at = m
            .port
            .as_ref()
            .map_or_else(|| "the link".to_string(), |p| p.display().to_string());
        eprintln!(
            "note: {at} is an emulator in lockstep (`amrlab emulate --lockstep`): driving it in lockstep, as --lockstep does"
        );
        exp.robot = exp.robot.clone().with_lockstep(true);
    }
}
