//! `amrlab firmware --out DIR` writes the committed hex files, byte for byte.

use crate::common;
use common::amrlab;

#[test]
fn firmware_writes_both_hex_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fw");
    let (code, stdout, stderr) = amrlab(&["firmware", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    for name in ["relay.hex", "robot.hex"] {
        let got = std::fs::read(out.join(name)).unwrap();
        let want = std::fs::read(format!("firmware/microbit/{name}")).unwrap();
        assert!(got == want, "{name} differs from firmware/microbit/{name}");
        assert!(got.starts_with(b":"), "{name} is Intel HEX");
        assert!(stdout.contains(name), "{stdout}");
    }
}

#[test]
fn firmware_into_a_file_fails_with_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("plain");
    std::fs::write(&file, "x").unwrap();
    let (code, _, stderr) = amrlab(&["firmware", "--out", file.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("cannot create"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
