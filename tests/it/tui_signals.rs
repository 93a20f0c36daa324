//! The console in a real terminal (a tmux pane): TERM, INT and HUP leave the terminal as
//! it was before (`stty -a`, and off the alternate screen) with exit code 128 + signal;
//! Ctrl-Z suspends it with the terminal restored, and a CONT brings it back. Skipped, with
//! the reason printed, only where tmux is not installed (.ci/run installs it).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_amrlab");

pub struct Tmux {
    socket: String,
    dir: tempfile::TempDir,
}

impl Tmux {
    /// A tmux server of its own, or None (and why) when tmux is not there.
    pub fn start(name: &str) -> Option<Tmux> {
        let probe = Command::new("tmux").arg("-V").output();
        if !probe.is_ok_and(|o| o.status.success()) {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "tmux is needed in CI (.ci/run installs it)"
            );
            eprintln!("skipped: tmux is not installed");
            return None;
        }
        Some(Tmux {
            socket: format!("amrlab-{name}-{}", std::process::id()),
            dir: tempfile::tempdir().unwrap(),
        })
    }

    pub fn tmux(&self, args: &[&str]) -> String {
        let out = Command::new("tmux")
            .args(["-L", &self.socket])
            .args(args)
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    }

    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// A pane that saves `stty -a` to B, runs the console (its pid in P), then saves its
    /// exit code to C and `stty -a` to A.
    fn console(&self) -> u32 {
        self.console_with("tui experiments/paper-static.toml")
    }

    /// [`Tmux::console`] running `amrlab ARGS`.
    pub fn console_with(&self, args: &str) -> u32 {
        let f = |n: &str| self.file(n).display().to_string();
        let script = format!(
            "stty -a > {b}; sh -c 'echo $$ > {p}; exec {BIN} {args}'; echo $? > {c}; stty -a > {a}; sleep 60",
            b = f("B"),
            p = f("P"),
            c = f("C"),
            a = f("A"),
        );
        let cwd = env!("CARGO_MANIFEST_DIR");
        self.tmux(&[
            "new-session",
            "-d",
            "-x",
            "120",
            "-y",
            "40",
            "-c",
            cwd,
            "-s",
            "t",
            &script,
        ]);
        wait_for("the console's pid", || {
            std::fs::read_to_string(self.file("P"))
                .ok()
                .and_then(|s| s.trim().parse().ok())
        })
    }

    pub fn alternate(&self) -> bool {
        self.tmux(&["display", "-p", "-t", "t", "#{alternate_on}"]) == "1"
    }

    fn stty_outside(&self) -> String {
        let tty = self.tmux(&["display", "-p", "-t", "t", "#{pane_tty}"]);
        let out = Command::new("stty")
            .arg("-a")
            .stdin(std::fs::File::open(&tty).unwrap())
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.tmux(&["kill-server"]);
    }
}

pub fn wait_for<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let t0 = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat.rsplit_once(") ")?.1.chars().next()
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: kill(2) on the console's pid, which this test started.
    unsafe { libc::kill(pid as i32, sig) };
}

fn read(p: &Path) -> Option<String> {
    std::fs::read_to_string(p).ok().filter(|s| !s.is_empty())
}

/// Start the console, wait until it is up, end it with `sig`: the terminal is as before.
fn ends_cleanly_on(sig: i32, name: &str) {
    let Some(t) = Tmux::start(name) else { return };
    let pid = t.console();
    wait_for("the alternate screen", || t.alternate().then_some(()));
    signal(pid, sig);
    let code = wait_for("the exit code", || read(&t.file("C")));
    assert_eq!(
        code.trim(),
        (128 + sig).to_string(),
        "exit code after signal {sig}"
    );
    let after = wait_for("stty after", || read(&t.file("A")));
    let before = read(&t.file("B")).unwrap();
    assert_eq!(after, before, "stty -a after signal {sig}");
    assert!(!t.alternate(), "left the alternate screen");
}

#[test]
fn term_restores_the_terminal() {
    ends_cleanly_on(libc::SIGTERM, "term");
}

#[test]
fn int_and_hup_restore_the_terminal() {
    ends_cleanly_on(libc::SIGINT, "int");
    ends_cleanly_on(libc::SIGHUP, "hup");
}

#[test]
fn ctrl_z_suspends_with_the_terminal_restored_and_cont_resumes() {
    let Some(t) = Tmux::start("tstp") else { return };
    let pid = t.console();
    wait_for("the alternate screen", || t.alternate().then_some(()));
    t.tmux(&["send-keys", "-t", "t", "C-z"]);
    wait_for("the console to stop", || {
        (state(pid) == Some('T')).then_some(())
    });
    assert!(!t.alternate(), "suspended off the alternate screen");
    let before = read(&t.file("B")).unwrap();
    assert_eq!(t.stty_outside(), before, "stty -a while suspended");
    signal(pid, libc::SIGCONT);
    wait_for("the console to come back", || t.alternate().then_some(()));
    assert_ne!(state(pid), Some('T'));
    // A TSTP from outside suspends it the same way.
    signal(pid, libc::SIGTSTP);
    wait_for("the console to stop again", || {
        (state(pid) == Some('T')).then_some(())
    });
    assert!(!t.alternate());
    signal(pid, libc::SIGCONT);
    wait_for("the console to come back again", || {
        t.alternate().then_some(())
    });
    signal(pid, libc::SIGTERM);
    let after = wait_for("stty after", || read(&t.file("A")));
    assert_eq!(after, before);
}
