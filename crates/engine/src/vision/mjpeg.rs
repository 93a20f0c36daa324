//! `http://HOST[:PORT]/PATH`: the MJPEG stream a phone camera app (DroidCam: port 4747,
//! path `/video`) or an IP camera serves, read and decoded in-process.
//!
//! The stream is one HTTP response of type `multipart/x-mixed-replace; boundary=B`: each
//! part, after a `--B` line and its own headers, is one JPEG. A part's `Content-Length`
//! is used when given; without it the part ends at the next boundary line.
//!
//! CHOICE: plain `std::net` rather than an HTTP client crate. The stream needs one GET
//! and a header parser; the request is HTTP/1.0, so no server may answer it chunked, and
//! cameras on a lab's network speak no TLS (an `https://` address is refused, saying so).
//! A client crate would add 10 crates to the build (ureq 3.6 with its default features
//! off: ureq, ureq-proto, http, httparse, bytes, base64, log, itoa, percent-encoding,
//! utf8-zero, by `cargo tree`) for what is some 150 lines here.

use super::{CapturedFrame, FrameSource, Image, VisionError};
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// How long to wait for the camera to accept the connection.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(3);
/// A stream that sends nothing for this long has stalled (a run's `[tracking] stall_ms`
/// stops the cars much earlier; this ends the reading thread).
const READ_TIMEOUT: Duration = Duration::from_secs(5);
/// The longest header line and the most header bytes before a part, bytes.
const MAX_LINE: usize = 8 * 1024;
/// The largest JPEG taken, bytes (a 4K frame at high quality is about 3 MB).
const MAX_PART: usize = 32 * 1024 * 1024;

/// Where an `http://` address points.
#[derive(Debug, Clone, PartialEq)]
struct Address {
    host: String,
    port: u16,
    path: String,
}

fn bad(url: &str, why: &str) -> VisionError {
    VisionError::Invalid(format!("`{url}`: {why}"))
}

fn parse_address(url: &str) -> Result<Address, VisionError> {
    if url.starts_with("https://") {
        return Err(bad(
            url,
            "https is not supported (amrlab reads cameras without TLS): give the camera's \
             http:// address, as DroidCam and IP cameras serve on the local network",
        ));
    }
    let rest = url
        .strip_prefix("http://")
        .ok_or_else(|| bad(url, "an MJPEG address starts with http://"))?;
    let (authority, path) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, "/"),
    };
    if authority.contains('@') {
        return Err(bad(
            url,
            "a user name or password in the address is not supported: turn the camera's \
             password off on the lab network",
        ));
    }
    let (host, port) = match authority.rsplit_once(':') {
        Some((h, p)) if !h.ends_with(']') || h.starts_with('[') => {
            let port = p
                .parse::<u16>()
                .ok()
                .filter(|p| *p > 0)
                .ok_or_else(|| bad(url, &format!("the port must be 1..=65535, found `{p}`")))?;
            (h, port)
        }
        _ => (authority, 80),
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() || path.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return Err(bad(url, "expected http://HOST[:PORT]/PATH"));
    }
    Ok(Address {
        host: host.to_string(),
        port,
        path: path.to_string(),
    })
}

/// Whether `url` is an address [`HttpSource::open`] can read (no connection is made).
pub fn check_address(url: &str) -> Result<(), VisionError> {
    parse_address(url).map(|_| ())
}

/// A socket and the bytes read from it but not taken yet.
struct Buffered {
    sock: TcpStream,
    buf: Vec<u8>,
    pos: usize,
}

impl Buffered {
    /// The bytes not taken, after reading more when there are none; empty at the end.
    fn fill(&mut self) -> std::io::Result<&[u8]> {
        if self.pos == self.buf.len() {
            self.buf.resize(64 * 1024, 0);
            self.pos = 0;
            let n = loop {
                match self.sock.read(&mut self.buf) {
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    r => break r,
                }
            };
            self.buf.truncate(*n.as_ref().unwrap_or(&0));
            n?;
        }
        Ok(&self.buf[self.pos..])
    }

    fn consume(&mut self, n: usize) {
        self.pos = (self.pos + n).min(self.buf.len());
    }

    /// Put `bytes` back in front of what is not taken.
    fn unread(&mut self, bytes: &[u8]) {
        let mut b = bytes.to_vec();
        b.extend_from_slice(&self.buf[self.pos..]);
        self.buf = b;
        self.pos = 0;
    }
}

/// The JPEG parts of an MJPEG stream, decoded.
pub struct HttpSource {
    url: String,
    stream: Buffered,
    /// The delimiter line: `--` and the boundary.
    delimiter: String,
    /// The last part ended at a delimiter line (no `Content-Length`): the next part's
    /// headers come at once.
    at_headers: bool,
    closed: bool,
    start: Instant,
    next: u64,
}

