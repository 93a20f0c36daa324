//! A minimal world for the link tests: differential-drive point robots with no obstacles,
//! standing in for `SimBackend` (which lives on another branch). It logs every command it
//! receives with the wall-clock instant, so tests can see when robots stopped.

use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use amrlab_engine::link::{
    EmulatedCars, Emulator, EmulatorOptions, EmulatorReport, Faults, MicrobitOptions,
};
use amrlab_engine::robot::{Backend, BackendError, LinkStatus, MotorCommand, Observation, Pose};

/// Wheel speed at command 255 (m/s) and wheel track (m): Tiny:bit-like numbers.
pub const V_MAX: f64 = 0.5;
pub const TRACK_M: f64 = 0.1;

pub type CommandLog = Arc<Mutex<Vec<(Instant, Vec<MotorCommand>)>>>;

pub struct PointWorld {
    pub time_s: f64,
    pub poses: Vec<Pose>,
    pub wheels: Vec<(i16, i16)>,
    pub log: CommandLog,
}

impl PointWorld {
    pub fn new(n: usize) -> Self {
        PointWorld {
            time_s: 0.0,
            poses: (0..n)
                .map(|k| Pose {
                    x_m: 0.2,
                    y_m: 0.2 + 0.3 * k as f64,
                    heading_rad: 0.0,
                })
                .collect(),
            wheels: vec![(0, 0); n],
            log: Arc::default(),
        }
    }
}

impl Backend for PointWorld {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        Ok(Observation {
            time_s: self.time_s,
            poses: self.poses.clone(),
        })
    }

    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        for c in cmds {
            let w = self
                .wheels
                .get_mut(c.robot as usize)
                .ok_or_else(|| BackendError::Other(format!("no robot {}", c.robot)))?;
            *w = (c.left, c.right);
        }
        self.log
            .lock()
            .unwrap()
            .push((Instant::now(), cmds.to_vec()));
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        // Integrate in fixed 10 ms sub-steps so the result depends only on the total dt
        // sequence, as a simulator's would.
        let mut left = dt_s;
        while left > 1e-12 {
            let h = left.min(0.01);
            for (p, &(l, r)) in self.poses.iter_mut().zip(&self.wheels) {
                let vl = l as f64 / 255.0 * V_MAX;
                let vr = r as f64 / 255.0 * V_MAX;
                let v = (vl + vr) / 2.0;
                let w = (vr - vl) / TRACK_M;
                p.x_m += v * p.heading_rad.cos() * h;
                p.y_m += v * p.heading_rad.sin() * h;
                p.heading_rad += w * h;
            }
            self.time_s += h;
            left -= h;
        }
        Ok(())
    }

    fn stop_all(&mut self) {
        for w in &mut self.wheels {
            *w = (0, 0);
        }
    }

    fn status(&self) -> LinkStatus {
        LinkStatus {
            name: "point world".into(),
            connected: true,
            round_trip_ms: None,
            frames_dropped: 0,
            cars: Vec::new(),
        }
    }
}

/// A go-to-goal controller for robot 0 (proportional on heading, slowing near the goal).
pub fn go_to(pose: &Pose, goal: (f64, f64)) -> MotorCommand {
    let (dx, dy) = (goal.0 - pose.x_m, goal.1 - pose.y_m);
    let dist = dx.hypot(dy);
    let mut err = dy.atan2(dx) - pose.heading_rad;
    while err > std::f64::consts::PI {
        err -= std::f64::consts::TAU;
    }
    while err < -std::f64::consts::PI {
        err += std::f64::consts::TAU;
    }
    let v = (dist * 400.0).min(150.0) * err.cos().max(0.0);
    let w = 120.0 * err;
    let clamp = |x: f64| x.round().clamp(-255.0, 255.0) as i16;
    MotorCommand {
        robot: 0,
        left: clamp(v - w),
        right: clamp(v + w),
    }
}

