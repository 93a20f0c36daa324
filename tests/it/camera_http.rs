//! `http://` MJPEG frames: a test server on 127.0.0.1 serves the JPEG files of a folder
//! as DroidCam does (multipart/x-mixed-replace, one part per frame period); `amrlab
//! track` on the stream and on the folder (`dir:`) tracks the same poses.

use crate::common::amrlab;
use crate::vision_support::{FPS, sequence};
use amrlab_engine::vision::Image;
use std::io::{Read, Write};
use std::net::TcpListener;
use std::path::Path;
use std::time::Duration;

fn jpeg(im: &Image) -> Vec<u8> {
    let mut out = Vec::new();
    jpeg_encoder::Encoder::new(&mut out, 92)
        .encode(
            im.as_raw(),
            im.width() as u16,
            im.height() as u16,
            jpeg_encoder::ColorType::Rgb,
        )
        .unwrap();
    out
}

/// Serve one client: `head` (status and headers), then each part after a boundary line,
/// a frame period apart; with `lengths`, each part says its Content-Length.
fn serve(head: &str, parts: Vec<Vec<u8>>, lengths: bool) -> String {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    let head = head.to_string();
    std::thread::spawn(move || {
        let Ok((mut c, _)) = l.accept() else { return };
        // The whole request, up to its blank line.
        let mut req = Vec::new();
        let mut b = [0u8; 512];
        while !req.windows(4).any(|w| w == b"\r\n\r\n") {
            match c.read(&mut b) {
                Ok(0) | Err(_) => return,
                Ok(n) => req.extend_from_slice(&b[..n]),
            }
        }
        let _ = c.write_all(head.as_bytes());
        for p in parts {
            let mut part = b"--amrlabframe\r\nContent-Type: image/jpeg\r\n".to_vec();
            if lengths {
                part.extend(format!("Content-Length: {}\r\n", p.len()).bytes());
            }
            part.extend(b"\r\n");
            part.extend(&p);
            part.extend(b"\r\n");
            if c.write_all(&part).is_err() {
                return;
            }
            std::thread::sleep(Duration::from_secs_f64(1.0 / FPS));
        }
        let _ = c.write_all(b"--amrlabframe--\r\n");
    });
    format!("http://127.0.0.1:{port}/video")
}

const MJPEG: &str =
    "HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace;boundary=amrlabframe\r\n\r\n";

fn track(frames: &str, cal: &Path) -> (i32, String, String) {
    amrlab(&[
        "track",
        frames,
        "--markers",
        "red,green;blue,yellow",
        "--calibration",
        cal.to_str().unwrap(),
    ])
}

#[test]
fn an_mjpeg_stream_tracks_the_same_poses_as_its_frames_in_a_folder() {
    let seq = sequence(11, 2, 10, false);
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    let parts: Vec<Vec<u8>> = seq.frames.iter().map(jpeg).collect();
    for (i, p) in parts.iter().enumerate() {
        std::fs::write(frames.join(format!("f{i:03}.jpg")), p).unwrap();
    }
    let cal = dir.path().join("camera.toml");
    seq.camera.calibration.save(&cal).unwrap();
    let (code, from_dir, err) = track(&format!("dir:{}", frames.display()), &cal);
    assert_eq!(code, 0, "{err}");
    assert_eq!(from_dir.lines().count(), 1 + 2 * 10, "{from_dir}");
    for lengths in [true, false] {
        let url = serve(MJPEG, parts.clone(), lengths);
        let (code, from_http, err) = track(&url, &cal);
        assert_eq!(code, 0, "{err}");
        assert_eq!(from_http, from_dir, "Content-Length given: {lengths}");
    }
    // Not one lost, and on the truth: the stream is the frames, not something like them.
    assert!(!from_dir.contains(",true"), "{from_dir}");
}

#[test]
fn a_page_an_unreachable_camera_and_frames_of_another_size_are_named() {
    let seq = sequence(12, 1, 2, false);
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("camera.toml");
    seq.camera.calibration.save(&cal).unwrap();
    let html = serve(
        "HTTP/1.1 200 OK\r\nContent-Type: text/html\r\n\r\n<html></html>",
        vec![],
        true,
    );
    let (code, _, err) = track(&html, &cal);
    assert_ne!(code, 0);
    assert!(err.contains("`text/html` is not an MJPEG stream"), "{err}");

    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let (code, _, err) = track(&format!("http://127.0.0.1:{port}/video"), &cal);
    assert_ne!(code, 0);
    assert!(
        err.contains(&format!("cannot connect to 127.0.0.1:{port}")),
        "{err}"
    );

    // Half-size frames against the 640 x 480 calibration.
    let small: Vec<Vec<u8>> = seq
        .frames
        .iter()
        .map(|f| jpeg(&Image::from_fn(320, 240, |x, y| f.pixel(2 * x, 2 * y))))
        .collect();
    let (code, _, err) = track(&serve(MJPEG, small, true), &cal);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("320x240") && err.contains("640x480"), "{err}");
}