impl HttpSource {
    /// Connect, send the GET and check that the answer is an MJPEG stream.
    pub fn open(url: &str) -> Result<HttpSource, VisionError> {
        let a = parse_address(url)?;
        let src = |m: String| VisionError::Source(format!("{url}: {m}"));
        let addrs: Vec<_> = (a.host.as_str(), a.port)
            .to_socket_addrs()
            .map_err(|e| src(format!("cannot resolve host `{}`: {e}", a.host)))?
            .collect();
        let mut last = None;
        let mut sock = None;
        for addr in &addrs {
            match TcpStream::connect_timeout(addr, CONNECT_TIMEOUT) {
                Ok(s) => {
                    sock = Some(s);
                    break;
                }
                Err(e) => last = Some(e),
            }
        }
        let mut sock = sock.ok_or_else(|| {
            src(format!(
                "cannot connect to {}:{} ({}): is the camera (app) running, and this machine \
                 on its network?",
                a.host,
                a.port,
                last.map_or("no address".into(), |e| e.to_string())
            ))
        })?;
        let io = |e: std::io::Error| src(e.to_string());
        sock.set_read_timeout(Some(READ_TIMEOUT)).map_err(io)?;
        let _ = sock.set_nodelay(true);
        // One write: a server that answers the first bytes must not find the rest late.
        let request = format!(
            "GET {} HTTP/1.0\r\nHost: {}:{}\r\nUser-Agent: amrlab\r\n\
             Accept: multipart/x-mixed-replace\r\n\r\n",
            a.path, a.host, a.port
        );
        sock.write_all(request.as_bytes()).map_err(io)?;
        let mut s = HttpSource {
            url: url.to_string(),
            stream: Buffered {
                sock,
                buf: Vec::new(),
                pos: 0,
            },
            delimiter: String::new(),
            at_headers: false,
            closed: false,
            start: Instant::now(),
            next: 0,
        };
        let status = s.line()?.unwrap_or_default();
        let code = status.split_whitespace().nth(1);
        if !status.starts_with("HTTP/") || code != Some("200") {
            return Err(src(format!(
                "the server answered `{}`, not `200 OK`: check the address (DroidCam: \
                 http://PHONE:4747/video)",
                status.trim()
            )));
        }
        let headers = s.headers()?;
        let kind = header(&headers, "content-type")
            .unwrap_or_default()
            .to_string();
        if !kind
            .to_ascii_lowercase()
            .starts_with("multipart/x-mixed-replace")
        {
            return Err(src(format!(
                "content type `{kind}` is not an MJPEG stream (multipart/x-mixed-replace): \
                 check the address (DroidCam: http://PHONE:4747/video)"
            )));
        }
        let boundary = kind
            .split(';')
            .filter_map(|p| p.trim().split_once('='))
            .find(|(k, _)| k.trim().eq_ignore_ascii_case("boundary"))
            .map(|(_, v)| v.trim().trim_matches('"').to_string())
            .filter(|b| !b.is_empty())
            .ok_or_else(|| src(format!("content type `{kind}` names no boundary")))?;
        // Some cameras put the dashes into the boundary itself; both forms are read.
        s.delimiter = format!("--{}", boundary.trim_start_matches("--"));
        s.start = Instant::now();
        Ok(s)
    }

    fn read_error(&self, e: std::io::Error) -> VisionError {
        use std::io::ErrorKind::{TimedOut, WouldBlock};
        if matches!(e.kind(), TimedOut | WouldBlock) {
            VisionError::Source(format!(
                "{}: stalled, no data for {} s (after {} frame(s))",
                self.url,
                READ_TIMEOUT.as_secs(),
                self.next
            ))
        } else {
            VisionError::Source(format!("{}: {e}", self.url))
        }
    }

    fn not_mjpeg(&self, what: &str) -> VisionError {
        VisionError::Source(format!("{}: {what}: not an MJPEG stream", self.url))
    }

