//! `amrlab emulate` refuses bad fault and timing options with exit 2 and a message naming
//! the option, never a panic.

use crate::common;
use common::amrlab;

#[test]
fn bad_emulator_options_exit_2_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("link");
    let link = link.to_str().unwrap();
    for (args, option) in [
        (&["--disconnect-after-s", "-1"][..], "--disconnect-after-s"),
        (&["--disconnect-after-s", "nan"], "--disconnect-after-s"),
        (&["--disconnect-after-s", "inf"], "--disconnect-after-s"),
        (&["--disconnect-after-s", "1e30"], "--disconnect-after-s"),
        (&["--disconnect-after-s", "soon"], "--disconnect-after-s"),
        (&["--delay-ms", "99999999999"], "--delay-ms"),
        (&["--delay-ms", "-5"], "--delay-ms"),
        (&["--drop", "nan"], "--drop"),
        (&["--drop", "-0.5"], "--drop"),
        (&["--corrupt", "2"], "--corrupt"),
        (&["--telemetry-hz", "inf"], "--telemetry-hz"),
        (&["--telemetry-hz", "-3"], "--telemetry-hz"),
    ] {
        let mut argv = vec!["emulate", "experiments/paper-static.toml", "--link", link];
        argv.extend_from_slice(args);
        let (code, stdout, stderr) = amrlab(&argv);
        assert_eq!(code, 2, "{args:?}: exit {code}\n{stderr}");
        assert!(stderr.contains(option), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(stdout.is_empty());
        assert!(!std::path::Path::new(link).exists(), "no link left behind");
    }
}

/// Ctrl-C ends the emulator with a short summary of what it did, not a debug dump.
#[test]
fn ctrl_c_prints_a_short_summary() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("link");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .args(["emulate", "experiments/paper-static.toml", "--link"])
        .arg(&link)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    let t0 = std::time::Instant::now();
    while !link.exists() && t0.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(link.exists(), "the emulator made its link");
    // SAFETY: signalling our own child by its pid.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let out = child.wait_with_output().expect("ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("emulator stopped: 0 lines from the host"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("EmulatorReport {"),
        "no debug dump: {stderr}"
    );
    assert!(stderr.lines().count() <= 4, "{stderr}");
    assert!(!link.exists(), "the link is removed");
}

/// `amrlab cars` lists the emulated cars with their serial numbers and firmware.
#[test]
fn cars_lists_what_the_relay_hears() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("link");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .args(["emulate", "experiments/paper-dynamic.toml", "--link"])
        .arg(&link)
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("starts");
    let t0 = std::time::Instant::now();
    while !link.exists() && t0.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let (code, out, err) = amrlab(&[
        "cars",
        "--port",
        link.to_str().unwrap(),
        "--listen-s",
        "0.6",
    ]);
    // SAFETY: signalling our own child by its pid.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let _ = child.wait();
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("car(s) heard"), "{out}");
    assert!(out.contains("\n0   9E370000  2"), "{out}");
    assert!(out.contains("\n1   9E371111  2"), "{out}");
    let (code, _, err) = amrlab(&["cars", "--port", "/nonexistent/tty"]);
    assert_eq!(code, 1);
    assert!(err.contains("/nonexistent/tty"), "{err}");
}
