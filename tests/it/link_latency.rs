//! Real time over a slow link: `amrlab emulate --delay-ms D` behind a pseudo-terminal and
//! `amrlab run` on a tiny map whose route passes a block's side half a cell from it. A
//! modest delay still reaches the goal without touching the block; a link too slow to
//! drive stops the run with the reason and exit 1 before the AMR moves.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// An 8x5 map, the route along row 2 past the block at (3, 3), on the micro:bit backend.
fn tiny_experiment(dir: &Path) -> PathBuf {
    std::fs::write(
        dir.join("tiny.map"),
        "type octile\nheight 5\nwidth 8\nmap\n........\n........\n........\n...@....\n........\n",
    )
    .expect("map");
    let file = dir.join("tiny.toml");
    std::fs::write(
        &file,
        "name = \"tiny-rt\"\nmap = \"tiny.map\"\nstart = [1, 2]\ngoal = [6, 2]\nruns = 1\n\
         cell_size_m = 0.05\n\n[[planner]]\nkind = \"astar\"\n\n[execution]\ntime_limit_s = 20\n\n\
         [robot]\nbackend = \"microbit\"\n",
    )
    .expect("experiment");
    file
}

/// `amrlab emulate` in real time, stopped by SIGINT when dropped.
struct Emulator {
    child: Option<Child>,
    link: PathBuf,
}

impl Emulator {
    fn start(exp: &Path, link: PathBuf, delay_ms: u32) -> Self {
        let child = Command::new(env!("CARGO_BIN_EXE_amrlab"))
            .arg("emulate")
            .arg(exp)
            .arg("--link")
            .arg(&link)
            .args(["--delay-ms", &delay_ms.to_string()])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("emulator starts");
        let t0 = Instant::now();
        while !link.exists() && t0.elapsed() < Duration::from_secs(20) {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(link.exists(), "the emulator made its link");
        Emulator {
            child: Some(child),
            link,
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            // SAFETY: signalling our own child by its pid.
            unsafe {
                libc::kill(child.id() as libc::pid_t, libc::SIGINT);
            }
            let _ = child.wait();
        }
    }
}

/// `amrlab run EXP --port LINK --format json`: exit code, the execution record, stderr.
fn run(exp: &Path, link: &Path) -> (Option<i32>, serde_json::Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .arg("run")
        .arg(exp)
        .args(["--format", "json", "--port"])
        .arg(link)
        .output()
        .expect("amrlab runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let json: serde_json::Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    let exec = json["planners"][0]["runs"][0]["execution"].clone();
    (out.status.code(), exec, stderr)
}

#[test]
fn a_modest_delay_still_reaches_the_goal() {
    let dir = tempfile::tempdir().expect("temp dir");
    let exp = tiny_experiment(dir.path());
    let emu = Emulator::start(&exp, dir.path().join("link"), 30);
    let (code, exec, stderr) = run(&exp, &emu.link);
    drop(emu);
    assert_eq!(code, Some(0), "{stderr}\n{exec}");
    assert_eq!(exec["success"], true, "{exec}");
    assert_eq!(exec["failure"], serde_json::Value::Null, "{exec}");
    assert!(!stderr.contains("collision"), "{stderr}");
}

#[test]
fn a_link_too_slow_aborts_with_the_reason_before_driving() {
    let dir = tempfile::tempdir().expect("temp dir");
    let exp = tiny_experiment(dir.path());
    // Every reply 250 ms late: beyond the 177 ms the defaults allow at the 50 ms period.
    let emu = Emulator::start(&exp, dir.path().join("link"), 250);
    let (code, exec, stderr) = run(&exp, &emu.link);
    drop(emu);
    assert_eq!(code, Some(1), "{stderr}\n{exec}");
    let why = exec["failure"].as_str().expect("a failure");
    assert!(why.starts_with("link too slow (rtt "), "{why}");
    assert!(why.contains(" ms > 177 ms limit"), "{why}");
    assert!(
        stderr.contains("failed on the robot link") && stderr.contains("link too slow"),
        "{stderr}"
    );
    // Refused before the first command: not driven, nothing measured, no collision.
    assert_eq!(exec["success"], false);
    assert_eq!(exec["ticks"], 0, "{exec}");
    assert_eq!(exec["time_taken_s"], serde_json::Value::Null, "{exec}");
    assert!(!stderr.contains("collision"), "{stderr}");
}