/// Result of driving robot 0 to a goal through any backend.
#[derive(Debug, Clone, PartialEq)]
pub struct Drive {
    pub steps: usize,
    pub reached: bool,
    pub time_s: f64,
    pub distance_m: f64,
    pub last: Pose,
}

/// Drive robot 0 to `goal` in steps of `dt_s`, as the execution loop does: observe,
/// control, command, advance.
pub fn drive(
    b: &mut dyn Backend,
    goal: (f64, f64),
    dt_s: f64,
    max_steps: usize,
) -> Result<Drive, BackendError> {
    let mut obs = b.observe()?;
    let t0 = obs.time_s;
    let mut distance_m = 0.0;
    let mut steps = 0;
    let mut prev = obs.poses[0];
    while steps < max_steps {
        let p = obs.poses[0];
        if (goal.0 - p.x_m).hypot(goal.1 - p.y_m) < 0.02 {
            break;
        }
        b.command(&[go_to(&p, goal)])?;
        b.advance(dt_s)?;
        obs = b.observe()?;
        distance_m += (obs.poses[0].x_m - prev.x_m).hypot(obs.poses[0].y_m - prev.y_m);
        prev = obs.poses[0];
        steps += 1;
    }
    b.command(&[MotorCommand {
        robot: 0,
        left: 0,
        right: 0,
    }])?;
    let p = obs.poses[0];
    Ok(Drive {
        steps,
        reached: (goal.0 - p.x_m).hypot(goal.1 - p.y_m) < 0.02,
        time_s: obs.time_s - t0,
        distance_m,
        last: p,
    })
}

/// A fresh link path under the system temp dir.
pub fn link_path(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("amrlab-{tag}-{}", std::process::id()))
}

/// An emulator (in a thread) serving a [`PointWorld`] of `robots` on a fresh link.
pub struct Running {
    pub stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    pub thread: JoinHandle<EmulatorReport>,
    pub log: CommandLog,
    pub link: std::path::PathBuf,
}

impl Running {
    pub fn finish(self) -> EmulatorReport {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().expect("emulator thread")
    }
}

pub fn emulate(tag: &str, robots: usize, lockstep: bool, faults: Faults) -> Running {
    let world = PointWorld::new(robots);
    let log = world.log.clone();
    emulate_world(tag, Box::new(world), log, lockstep, faults)
}

/// Like [`emulate`], serving any world (`log` is what the caller keeps of it).
pub fn emulate_world(
    tag: &str,
    world: Box<dyn Backend>,
    log: CommandLog,
    lockstep: bool,
    faults: Faults,
) -> Running {
    emulate_cars(tag, world, log, lockstep, faults, EmulatedCars::default())
}

/// Like [`emulate_world`], with the cars' identities and faults.
pub fn emulate_cars(
    tag: &str,
    world: Box<dyn Backend>,
    log: CommandLog,
    lockstep: bool,
    faults: Faults,
    cars: EmulatedCars,
) -> Running {
    let link = link_path(tag);
    let mut opts = EmulatorOptions::new(&link);
    opts.lockstep = lockstep;
    opts.faults = faults;
    opts.cars = cars;
    let emu = Emulator::start(opts, world).expect("start emulator");
    let stop = emu.stop_handle();
    let thread = std::thread::spawn(move || emu.run().expect("emulator run"));
    Running {
        stop,
        thread,
        log,
        link,
    }
}

pub fn host(link: &std::path::Path, lockstep: bool) -> MicrobitOptions {
    let mut o = MicrobitOptions::path(link);
    o.lockstep = lockstep;
    // Generous for a loaded 2-core machine running debug builds; a pty answers in < 1 ms.
    o.reply_timeout = Duration::from_millis(60);
    o.reply_budget = Duration::from_millis(600);
    o.reconnect_attempts = 1;
    o.reconnect_wait = Duration::from_millis(50);
    o
}
