//! Frame sources: where the tracker's frames come from.
//!
//! - `dir:PATH`: the PNG/JPEG files of a directory in name order (recorded sessions,
//!   rendered test sequences); frame k is stamped k / fps seconds.
//! - `pipe:COMMAND`: a shell command writing raw RGB24 frames of width x height to its
//!   stdout (ffmpeg from a V4L2 webcam or DroidCam: docs/hardware.md); each frame is
//!   stamped when its last byte is read, seconds since the source was opened; opened with
//!   a frame rate ([`open_source`]), never sooner than one period after the frame before:
//!   a recorded file piped through `cat` arrives all at once, and the tracker's motion
//!   gate must see the time the frames took to film, not the time they took to copy.
//! - `http://HOST:PORT/PATH`: an MJPEG stream (DroidCam, IP cameras), decoded in-process
//!   ([`super::mjpeg`]); each frame is stamped when its last byte is read.
//!
//! There is no direct V4L2 reader: the `v4l` crate generates its bindings with bindgen,
//! which needs libclang (a system package this project does not require); ffmpeg through
//! `pipe:` covers the same cameras.

use super::{Image, VisionError};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::Instant;

/// One frame and when it was captured.
#[derive(Debug, Clone, PartialEq)]
pub struct CapturedFrame {
    /// 0, 1, 2, ... in the order the source gave them.
    pub index: u64,
    /// Capture time, seconds from the source's start.
    pub t_s: f64,
    pub image: Image,
}

/// A stream of frames; `Ok(None)` at its end.
pub trait FrameSource {
    fn next_frame(&mut self) -> Result<Option<CapturedFrame>, VisionError>;
}

/// The image files of a directory, in name order.
pub struct DirSource {
    files: Vec<PathBuf>,
    next: usize,
    fps: f64,
}

fn is_image(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["png", "jpg", "jpeg"].contains(&e.to_ascii_lowercase().as_str()))
}

impl DirSource {
    /// The PNG/JPEG files of `dir`; frame k is stamped k / `fps` s.
    pub fn new(dir: &Path, fps: f64) -> Result<DirSource, VisionError> {
        let entries = std::fs::read_dir(dir).map_err(|e| VisionError::io(dir, e))?;
        let mut files = Vec::new();
        for e in entries {
            let p = e.map_err(|e| VisionError::io(dir, e))?.path();
            if p.is_file() && is_image(&p) {
                files.push(p);
            }
        }
        if files.is_empty() {
            return Err(VisionError::File {
                path: dir.to_path_buf(),
                message: "no .png, .jpg or .jpeg files in this directory".into(),
            });
        }
        if !(fps > 0.0 && fps.is_finite()) {
            return Err(VisionError::Invalid(format!(
                "fps must be positive, found {fps}"
            )));
        }
        files.sort();
        Ok(DirSource {
            files,
            next: 0,
            fps,
        })
    }

    pub fn len(&self) -> usize {
        self.files.len()
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
}

impl FrameSource for DirSource {
    fn next_frame(&mut self) -> Result<Option<CapturedFrame>, VisionError> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(None);
        };
        let image = Image::load(path)?;
        let index = self.next as u64;
        self.next += 1;
        Ok(Some(CapturedFrame {
            index,
            t_s: index as f64 / self.fps,
            image,
        }))
    }
}

/// Raw RGB24 frames from a child process's stdout.
pub struct PipeSource {
    child: Child,
    command: String,
    stdout: ChildStdout,
    width: u32,
    height: u32,
    start: Instant,
    next: u64,
    /// The shortest time between two frames' stamps, s (0: stamped on arrival).
    period_s: f64,
    last_t: Option<f64>,
    /// Bytes read ahead (the first frames, to check their size), not yet handed out.
    pending: Vec<u8>,
}

/// How many bytes the size check reads first: two expected frames, and at least two of
/// 640 x 480 (a smaller frame size than the stream's is found from as many bytes).
fn probe_len(frame: usize) -> usize {
    (2 * frame).max(2 * 640 * 480 * 3)
}