    /// One line without its line end; `None` at the end of the stream.
    fn line(&mut self) -> Result<Option<String>, VisionError> {
        let mut line = Vec::new();
        loop {
            let chunk = match self.stream.fill() {
                Ok(c) => c,
                Err(e) => return Err(self.read_error(e)),
            };
            if chunk.is_empty() {
                return Ok((!line.is_empty()).then(|| text(&line)));
            }
            let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i + 1, true),
                None => (chunk.len(), false),
            };
            line.extend_from_slice(&chunk[..take]);
            self.stream.consume(take);
            if done {
                return Ok(Some(text(&line)));
            }
            if line.len() > MAX_LINE {
                return Err(self.not_mjpeg(&format!("a line longer than {MAX_LINE} bytes")));
            }
        }
    }

    /// Header lines up to the blank one, as (lower-case name, value).
    fn headers(&mut self) -> Result<Vec<(String, String)>, VisionError> {
        let mut out = Vec::new();
        let mut bytes = 0;
        while let Some(l) = self.line()? {
            if l.is_empty() {
                return Ok(out);
            }
            bytes += l.len();
            if bytes > 4 * MAX_LINE {
                return Err(self.not_mjpeg("headers that never end"));
            }
            if let Some((k, v)) = l.split_once(':') {
                out.push((k.trim().to_ascii_lowercase(), v.trim().to_string()));
            }
        }
        Err(VisionError::Source(format!(
            "{}: the stream ended inside a header",
            self.url
        )))
    }

    /// Skip to the next delimiter line; `false` at the stream's end.
    fn skip_to_delimiter(&mut self) -> Result<bool, VisionError> {
        let mut skipped = 0;
        while let Some(l) = self.line()? {
            if l == self.delimiter {
                return Ok(true);
            }
            if l.starts_with(&self.delimiter) && l.ends_with("--") {
                return Ok(false); // the closing delimiter
            }
            skipped += l.len() + 2;
            if skipped > 4 * MAX_LINE {
                let what = format!("no `{}` line where a part should start", self.delimiter);
                return Err(self.not_mjpeg(&what));
            }
        }
        Ok(false)
    }

    /// `n` bytes of a part's body.
    fn body_of_length(&mut self, n: usize) -> Result<Vec<u8>, VisionError> {
        let mut body = Vec::with_capacity(n);
        while body.len() < n {
            let chunk = match self.stream.fill() {
                Ok(c) => c,
                Err(e) => return Err(self.read_error(e)),
            };
            if chunk.is_empty() {
                return Err(VisionError::Source(format!(
                    "{}: the stream ended inside frame {} ({} of {n} bytes)",
                    self.url,
                    self.next,
                    body.len()
                )));
            }
            let take = chunk.len().min(n - body.len());
            body.extend_from_slice(&chunk[..take]);
            self.stream.consume(take);
        }
        Ok(body)
    }

    /// A part's body without a length: the bytes up to the next delimiter line, which is
    /// taken too.
    fn body_skip_to_delimiter(&mut self) -> Result<Vec<u8>, VisionError> {
        let end = format!("\r\n{}", self.delimiter).into_bytes();
        let mut body = Vec::new();
        loop {
            let chunk = match self.stream.fill() {
                Ok(c) => c,
                Err(e) => return Err(self.read_error(e)),
            };
            if chunk.is_empty() {
                self.closed = true;
                return Ok(body); // the stream ended after its last part
            }
            let from = body.len().saturating_sub(end.len());
            let n = chunk.len();
            body.extend_from_slice(chunk);
            self.stream.consume(n);
            if let Some(i) = find(&body[from..], &end) {
                let cut = from + i;
                self.stream.unread(&body[cut + end.len()..]);
                body.truncate(cut);
                // The rest of the delimiter line: its line end, or `--` when it closes.
                let tail = self.line()?.unwrap_or_default();
                self.closed = tail.starts_with("--");
                self.at_headers = !self.closed;
                return Ok(body);
            }
            if body.len() > MAX_PART {
                return Err(self.too_big());
            }
        }
    }

    fn too_big(&self) -> VisionError {
        VisionError::Source(format!(
            "{}: frame {} is over {} MB: not a camera's JPEG",
            self.url,
            self.next,
            MAX_PART >> 20
        ))
    }
}

impl FrameSource for HttpSource {
    fn next_frame(&mut self) -> Result<Option<CapturedFrame>, VisionError> {
        if self.closed {
            return Ok(None);
        }
        if !std::mem::take(&mut self.at_headers) && !self.skip_to_delimiter()? {
            self.closed = true;
            return Ok(None);
        }
        let headers = self.headers()?;
        let body = match header(&headers, "content-length") {
            Some(v) => {
                let n = v
                    .parse::<usize>()
                    .map_err(|_| self.not_mjpeg(&format!("a part's length is `{v}`")))?;
                if n > MAX_PART {
                    return Err(self.too_big());
                }
                self.body_of_length(n)?
            }
            None => self.body_skip_to_delimiter()?,
        };
        let t_s = self.start.elapsed().as_secs_f64();
        let image = Image::decode(&body)
            .map_err(|e| VisionError::Source(format!("{}: frame {}: {e}", self.url, self.next)))?;
        let index = self.next;
        self.next += 1;
        Ok(Some(CapturedFrame { index, t_s, image }))
    }
}

