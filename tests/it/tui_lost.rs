//! The console dies with its terminal, after stopping its experiment and the robots: a
//! tmux server killed under it (the pty closed, SIGHUP sent), and a pseudo-terminal closed
//! with no SIGHUP (the console's stdin at its end, reads failing). The robots are the
//! emulator's, over a real pseudo-terminal, driving when the terminal goes; each case
//! ends within 1 s with the cars stopped by a stop frame, not by the cars' own watchdog.
//! And control characters of an experiment's name reach no screen and no terminal.

use super::link_support::{CommandLog, Running, emulate_world};
use super::tui_signals::{Tmux, wait_for};
use amrlab::tui::app::App;
use amrlab::tui::catalog::Catalog;
use amrlab::tui::{play_buffer, script, scripted_options};
use amrlab_engine::experiment::{emulated_world, spec};
use amrlab_engine::link::Faults;
use amrlab_engine::robot::{
    Backend, BackendError, Collision, LinkStatus, MotorCommand, Observation, Pose,
};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_amrlab");

/// The experiment's simulated world, every command it receives logged with its instant.
struct Logged {
    inner: Box<dyn Backend>,
    log: CommandLog,
}

impl Backend for Logged {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        self.inner.observe()
    }
    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        self.log
            .lock()
            .unwrap()
            .push((Instant::now(), cmds.to_vec()));
        self.inner.command(cmds)
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        self.inner.advance(dt_s)
    }
    fn stop_all(&mut self) {
        self.inner.stop_all()
    }
    fn status(&self) -> LinkStatus {
        self.inner.status()
    }
    fn place(&mut self, poses: &[Pose]) -> Result<(), BackendError> {
        self.inner.place(poses)
    }
    fn collisions(&self) -> Option<&[Collision]> {
        self.inner.collisions()
    }
}

const EXPERIMENT: &str = "experiments/paper-static.toml";

fn emulator(tag: &str) -> Running {
    let exp = spec::load(Path::new(EXPERIMENT)).expect("experiment");
    let log = CommandLog::default();
    let world = Logged {
        inner: Box::new(emulated_world(&exp)),
        log: log.clone(),
    };
    emulate_world(tag, Box::new(world), log, true, Faults::default())
}

fn moving(log: &CommandLog) -> bool {
    log.lock()
        .unwrap()
        .iter()
        .any(|(_, c)| c.first().is_some_and(|m| m.left != 0 || m.right != 0))
}

/// The first command after `since` that leaves robot 0 standing.
fn stopped_since(log: &CommandLog, since: Instant) -> Option<Duration> {
    log.lock()
        .unwrap()
        .iter()
        .find(|(t, c)| *t >= since && c.first().is_some_and(|m| m.left == 0 && m.right == 0))
        .map(|(t, _)| t.duration_since(since))
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| s.rsplit_once(") ").map(|(_, r)| !r.starts_with('Z')))
        .unwrap_or(false)
}

/// What the console did once its terminal went at `t0`: how long it lived on, and how
/// soon after the robots stood.
fn after_the_terminal_went(
    emu: Running,
    t0: Instant,
    mut gone: impl FnMut() -> bool,
) -> (Duration, Duration) {
    wait_for("the console to end", || gone().then_some(()));
    let lived = t0.elapsed();
    std::thread::sleep(Duration::from_millis(100));
    let stood = stopped_since(&emu.log, t0).expect("a stop reached the robots");
    let last = emu
        .log
        .lock()
        .unwrap()
        .last()
        .and_then(|(_, c)| c.first().copied());
    assert!(
        last.is_some_and(|m| m.left == 0 && m.right == 0),
        "nothing drove them again: {last:?}"
    );
    let report = emu.finish();
    assert!(
        report.watchdog_stops.is_empty(),
        "stopped by frames, not by the cars' watchdog: {:?}",
        report.watchdog_stops
    );
    (lived, stood)
}

#[test]
fn a_killed_tmux_ends_the_console_and_stops_the_robots() {
    let Some(t) = Tmux::start("lost") else { return };
    let emu = emulator("tui-lost-tmux");
    let pid = t.console_with(&format!(
        "tui {EXPERIMENT} --port {} --lockstep",
        emu.link.display()
    ));
    wait_for("the alternate screen", || t.alternate().then_some(()));
    // The micro:bit link, the first execution, then run.
    for key in ["b", "e", "Space"] {
        t.tmux(&["send-keys", "-t", "t", key]);
        std::thread::sleep(Duration::from_millis(300));
    }
    wait_for("the robots to drive", || moving(&emu.log).then_some(()));
    let t0 = Instant::now();
    t.tmux(&["kill-server"]);
    let (lived, stood) = after_the_terminal_went(emu, t0, || !alive(pid));
    eprintln!("killed tmux: ended after {lived:?}, robots stopped after {stood:?}");
    assert!(lived < Duration::from_secs(1), "{lived:?}");
    assert!(stood < Duration::from_secs(1), "{stood:?}");
}