impl PipeSource {
    /// Run `command` with `sh -c`; its stderr goes to ours, so its errors are seen.
    pub fn spawn(command: &str, width: u32, height: u32) -> Result<PipeSource, VisionError> {
        if width == 0 || height == 0 {
            return Err(VisionError::Invalid(format!(
                "a pipe source needs the frame size, found {width}x{height}"
            )));
        }
        if command.trim().is_empty() {
            return Err(VisionError::Invalid(
                "`pipe:` needs a command whose stdout is raw rgb24 frames (like \
                 `pipe:ffmpeg -f v4l2 -i /dev/video0 -f rawvideo -pix_fmt rgb24 -`)"
                    .into(),
            ));
        }
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(command)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| VisionError::Source(format!("cannot start `{command}`: {e}")))?;
        let stdout = child
            .stdout
            .take()
            .ok_or_else(|| VisionError::Source("the child has no stdout".into()))?;
        Ok(PipeSource {
            child,
            command: command.to_string(),
            stdout,
            width,
            height,
            start: Instant::now(),
            next: 0,
            period_s: 0.0,
            last_t: None,
            pending: Vec::new(),
        })
    }

    /// Stamp frames no closer together than one period at `fps` (0 or less: on arrival
    /// only). A camera delivering faster than `fps` would fall behind its stamps: give
    /// its true rate.
    pub fn paced(mut self, fps: f64) -> Self {
        self.period_s = if fps > 0.0 { 1.0 / fps } else { 0.0 };
        self
    }

    /// Fill `buf` from the bytes read ahead, then from the pipe; how many bytes came.
    fn fill(&mut self, buf: &mut [u8]) -> Result<usize, VisionError> {
        let ahead = self.pending.len().min(buf.len());
        buf[..ahead].copy_from_slice(&self.pending[..ahead]);
        self.pending.drain(..ahead);
        let mut got = ahead;
        while got < buf.len() {
            match self.stdout.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(VisionError::Source(format!("reading frames: {e}"))),
            }
        }
        Ok(got)
    }

    /// Before the first frame: read ahead and refuse a stream whose rows and frames line
    /// up at another size (`super::rawsize`).
    fn check_size(&mut self) -> Result<(), VisionError> {
        let frame = self.width as usize * self.height as usize * 3;
        let mut probe = vec![0u8; probe_len(frame)];
        let got = self.fill(&mut probe)?;
        probe.truncate(got);
        let found = super::rawsize::mismatch(&probe, (self.width, self.height));
        self.pending = probe;
        match found {
            None => Ok(()),
            Some((w, 0)) => Err(VisionError::Source(format!(
                "`{}` sends frames {w} pixels wide, not the {}x{} expected: set the frame \
                 size ([tracking] width and height, or --size) to the camera's",
                self.command, self.width, self.height
            ))),
            Some((w, h)) => Err(VisionError::Source(format!(
                "`{}` sends {w}x{h} frames, not the {}x{} expected: set the frame size \
                 ([tracking] width and height, or --size) to {w}x{h}",
                self.command, self.width, self.height
            ))),
        }
    }

    /// The stream ended: an error unless the command ended well after some frames.
    fn ended(&mut self) -> Result<Option<CapturedFrame>, VisionError> {
        let status = self.child.wait().ok();
        let failed = status.is_some_and(|s| !s.success());
        if failed || self.next == 0 {
            let how = match status {
                Some(s) => format!("ended ({s})"),
                None => "ended".to_string(),
            };
            return Err(VisionError::Source(format!(
                "`{}` {how} after {} frame(s)",
                self.command, self.next
            )));
        }
        Ok(None)
    }
}

impl FrameSource for PipeSource {
    fn next_frame(&mut self) -> Result<Option<CapturedFrame>, VisionError> {
        if self.next == 0 && self.pending.is_empty() {
            self.check_size()?;
        }
        let size = self.width as usize * self.height as usize * 3;
        let mut buf = vec![0u8; size];
        let got = self.fill(&mut buf)?;
        if got == 0 {
            return self.ended();
        }
        if got < size {
            return Err(VisionError::Source(format!(
                "frame {} ended after {got} of {size} bytes: is the command's output really \
                 {}x{} rgb24?",
                self.next + 1,
                self.width,
                self.height
            )));
        }
        let arrived = self.start.elapsed().as_secs_f64();
        let t_s = self
            .last_t
            .map_or(arrived, |t| arrived.max(t + self.period_s));
        self.last_t = Some(t_s);
        let index = self.next;
        self.next += 1;
        Ok(Some(CapturedFrame {
            index,
            t_s,
            image: Image::from_raw(self.width, self.height, buf)?,
        }))
    }
}