fn text(line: &[u8]) -> String {
    String::from_utf8_lossy(line).trim_end().to_string()
}

fn header<'a>(headers: &'a [(String, String)], name: &str) -> Option<&'a str> {
    headers
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_read_or_refused_with_the_reason() {
        let a = parse_address("http://192.168.1.7:4747/video").unwrap();
        assert_eq!(
            (a.host.as_str(), a.port, a.path.as_str()),
            ("192.168.1.7", 4747, "/video")
        );
        let a = parse_address("http://cam.local").unwrap();
        assert_eq!((a.port, a.path.as_str()), (80, "/"));
        let a = parse_address("http://[::1]:8080/mjpg").unwrap();
        assert_eq!((a.host.as_str(), a.port), ("::1", 8080));
        for (url, want) in [
            ("https://cam/video", "https is not supported"),
            ("http://u:p@cam/video", "password"),
            ("http://cam:0/video", "port must be"),
            ("http://cam:99999/", "port must be"),
            ("http:///video", "expected http://HOST"),
        ] {
            let e = parse_address(url).unwrap_err().to_string();
            assert!(e.contains(want), "{url}: {e}");
        }
    }

    #[test]
    fn an_unreachable_host_is_named() {
        // A port nobody listens on: bind one, note it, close it.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let url = format!("http://127.0.0.1:{port}/video");
        let e = HttpSource::open(&url).err().unwrap().to_string();
        assert!(
            e.contains("cannot connect to 127.0.0.1") && e.contains(&url),
            "{e}"
        );
    }

    /// Serve `response` once on a local port; its address.
    fn serve(response: Vec<u8>) -> String {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = l.local_addr().unwrap().port();
        std::thread::spawn(move || {
            let (mut c, _) = l.accept().unwrap();
            let mut req = [0u8; 1024];
            let _ = c.read(&mut req);
            let _ = c.write_all(&response);
        });
        format!("http://127.0.0.1:{port}/video")
    }

    fn tiny(v: u8) -> Image {
        Image::from_fn(5, 4, |x, y| [v, x as u8, y as u8])
    }

    #[test]
    fn parts_with_and_without_a_length_are_read_to_the_closing_delimiter() {
        let mut r = b"HTTP/1.0 200 OK\r\nServer: cam\r\n\
            Content-Type: multipart/x-mixed-replace; boundary=\"frame\"\r\n\r\n"
            .to_vec();
        let (a, b) = (tiny(10).encode_png(), tiny(20).encode_png());
        r.extend(
            format!(
                "--frame\r\nContent-Type: image/png\r\nContent-Length: {}\r\n\r\n",
                a.len()
            )
            .bytes(),
        );
        r.extend(&a);
        r.extend(b"\r\n--frame\r\nContent-Type: image/png\r\n\r\n");
        r.extend(&b);
        r.extend(b"\r\n--frame\r\n\r\n");
        r.extend(&a);
        r.extend(b"\r\n--frame--\r\n");
        let mut s = HttpSource::open(&serve(r)).unwrap();
        let got: Vec<_> = std::iter::from_fn(|| s.next_frame().unwrap()).collect();
        assert_eq!(got.len(), 3);
        assert_eq!(got[0].image, tiny(10));
        assert_eq!(got[1].image, tiny(20));
        assert_eq!((got[2].image.pixel(0, 0), got[2].index), ([10, 0, 0], 2));
        assert!(got[0].t_s <= got[2].t_s);
    }

    #[test]
    fn a_page_that_is_no_stream_is_refused_with_its_content_type() {
        let html = b"HTTP/1.1 200 OK\r\nContent-Type: text/html\r\n\r\n<html>".to_vec();
        let e = HttpSource::open(&serve(html)).err().unwrap().to_string();
        assert!(e.contains("`text/html` is not an MJPEG stream"), "{e}");
        let missing = b"HTTP/1.1 404 Not Found\r\n\r\n".to_vec();
        let e = HttpSource::open(&serve(missing)).err().unwrap().to_string();
        assert!(e.contains("answered `HTTP/1.1 404 Not Found`"), "{e}");
        let garbage = b"HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace;boundary=b\r\n\r\n--b\r\nContent-Length: 4\r\n\r\nabcd".to_vec();
        let mut s = HttpSource::open(&serve(garbage)).unwrap();
        let e = s.next_frame().unwrap_err().to_string();
        assert!(e.contains("frame 0"), "{e}");
    }
}
