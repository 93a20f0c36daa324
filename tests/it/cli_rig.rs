//! `amrlab rig` against `amrlab emulate --lockstep --camera-dir` over a real
//! pseudo-terminal: the emulator's camera has a delay of its own and car 1 a drive train
//! of its own (`--car-drive`); `rig latency` and `rig identify` must find them.

use crate::common::amrlab;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A blank 30 x 20 arena (1.5 m x 1.0 m) with the AMR and one patrol.
fn experiment(dir: &Path) -> std::path::PathBuf {
    let rows = vec![".".repeat(30); 20].join("\n");
    std::fs::write(
        dir.join("blank.map"),
        format!("type octile\nheight 20\nwidth 30\nmap\n{rows}\n"),
    )
    .unwrap();
    let file = dir.join("rig.toml");
    std::fs::write(
        &file,
        "name = \"rig\"\nmap = \"blank.map\"\nstart = [2, 2]\ngoal = [27, 17]\nruns = 1\n\n\
         [[planner]]\nname = \"A*\"\nkind = \"astar\"\n\n\
         [[dynamic_obstacle]]\npath = [[5, 15], [20, 15]]\n\n\
         [robot]\nbackend = \"microbit\"\nlockstep = true\n",
    )
    .unwrap();
    file
}

struct Emulator(Child);

impl Drop for Emulator {
    fn drop(&mut self) {
        // SAFETY: signalling our own child by its pid.
        unsafe {
            libc::kill(self.0.id() as libc::pid_t, libc::SIGINT);
        }
        let _ = self.0.wait();
    }
}

fn emulate(exp: &Path, link: &Path, cam: &Path, extra: &[&str]) -> Emulator {
    let child = Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .arg("emulate")
        .arg(exp)
        .arg("--link")
        .arg(link)
        .arg("--camera-dir")
        .arg(cam)
        .args(["--lockstep", "--camera-size", "320x240"])
        .args(extra)
        .stderr(Stdio::null())
        .spawn()
        .expect("starts");
    let t0 = Instant::now();
    while !(link.exists() && cam.join("frames.csv").exists()) {
        assert!(t0.elapsed() < Duration::from_secs(20), "no emulator");
        std::thread::sleep(Duration::from_millis(20));
    }
    Emulator(child)
}

fn rig(cmd: &str, link: &Path, cam: &Path, extra: &[&str]) -> (i32, String, String) {
    let camera = format!("dir:{}", cam.display());
    let mut args = vec![
        "rig",
        cmd,
        "--port",
        link.to_str().unwrap(),
        "--camera",
        &camera,
        "--lockstep",
        "--markers",
        "red,green;blue,yellow",
    ];
    args.extend_from_slice(extra);
    amrlab(&args)
}

#[test]
fn rig_latency_recovers_the_camera_delay_and_writes_it_into_the_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let exp = experiment(dir.path());
    let (link, cam) = (dir.path().join("link"), dir.path().join("cam"));
    for delay in [90.0, 220.0] {
        let d = format!("{delay}");
        let d = d.trim_end_matches(".0");
        let _emu = emulate(&exp, &link, &cam, &["--camera-delay-ms", d]);
        let (code, out, err) = rig("latency", &link, &cam, &["--flashes", "4"]);
        assert_eq!(code, 0, "{err}");
        let got: f64 = out
            .lines()
            .find_map(|l| l.strip_prefix("latency_ms = "))
            .and_then(|l| l.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{out}"));
        eprintln!("camera delay {delay} ms: measured {got} ms");
        assert!((got - delay).abs() <= 20.0, "{delay}: {out}");
        let cal = std::fs::read_to_string(cam.join("camera.toml")).unwrap();
        assert!(cal.contains(&format!("latency_ms = {got}")), "{cal}");
    }
}

#[test]
fn rig_identify_recovers_each_cars_dead_band_and_top_speed() {
    let dir = tempfile::tempdir().unwrap();
    let exp = experiment(dir.path());
    let (link, cam) = (dir.path().join("link"), dir.path().join("cam"));
    let _emu = emulate(&exp, &link, &cam, &["--car-drive", "1:35,0.9,0.09"]);
    let out_file = dir.path().join("car_drive.toml");
    let (code, out, err) = rig(
        "identify",
        &link,
        &cam,
        &[
            "--levels",
            "30,50,100,255",
            "--turn-rates",
            "3",
            "--latency-ms",
            "150",
            "-o",
            out_file.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{err}");
    eprintln!("{out}");
    let text = std::fs::read_to_string(&out_file).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let cars = v["robot"]["car_drive"]
        .as_array()
        .expect("car_drive tables");
    // The emulator's cars: car 0 the default Tiny:bit, car 1 as --car-drive says.
    for (k, (dead_band, top, base)) in [(20.0, 1.2966, 0.08), (35.0, 0.9, 0.09)]
        .into_iter()
        .enumerate()
    {
        let c = &cars[k];
        assert_eq!(c["car"].as_integer(), Some(k as i64));
        let d = c["dead_band"].as_integer().unwrap() as f64;
        let s = c["max_speed_mps"].as_float().unwrap();
        let b = c["wheel_base_m"].as_float().unwrap();
        assert!((d - dead_band).abs() <= 0.1 * dead_band, "car {k}: {text}");
        assert!((s - top).abs() <= 0.1 * top, "car {k}: {text}");
        assert!((b - base).abs() <= 0.1 * base, "car {k}: {text}");
    }
    // The tables read back as the experiment's [robot] and pass its checks.
    let mut with = std::fs::read_to_string(&exp).unwrap();
    with.push_str(&text);
    std::fs::write(&exp, with).unwrap();
    let (code, _, err) = amrlab(&["check", exp.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn bad_car_drives_and_rig_inputs_exit_2_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let exp = experiment(dir.path());
    let link = dir.path().join("link");
    for (flag, want) in [
        ("1:35", "K:DEADBAND,TOP_M_S"),
        ("1:300,1.0", "dead band must be 0..=254"),
        ("1:35,-1", "top speed (m/s) must be in (0, 100]"),
        ("x:35,1", "car K must be 0..=254"),
        ("2:35,1", "--car-drive 2"),
    ] {
        let (code, _, err) = amrlab(&[
            "emulate",
            exp.to_str().unwrap(),
            "--link",
            link.to_str().unwrap(),
            "--car-drive",
            flag,
        ]);
        assert_eq!(code, 2, "{flag}: {err}");
        assert!(err.contains(want), "{flag}: {err}");
    }
    let (code, _, err) = amrlab(&[
        "rig",
        "latency",
        "--port",
        link.to_str().unwrap(),
        "--camera",
        "http://127.0.0.1:1/video",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--calibration is needed"), "{err}");
}
