//! Splitting a byte stream into frame lines.

use super::MAX_LINE;
use super::codec::{DecodeError, WireFrame, decode};

/// Splits a byte stream into lines of at most [`MAX_LINE`] bytes and decodes each. An
/// over-long line is dropped whole (up to its `\n`) and reported once as
/// [`DecodeError::TooLong`]. One trailing `\r` is ignored (MakeCode's `writeLine` sends
/// `\r\n`); empty lines are skipped. Fixed memory, no allocation.
#[derive(Clone)]
pub struct LineReader {
    buf: [u8; MAX_LINE],
    len: usize,
    overflow: bool,
}

impl Default for LineReader {
    fn default() -> Self {
        LineReader {
            buf: [0; MAX_LINE],
            len: 0,
            overflow: false,
        }
    }
}

impl LineReader {
    pub fn new() -> Self {
        Self::default()
    }

    /// Feed received bytes; `on_line` gets one result per completed line.
    pub fn feed(&mut self, bytes: &[u8], mut on_line: impl FnMut(Result<WireFrame, DecodeError>)) {
        self.feed_raw(bytes, |line| on_line(line.and_then(decode)));
    }

    /// Like [`LineReader::feed`] but hands over each line undecoded (without `\n` or the
    /// trailing `\r`), so a caller may inspect or alter it first (the emulator's faults).
    pub fn feed_raw(&mut self, bytes: &[u8], mut on_line: impl FnMut(Result<&[u8], DecodeError>)) {
        for &b in bytes {
            if b == b'\n' {
                if self.overflow {
                    on_line(Err(DecodeError::TooLong));
                } else {
                    let mut line = &self.buf[..self.len];
                    if let [head @ .., b'\r'] = line {
                        line = head;
                    }
                    if !line.is_empty() {
                        on_line(Ok(line));
                    }
                }
                self.len = 0;
                self.overflow = false;
            } else if self.overflow {
                continue;
            } else if self.len < MAX_LINE {
                self.buf[self.len] = b;
                self.len += 1;
            } else {
                self.overflow = true;
            }
        }
    }

    /// Forget a partial line (after a reconnect).
    pub fn clear(&mut self) {
        self.len = 0;
        self.overflow = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::protocol::Message;

    #[test]
    fn line_reader_handles_crlf_overflow_and_split_input() {
        let mut r = LineReader::new();
        let mut got = Vec::new();
        let f = WireFrame::new(5, Message::Ping).encode();
        let mut stream = Vec::new();
        stream.extend_from_slice(&f[..f.len() - 1]);
        stream.extend_from_slice(b"\r\n");
        stream.extend(std::iter::repeat_n(b'x', 300));
        stream.push(b'\n');
        stream.extend_from_slice(&f);
        for chunk in stream.chunks(7) {
            r.feed(chunk, |x| got.push(x));
        }
        assert_eq!(
            got,
            vec![
                Ok(WireFrame::new(5, Message::Ping)),
                Err(DecodeError::TooLong),
                Ok(WireFrame::new(5, Message::Ping))
            ]
        );
    }
}
