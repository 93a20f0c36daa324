//! Making your own experiment: `amrlab new` writes a template that passes `check`;
//! `map show` prints a Moving AI map that reads back as the same map; completions and man
//! pages come from the command line's own definitions.

use crate::common;
use amrlab_engine::grid::{parse_map, read_map};
use common::amrlab;
use std::path::Path;
use std::process::Command;

fn amrlab_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_amrlab"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn new_writes_a_template_that_checks_and_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (code, stdout, stderr) = amrlab_in(dir.path(), &["new", "demo"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("wrote demo.toml and demo.map"), "{stdout}");
    let (code, stdout, stderr) = amrlab_in(dir.path(), &["check", "demo.toml"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("demo.toml: ok."), "{stdout}");
    let text = std::fs::read_to_string(dir.path().join("demo.toml")).unwrap();
    assert!(
        text.contains("# alpha = 0.1"),
        "planner defaults listed:\n{text}"
    );
    let (code, _, stderr) = amrlab_in(dir.path(), &["run", "demo.toml", "--runs", "1"]);
    assert_eq!(code, 0, "{stderr}");
    // Never over an existing file.
    let (code, _, stderr) = amrlab_in(dir.path(), &["new", "demo"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("demo.toml exists"), "{stderr}");
}

#[test]
fn new_on_a_given_map_picks_a_connected_start_and_goal() {
    let dir = tempfile::tempdir().unwrap();
    let map = std::fs::canonicalize("maps/movingai/arena.map").unwrap();
    let (code, _, stderr) = amrlab_in(
        dir.path(),
        &["new", "arena", "--map", map.to_str().unwrap()],
    );
    assert_eq!(code, 0, "{stderr}");
    let (code, stdout, stderr) = amrlab_in(dir.path(), &["check", "arena.toml"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("49x49 map"), "{stdout}");
    assert!(
        !dir.path().join("arena.map").exists(),
        "the given map is used, not copied"
    );
}

#[test]
fn map_show_reads_back_as_the_same_map() {
    for file in [
        "maps/static-37x29.map",
        "maps/dynamic-37x29.map",
        "maps/fig1-20x20.map",
        "maps/movingai/arena.map",
        "maps/movingai/8room_000.map",
    ] {
        let want = read_map(Path::new(file)).unwrap();
        let (code, stdout, stderr) = amrlab(&["map", "show", file]);
        assert_eq!(code, 0, "{file}: {stderr}");
        assert_eq!(parse_map(&stdout).unwrap(), want, "{file}");
        assert!(stdout.contains('@') && !stdout.contains('#'), "{file}");
        assert!(stderr.contains("free cells"), "the summary is on stderr");
    }
    let (_, marked, _) = amrlab(&[
        "map",
        "show",
        "maps/fig1-20x20.map",
        "--start",
        "1,18",
        "--goal",
        "18,1",
    ]);
    assert_eq!(
        parse_map(&marked).unwrap(),
        read_map(Path::new("maps/fig1-20x20.map")).unwrap(),
        "S and G are passable terrain"
    );
    assert_eq!(
        marked.lines().nth(4 + 18).unwrap().chars().nth(1),
        Some('S')
    );
    let (code, ruled, stderr) = amrlab(&["map", "show", "maps/fig1-20x20.map", "--rulers"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(ruled.lines().next().unwrap().trim(), "1");
    assert!(
        ruled
            .lines()
            .nth(1)
            .unwrap()
            .trim_start()
            .starts_with("0123456789")
    );
    assert!(ruled.lines().nth(2 + 19).unwrap().starts_with("19 "));
}

#[test]
fn completions_and_man_pages() {
    for shell in ["bash", "zsh", "fish"] {
        let (code, stdout, stderr) = amrlab(&["completions", shell]);
        assert_eq!(code, 0, "{shell}: {stderr}");
        assert!(
            stdout.contains("amrlab") && stdout.contains("plot"),
            "{shell}"
        );
    }
    let (code, stdout, _) = amrlab(&["man"]);
    assert_eq!(code, 0);
    assert!(stdout.contains(".TH amrlab 1"), "{stdout}");
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = amrlab(&["man", "--out", dir.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let run = std::fs::read_to_string(dir.path().join("amrlab-run.1")).unwrap();
    assert!(run.contains("\\-\\-plots"), "{run}");
}