/// A pseudo-terminal of the test's: (master, slave), 120x40.
fn pty() -> (OwnedFd, OwnedFd) {
    let (mut m, mut s) = (-1, -1);
    let size = libc::winsize {
        ws_row: 40,
        ws_col: 120,
        ws_xpixel: 0,
        ws_ypixel: 0,
    };
    // SAFETY: openpty writes two fds; the name and termios may be null.
    let rc = unsafe {
        libc::openpty(
            &mut m,
            &mut s,
            std::ptr::null_mut(),
            std::ptr::null(),
            &size,
        )
    };
    assert_eq!(rc, 0, "openpty");
    // Not inherited: a child holding the master would keep the pty open.
    for fd in [m, s] {
        // SAFETY: sets a flag on our own open fd.
        unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    // SAFETY: both fds are open and ours.
    unsafe { (OwnedFd::from_raw_fd(m), OwnedFd::from_raw_fd(s)) }
}

/// The console on a pty that is not its controlling terminal, so that closing it sends no
/// SIGHUP: only the hang-up of its input tells.
#[test]
fn a_closed_pty_ends_the_console_and_stops_the_robots() {
    let emu = emulator("tui-lost-pty");
    let (master, slave) = pty();
    let fd = |f: &OwnedFd| Stdio::from(f.try_clone().expect("dup"));
    let mut child = Command::new(BIN)
        .args(["tui", EXPERIMENT, "--port"])
        .arg(&emu.link)
        .arg("--lockstep")
        .env("TERM", "xterm-256color")
        .stdin(fd(&slave))
        .stdout(fd(&slave))
        .stderr(fd(&slave))
        .spawn()
        .expect("the console starts");
    drop(slave);
    // Drain the screen, or the console would block writing it; the thread holds the only
    // master and closes it when told.
    let raw = master.as_raw_fd();
    let close = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let told = std::sync::Arc::clone(&close);
    let drain = std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while !told.load(std::sync::atomic::Ordering::SeqCst) {
            let mut p = libc::pollfd {
                fd: master.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: one live pollfd; then a read into a live buffer from our own fd.
            unsafe {
                if libc::poll(&mut p, 1, 20) > 0 {
                    libc::read(master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len());
                }
            }
        }
        drop(master);
    });
    std::thread::sleep(Duration::from_millis(800));
    for key in [b"b", b"e", b" "] {
        // SAFETY: writes one byte from a live buffer to the master, open until `close`.
        assert_eq!(unsafe { libc::write(raw, key.as_ptr().cast(), 1) }, 1);
        std::thread::sleep(Duration::from_millis(300));
    }
    wait_for("the robots to drive", || moving(&emu.log).then_some(()));
    // From the moment the master is let go (the thread closes it within its 20 ms poll).
    let t0 = Instant::now();
    close.store(true, std::sync::atomic::Ordering::SeqCst);
    drain.join().expect("the drain ends");
    let status = std::cell::Cell::new(None);
    let (lived, stood) = after_the_terminal_went(emu, t0, || {
        let s = child.try_wait().expect("wait");
        status.set(s);
        s.is_some()
    });
    eprintln!(
        "closed pty: ended after {lived:?} with {:?}, robots stopped after {stood:?}",
        status.get()
    );
    assert!(lived < Duration::from_secs(1), "{lived:?}");
    assert!(stood < Duration::from_secs(1), "{stood:?}");
    assert_eq!(
        status.get().and_then(|s| s.code()),
        Some(1),
        "a failed run: the terminal was lost"
    );
}

/// An experiment named with escape sequences (a window title, a screen clear): every
/// screen shows them escaped, no cell holds a control character, the tmux pane's title
/// stays, and an error quoting such input is escaped on stderr too.
#[test]
fn escape_sequences_reach_no_screen() {
    let dir = tempfile::tempdir().unwrap();
    let evil = "evil\\u001b]0;owned\\u0007\\u001b[2J";
    let text = std::fs::read_to_string("experiments/fig1.toml")
        .unwrap()
        .replace("name = \"fig1\"", &format!("name = \"{evil}\""))
        .replace("name = \"QL\"", "name = \"Q\\u001b[31mL\"")
        .replace("../maps/", &format!("{}/maps/", env!("CARGO_MANIFEST_DIR")));
    let file = dir.path().join("fig1.toml");
    std::fs::write(&file, text).unwrap();
    let exp = spec::load(&file).expect("loads");
    assert!(
        exp.name.contains('\u{1b}'),
        "the name holds ESC: {:?}",
        exp.name
    );
    let screens = [
        (
            App::browser(Catalog::scan(dir.path()), scripted_options()),
            "size 120x36\n",
        ),
        (
            App::run_view(exp.clone(), scripted_options()),
            "size 160x50\ne\n",
        ),
        (
            App::run_view(exp, scripted_options()),
            "size 120x36\ne\n?\n",
        ),
    ];
    for (mut app, keys) in screens {
        let buf = play_buffer(&mut app, &script::parse(keys).unwrap()).unwrap();
        app.quit();
        let raw: Vec<&str> = buf
            .content()
            .iter()
            .map(|c| c.symbol())
            .filter(|s| s.chars().any(char::is_control))
            .collect();
        assert!(raw.is_empty(), "{raw:?}");
        let text = amrlab::tui::view::buffer_text(&buf);
        assert!(
            text.contains("evil\\e]0;owned\\u{7}\\e[2J"),
            "escaped: {text}"
        );
    }
    // On a real terminal: the pane keeps its title.
    if let Some(t) = Tmux::start("escape") {
        t.console_with(&format!("tui {}", file.display()));
        wait_for("the alternate screen", || t.alternate().then_some(()));
        std::thread::sleep(Duration::from_millis(300));
        let title = t.tmux(&["display", "-p", "-t", "t", "#{pane_title}"]);
        assert!(!title.contains("owned"), "{title}");
    }
    // An error that quotes the input.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\n\"k\\u001b[2J\" = 1\n").unwrap();
    let out = Command::new(BIN).arg("tui").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains('\u{1b}') && err.contains("\\e[2J"), "{err}");
}
