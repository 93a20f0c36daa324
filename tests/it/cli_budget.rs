//! Work that is unbounded or absurd is refused before it starts, and what is allowed stops
//! at once when asked: an unbounded DOQL that once ran past 10 minutes (a 10,000 x 100,000 swarm at every
//! decision), heavy controllers, a prediction sampled every millisecond over a minute, wide
//! route lines, each refused by `check` with exit 2 within a second, naming the key and the
//! estimated cost; and a long learning run ends within a second of SIGINT or SIGTERM with
//! the interrupted exit code.

use std::io::Read;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_amrlab");

/// `tail` after the header of an experiment on the 37x29 map of the paper's dynamic runs,
/// cells of `cell_size_m` (with its two patrols when `patrols`), written into `dir`.
fn experiment(dir: &Path, name: &str, cell_size_m: f64, patrols: bool, tail: &str) -> PathBuf {
    let map = std::fs::canonicalize("maps/dynamic-37x29.map").unwrap();
    let patrols = if patrols {
        "[[dynamic_obstacle]]\npath = [[14, 4], [14, 24]]\nspeed = 0.625\n\
         [[dynamic_obstacle]]\npath = [[24, 4], [24, 24]]\nspeed = 0.625\n"
    } else {
        ""
    };
    let f = dir.join(format!("{name}.toml"));
    std::fs::write(
        &f,
        format!(
            "name = \"{name}\"\nmap = \"{}\"\nstart = [2, 14]\ngoal = [34, 14]\ncell_size_m = {cell_size_m}\n{patrols}{tail}",
            map.display()
        ),
    )
    .unwrap();
    f
}

/// `amrlab check FILE`: its exit code and stderr, and how long it took.
fn check(file: &Path) -> (i32, String, Duration) {
    let t0 = Instant::now();
    let out = Command::new(BIN).arg("check").arg(file).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t0.elapsed(),
    )
}

#[test]
fn unbounded_work_is_refused_by_check_within_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let doql = "[[planner]]\nkind = \"doql\"\n";
    let heavy_dwa = "[[planner]]\nkind = \"ql\"\n[execution]\ntime_limit_s = 600\n\
                     [execution.prediction]\nstep_s = 0.001\nhorizon_s = 10\n\
                     [execution.controller]\nkind = \"dwa\"\nspeed_samples = 100\n\
                     turn_samples = 201\nrollout_s = 10\n";
    // A static map of 5 mm cells: the cone's three safety checks a tick, 8,000 samples each.
    let heavy_cone = "[[planner]]\nkind = \"ql\"\n[execution]\n\
                      time_limit_s = 3600\ncontrol_rate_hz = 200\n\
                      [execution.controller]\nkind = \"cone\"\nturn_check_m = 10\n";
    let cases: Vec<(&str, f64, bool, String, &[&str])> = vec![
        (
            // The reproducer of that DOQL, in today's keys.
            "doql-unbounded",
            0.05,
            true,
            format!(
                "{doql}distort_radius = 1000\nkappa = 1e6\n\
                 [planner.pso]\nparticles = 10000\niterations = 100000\n"
            ),
            &[
                ":12:1: field `planner.pso`",
                "planner `DOQL` may cost",
                "PSO 10000 particles x 100001 evaluations",
                "the limit is 1e10 steps",
                "lower pso.particles or pso.iterations",
            ],
        ),
        (
            "doql-predict",
            0.05,
            true,
            format!("{doql}predict_steps = 1000\n"),
            &[
                "field `planner.predict_steps`",
                "hot cells",
                "lower predict_steps",
            ],
        ),
        (
            "dwa-heavy",
            0.05,
            true,
            heavy_dwa.into(),
            &[
                "field `execution.controller`",
                "dwa: 20102 samples",
                "the limit is 1e10 steps",
                "lower speed_samples, turn_samples or rollout_s",
            ],
        ),
        (
            "cone-heavy",
            0.005,
            false,
            heavy_cone.into(),
            &[
                "field `execution.controller`",
                "turn_check_m samples",
                "the limit is 1e10 steps",
                "lower turn_check_m",
            ],
        ),
        (
            "prediction-fine",
            0.05,
            true,
            "[[planner]]\nkind = \"ql\"\n[execution]\ntime_limit_s = 3600\n\
             control_rate_hz = 100\n[execution.prediction]\nhorizon_s = 60\nstep_s = 0.001\n"
                .into(),
            &["field `execution.prediction`", "horizon_s / step_s"],
        ),
        (
            "lines-wide",
            0.05,
            true,
            "[[planner]]\nkind = \"ql\"\n[execution.follow]\npx_per_cell = 100\n\
             line_width_px = 100\n"
                .into(),
            &[
                "field `execution.follow`",
                "route lines",
                "lower px_per_cell or line_width_px",
            ],
        ),
        (
            // Out of its range before any budget: a 1000 px line (it made a 0.2 s run take 10 s).
            "lines-1000",
            0.05,
            false,
            "[[planner]]\nkind = \"ql\"\n[execution.follow]\nline_width_px = 1000\n".into(),
            &["`execution.follow.line_width_px`", "0 < value <= 100"],
        ),
    ];
    for (name, cell_size_m, patrols, tail, wants) in &cases {
        let f = experiment(d, name, *cell_size_m, *patrols, tail);
        let (code, stderr, took) = check(&f);
        eprintln!("{name}: exit {code} in {took:?}: {stderr}");
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(took < Duration::from_secs(1), "{name} took {took:?}");
        for w in *wants {
            assert!(stderr.contains(w), "{name}: no `{w}` in {stderr}");
        }
    }
    // The defaults of the same experiments pass: the limit is not in the way of real work.
    for (name, patrols, tail) in [
        ("doql-default", true, doql.to_string()),
        (
            "dwa-default",
            true,
            "[[planner]]\nkind = \"ql\"\n[execution]\n[execution.controller]\nkind = \"dwa\"\n"
                .into(),
        ),
    ] {
        let f = experiment(d, name, 0.05, patrols, &tail);
        let (code, stderr, _) = check(&f);
        assert_eq!(code, 0, "{name}: {stderr}");
    }
}