impl Drop for PipeSource {
    fn drop(&mut self) {
        // A camera command never ends by itself; leaving it would keep the device busy.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Open `dir:PATH`, `pipe:COMMAND` or `http://...` (a bare path is a directory). `size`
/// is needed by `pipe:`; `fps` stamps `dir:` frames and paces `pipe:` ones
/// ([`PipeSource::paced`]).
pub fn open_source(
    spec: &str,
    size: Option<(u32, u32)>,
    fps: f64,
) -> Result<Box<dyn FrameSource>, VisionError> {
    if let Some(cmd) = spec.strip_prefix("pipe:") {
        let (w, h) = size.ok_or_else(|| {
            VisionError::Invalid("`pipe:` frames need the frame size (width x height)".into())
        })?;
        return Ok(Box::new(PipeSource::spawn(cmd, w, h)?.paced(fps)));
    }
    if spec.starts_with("http://") || spec.starts_with("https://") {
        return Ok(Box::new(super::HttpSource::open(spec)?));
    }
    let dir = spec.strip_prefix("dir:").unwrap_or(spec);
    Ok(Box::new(DirSource::new(Path::new(dir), fps)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny(v: u8) -> Image {
        let mut im = Image::new(4, 3);
        im.as_raw_mut().fill(v);
        im
    }

    #[test]
    fn dir_frames_come_in_name_order_and_skip_other_files() {
        let d = tempfile::tempdir().unwrap();
        tiny(20).save_png(&d.path().join("f002.png")).unwrap();
        tiny(10).save_png(&d.path().join("f001.PNG")).unwrap();
        std::fs::write(d.path().join("notes.txt"), "x").unwrap();
        let mut s = open_source(&format!("dir:{}", d.path().display()), None, 10.0).unwrap();
        let a = s.next_frame().unwrap().unwrap();
        let b = s.next_frame().unwrap().unwrap();
        assert_eq!((a.image.pixel(0, 0)[0], a.index, a.t_s), (10, 0, 0.0));
        assert_eq!((b.image.pixel(0, 0)[0], b.index, b.t_s), (20, 1, 0.1));
        assert!(s.next_frame().unwrap().is_none());
    }

    #[test]
    fn empty_dir_and_bad_image_are_errors() {
        let d = tempfile::tempdir().unwrap();
        assert!(DirSource::new(d.path(), 30.0).is_err());
        std::fs::write(d.path().join("a.png"), "not a png").unwrap();
        let mut s = DirSource::new(d.path(), 30.0).unwrap();
        let e = s.next_frame().unwrap_err().to_string();
        assert!(e.contains("a.png"), "{e}");
    }

    #[test]
    fn pipe_frames_are_read_whole_and_a_short_one_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let raw = d.path().join("two.rgb");
        let mut bytes = tiny(7).as_raw().to_vec();
        bytes.extend_from_slice(tiny(9).as_raw());
        std::fs::write(&raw, &bytes).unwrap();
        let mut s =
            open_source(&format!("pipe:cat '{}'", raw.display()), Some((4, 3)), 0.0).unwrap();
        let a = s.next_frame().unwrap().unwrap();
        let b = s.next_frame().unwrap().unwrap();
        assert_eq!((a.image, b.image.pixel(3, 2)), (tiny(7), [9, 9, 9]));
        assert!(b.t_s >= a.t_s);
        assert!(s.next_frame().unwrap().is_none());
        // Paced at 10 fps: the two frames that came at once are stamped 0.1 s apart.
        let mut s =
            open_source(&format!("pipe:cat '{}'", raw.display()), Some((4, 3)), 10.0).unwrap();
        let a = s.next_frame().unwrap().unwrap();
        let b = s.next_frame().unwrap().unwrap();
        assert!(b.t_s - a.t_s >= 0.1 - 1e-12, "{} {}", a.t_s, b.t_s);
        for (cmd, want) in [
            ("false", "exit status: 1) after 0 frame"),
            ("true", "after 0 frame"),
        ] {
            let mut s = PipeSource::spawn(cmd, 4, 3).unwrap();
            let e = s.next_frame().unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        assert!(PipeSource::spawn(" ", 4, 3).is_err());
        bytes.truncate(40);
        std::fs::write(&raw, &bytes).unwrap();
        let mut s = PipeSource::spawn(&format!("cat '{}'", raw.display()), 4, 3).unwrap();
        s.next_frame().unwrap().unwrap();
        let e = s.next_frame().unwrap_err().to_string();
        assert!(e.contains("4 of 36 bytes"), "{e}");
        assert!(open_source("pipe:cat", None, 0.0).is_err());
    }
}