/// A pseudo-terminal (master, slave), for a child whose progress bar needs a terminal.
fn pty() -> (OwnedFd, OwnedFd) {
    let (mut m, mut s) = (-1, -1);
    // SAFETY: openpty writes two fds; the name, termios and size may be null.
    let rc = unsafe {
        libc::openpty(
            &mut m,
            &mut s,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty");
    for fd in [m, s] {
        // SAFETY: sets a flag on our own open fd.
        unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    // SAFETY: both fds are open and ours.
    unsafe { (OwnedFd::from_raw_fd(m), OwnedFd::from_raw_fd(s)) }
}

/// What the terminal `master` has within `timeout_ms`, appended to `seen`; false when
/// nothing came.
fn drain(master: &OwnedFd, seen: &mut String, timeout_ms: i32) -> bool {
    let mut buf = [0u8; 4096];
    let mut p = libc::pollfd {
        fd: master.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one live pollfd; then a read into a live buffer from our own fd.
    let n = unsafe {
        if libc::poll(&mut p, 1, timeout_ms) <= 0 {
            return false;
        }
        libc::read(master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len())
    };
    if n <= 0 {
        return false;
    }
    seen.push_str(&String::from_utf8_lossy(&buf[..n as usize]));
    true
}

/// A long learning run (QL random-walking a free 1024 x 1024 map for 2,000 episodes, 8.4e9
/// steps at most: under the limit), signalled with `sig` once its progress shows on
/// stderr and it is still learning 0.3 s later; the time from the signal to its exit.
fn interrupted_learning(sig: i32) -> (Option<i32>, String, Duration) {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("free1024.map");
    let rows = format!("{}\n", ".".repeat(1024)).repeat(1024);
    std::fs::write(
        &map,
        format!("type octile\nheight 1024\nwidth 1024\nmap\n{rows}"),
    )
    .unwrap();
    let exp = dir.path().join("long.toml");
    std::fs::write(
        &exp,
        format!(
            "name = \"long\"\nmap = \"{}\"\nstart = [512, 512]\ngoal = [1023, 1023]\n\
             [[planner]]\nkind = \"ql\"\nmax_episodes = 2000\n",
            map.display()
        ),
    )
    .unwrap();
    let (master, slave) = pty();
    let mut child = Command::new(BIN)
        .arg("run")
        .arg(&exp)
        .args(["--threads", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::from(slave.try_clone().unwrap()))
        .spawn()
        .unwrap();
    drop(slave);
    // The bar ("0/1 runs, N episodes") is drawn once the jobs run: learning has begun.
    let mut seen = String::new();
    let t0 = Instant::now();
    while !seen.contains("episodes") {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no progress: {seen}"
        );
        drain(&master, &mut seen, 50);
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(child.try_wait().unwrap().is_none(), "finished too soon");
    let signalled = Instant::now();
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as i32, sig) };
    // Drain the terminal while waiting, so the child never blocks writing to it.
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            signalled.elapsed() < Duration::from_secs(30),
            "still running 30 s after the signal"
        );
        drain(&master, &mut seen, 5);
    };
    let took = signalled.elapsed();
    // The last words may still be in the terminal.
    while drain(&master, &mut seen, 50) {}
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    (status.code(), seen + &stdout, took)
}

#[test]
fn sigint_and_sigterm_end_a_long_learning_run_within_a_second() {
    for (sig, name, code) in [
        (libc::SIGINT, "SIGINT", 130),
        (libc::SIGTERM, "SIGTERM", 143),
    ] {
        let (status, out, took) = interrupted_learning(sig);
        eprintln!("{name}: exit {status:?} {took:?} after the signal");
        assert_eq!(status, Some(code), "{name}: {out}");
        assert!(out.contains(&format!("interrupted by {name}")), "{out}");
        assert!(took < Duration::from_secs(1), "{name}: {took:?}");
    }
}
