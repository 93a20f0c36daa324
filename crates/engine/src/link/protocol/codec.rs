//! Frames on the wire: encoding into a fixed buffer and the canonical-form decoder.

use std::fmt::Write as _;

use super::message::{CarIdentity, ErrorCode, Heartbeat, Message, Rgb, Telemetry};
use super::{HEADING_MAX_URAD, MAX_FRAME, MAX_LINE, MAX_RADIO_BAND, MOTOR_MAX, crc16};

/// A message with its sequence number. Replies echo the seq of the frame they answer;
/// unsolicited frames (streamed telemetry) carry the sender's own counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WireFrame {
    pub seq: u16,
    pub msg: Message,
}

/// An encoded frame, `\n` included, in a fixed buffer.
#[derive(Clone, Copy)]
pub struct Encoded {
    buf: [u8; MAX_FRAME],
    len: usize,
}

impl Encoded {
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }
}

impl std::fmt::Debug for Encoded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", String::from_utf8_lossy(self.as_bytes()))
    }
}

impl std::ops::Deref for Encoded {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.as_bytes()
    }
}

struct Cursor<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl std::fmt::Write for Cursor<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        if end > self.buf.len() {
            return Err(std::fmt::Error);
        }
        self.buf[self.len..end].copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

impl WireFrame {
    pub fn new(seq: u16, msg: Message) -> Self {
        WireFrame { seq, msg }
    }

    /// Encode to the wire form. Every message fits: the longest (telemetry with extreme
    /// values) is 76 bytes.
    pub fn encode(&self) -> Encoded {
        let mut out = Encoded {
            buf: [0; MAX_FRAME],
            len: 0,
        };
        let mut c = Cursor {
            buf: &mut out.buf,
            len: 0,
        };
        // The buffer holds the longest frame (see the test `longest_frame_fits`), so the
        // writes cannot fail.
        let _ = write!(c, "${},{}", self.seq, self.msg.letter() as char);
        let _ = match self.msg {
            Message::Motors { robot, left, right } => write!(c, ",{robot},{left},{right}"),
            Message::Led { robot, r, g, b } => write!(c, ",{robot},{r},{g},{b}"),
            Message::Markers { robot, front, rear } => write!(
                c,
                ",{robot},{},{},{},{},{},{}",
                front.r, front.g, front.b, rear.r, rear.g, rear.b
            ),
            Message::Band { band } => write!(c, ",{band}"),
            Message::Tick { dt_us } => write!(c, ",{dt_us}"),
            Message::Place {
                robot,
                x_um,
                y_um,
                heading_urad,
            } => write!(c, ",{robot},{x_um},{y_um},{heading_urad}"),
            Message::Pong {
                uptime_ms,
                radio_group,
                radio_band,
            } => write!(c, ",{uptime_ms},{radio_group},{radio_band}"),
            Message::Telemetry(t) => write!(
                c,
                ",{},{},{},{},{},{}",
                t.robot, t.robots, t.x_um, t.y_um, t.heading_urad, t.time_us
            ),
            Message::Heartbeat(h) => match h.car {
                None => write!(c, ",{},{},{}", h.robot, h.seq, h.battery_mv),
                Some(id) => write!(
                    c,
                    ",{},{},{},{:08X},{},{}",
                    h.robot, h.seq, h.battery_mv, id.serial, id.version, id.markers_crc
                ),
            },
            Message::Error { code } => write!(c, ",{}", code.0),
            Message::StopAll | Message::Ping | Message::Ack => Ok(()),
        };
        let crc = crc16(&c.buf[1..c.len]);
        let _ = writeln!(c, "*{crc:04X}");
        out.len = c.len;
        out
    }
}

/// Why a line is not a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("line longer than {MAX_FRAME} bytes")]
    TooLong,
    #[error("line does not start with '$'")]
    NoStart,
    #[error("no '*' and four hex digits at the end")]
    NoChecksum,
    #[error("character not allowed in a frame")]
    BadCharacter,
    #[error("checksum mismatch (computed {computed:04X}, frame says {found:04X})")]
    ChecksumMismatch { computed: u16, found: u16 },
    #[error("malformed sequence number or type")]
    Syntax,
    /// The checksum held, so the seq is trustworthy and the sender may be told.
    #[error("unknown frame type '{}' (seq {seq})", *letter as char)]
    UnknownType { seq: u16, letter: u8 },
    #[error("bad arguments for '{}' (seq {seq})", *letter as char)]
    BadArgument { seq: u16, letter: u8 },
}

impl DecodeError {
    /// The seq and error code to answer with, when the frame's seq can be trusted.
    pub fn reply(&self) -> (u16, ErrorCode) {
        match *self {
            DecodeError::UnknownType { seq, .. } => (seq, ErrorCode::UNKNOWN_TYPE),
            DecodeError::BadArgument { seq, .. } => (seq, ErrorCode::BAD_ARGUMENT),
            _ => (0, ErrorCode::BAD_FRAME),
        }
    }
}

fn hex_digit(b: u8) -> Option<u16> {
    match b {
        b'0'..=b'9' => Some((b - b'0') as u16),
        b'A'..=b'F' => Some((b - b'A' + 10) as u16),
        _ => None,
    }
}

/// A canonical unsigned decimal: digits only, no leading zero (except "0"), at most `max`.
fn parse_u(s: &[u8], max: u64) -> Option<u64> {
    if s.is_empty() || s.len() > 20 || (s.len() > 1 && s[0] == b'0') {
        return None;
    }
    let mut v: u64 = 0;
    for &b in s {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add((b - b'0') as u64)?;
    }
    (v <= max).then_some(v)
}

/// A canonical signed decimal in `-bound..=bound` ("-0" refused).
fn parse_i(s: &[u8], bound: i64) -> Option<i64> {
    match s.split_first() {
        Some((b'-', rest)) => {
            let v = parse_u(rest, bound as u64)?;
            (v != 0).then_some(-(v as i64))
        }
        _ => parse_u(s, bound as u64).map(|v| v as i64),
    }
}

/// Decode one line (without its `\n`). See the module doc for what is refused.
pub fn decode(line: &[u8]) -> Result<WireFrame, DecodeError> {
    if line.len() > MAX_LINE {
        return Err(DecodeError::TooLong);
    }
    if line.first() != Some(&b'$') {
        return Err(DecodeError::NoStart);
    }
    let n = line.len();
    if n < 9 || line[n - 5] != b'*' {
        return Err(DecodeError::NoChecksum);
    }
    let mut found: u16 = 0;
    for &b in &line[n - 4..] {
        found = (found << 4) | hex_digit(b).ok_or(DecodeError::NoChecksum)?;
    }
    let body = &line[1..n - 5];
    if !body
        .iter()
        .all(|&b| b.is_ascii_digit() || b.is_ascii_uppercase() || b == b',' || b == b'-')
    {
        return Err(DecodeError::BadCharacter);
    }
    let computed = crc16(body);
    if computed != found {
        return Err(DecodeError::ChecksumMismatch { computed, found });
    }

    let mut fields = body.split(|&b| b == b',');
    let seq = fields
        .next()
        .and_then(|s| parse_u(s, u16::MAX as u64))
        .ok_or(DecodeError::Syntax)? as u16;
    let letter = match fields.next() {
        Some([l]) if l.is_ascii_uppercase() => *l,
        _ => return Err(DecodeError::Syntax),
    };
    let mut args = [&b""[..]; 7];
    let mut count = 0;
    for f in fields {
        if count == args.len() {
            return Err(DecodeError::BadArgument { seq, letter });
        }
        args[count] = f;
        count += 1;
    }
    let bad = DecodeError::BadArgument { seq, letter };
    let want = |k: usize| if count == k { Ok(()) } else { Err(bad) };
    let u = |i: usize, max: u64| parse_u(args[i], max).ok_or(bad);
    let i = |i: usize, bound: i64| parse_i(args[i], bound).ok_or(bad);
    let msg = match letter {
        b'M' => {
            want(3)?;
            Message::Motors {
                robot: u(0, 255)? as u8,
                left: i(1, MOTOR_MAX as i64)? as i16,
                right: i(2, MOTOR_MAX as i64)? as i16,
            }
        }
        b'S' => {
            want(0)?;
            Message::StopAll
        }
        b'L' => {
            want(4)?;
            Message::Led {
                robot: u(0, 255)? as u8,
                r: u(1, 255)? as u8,
                g: u(2, 255)? as u8,
                b: u(3, 255)? as u8,
            }
        }
        b'C' => {
            want(7)?;
            let rgb = |at: usize| -> Result<Rgb, DecodeError> {
                Ok(Rgb::new(
                    u(at, 255)? as u8,
                    u(at + 1, 255)? as u8,
                    u(at + 2, 255)? as u8,
                ))
            };
            Message::Markers {
                robot: u(0, 255)? as u8,
                front: rgb(1)?,
                rear: rgb(4)?,
            }
        }
        b'F' => {
            want(1)?;
            Message::Band {
                band: u(0, MAX_RADIO_BAND as u64)? as u8,
            }
        }
        b'P' => {
            want(0)?;
            Message::Ping
        }
        b'T' => {
            want(1)?;
            Message::Tick {
                dt_us: u(0, u32::MAX as u64)? as u32,
            }
        }
        b'W' => {
            want(4)?;
            Message::Place {
                robot: u(0, 255)? as u8,
                x_um: i(1, i32::MAX as i64)? as i32,
                y_um: i(2, i32::MAX as i64)? as i32,
                heading_urad: i(3, HEADING_MAX_URAD as i64)? as i32,
            }
        }
        b'A' => {
            want(0)?;
            Message::Ack
        }
        b'R' => {
            want(3)?;
            Message::Pong {
                uptime_ms: u(0, u32::MAX as u64)? as u32,
                radio_group: u(1, 255)? as u8,
                radio_band: u(2, MAX_RADIO_BAND as u64)? as u8,
            }
        }
        b'D' => {
            want(6)?;
            let t = Telemetry {
                robot: u(0, 255)? as u8,
                robots: u(1, 255)? as u8,
                x_um: i(2, i32::MAX as i64)? as i32,
                y_um: i(3, i32::MAX as i64)? as i32,
                heading_urad: i(4, HEADING_MAX_URAD as i64)? as i32,
                time_us: u(5, u64::MAX)?,
            };
            if t.robot >= t.robots {
                return Err(bad);
            }
            Message::Telemetry(t)
        }
        b'H' => {
            // Firmware 1: robot, seq, battery; 2 on: serial (hex), version, markers' CRC.
            let car = match count {
                3 => None,
                6 => {
                    let hex = args[3];
                    let digit = |b: u8| match b {
                        b'0'..=b'9' => Some(b - b'0'),
                        b'A'..=b'F' => Some(b - b'A' + 10),
                        _ => None,
                    };
                    let serial = (hex.len() == 8)
                        .then(|| {
                            hex.iter()
                                .try_fold(0u32, |v, &b| Some(v << 4 | u32::from(digit(b)?)))
                        })
                        .flatten()
                        .ok_or(bad)?;
                    Some(CarIdentity {
                        serial,
                        version: u(4, 255)? as u8,
                        markers_crc: u(5, 255)? as u8,
                    })
                }
                _ => return Err(bad),
            };
            Message::Heartbeat(Heartbeat {
                robot: u(0, 255)? as u8,
                seq: u(1, u16::MAX as u64)? as u16,
                battery_mv: u(2, u16::MAX as u64)? as u16,
                car,
            })
        }
        b'E' => {
            want(1)?;
            Message::Error {
                code: ErrorCode(u(0, 255)? as u8),
            }
        }
        _ => return Err(DecodeError::UnknownType { seq, letter }),
    };
    Ok(WireFrame { seq, msg })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_examples() {
        // These exact bytes appear in docs/protocol.md.
        let m = WireFrame::new(
            17,
            Message::Motors {
                robot: 0,
                left: 120,
                right: -80,
            },
        );
        assert_eq!(m.encode().as_bytes(), b"$17,M,0,120,-80*608A\n");
        assert_eq!(
            WireFrame::new(3, Message::Ping).encode().as_bytes(),
            b"$3,P*4917\n"
        );
        assert_eq!(
            WireFrame::new(0, Message::StopAll).encode().as_bytes(),
            b"$0,S*2024\n"
        );
        assert_eq!(
            WireFrame::new(17, Message::Ack).encode().as_bytes(),
            b"$17,A*85C6\n"
        );
        let pong = WireFrame::new(
            3,
            Message::Pong {
                uptime_ms: 52113,
                radio_group: 42,
                radio_band: 76,
            },
        );
        assert_eq!(pong.encode().as_bytes(), b"$3,R,52113,42,76*92CC\n");
        let markers = WireFrame::new(
            6,
            Message::Markers {
                robot: 0,
                front: Rgb::new(255, 0, 0),
                rear: Rgb::new(0, 0, 255),
            },
        );
        assert_eq!(
            markers.encode().as_bytes(),
            b"$6,C,0,255,0,0,0,0,255*BC12\n"
        );
        let band = WireFrame::new(8, Message::Band { band: 25 });
        assert_eq!(band.encode().as_bytes(), b"$8,F,25*10E2\n");
        let beat = WireFrame::new(
            12,
            Message::Heartbeat(Heartbeat {
                robot: 0,
                seq: 17,
                battery_mv: 0,
                car: None,
            }),
        );
        assert_eq!(beat.encode().as_bytes(), b"$12,H,0,17,0*85C8\n");
        let id = CarIdentity {
            serial: 0x9E37_79B1,
            version: 2,
            markers_crc: 0x5A,
        };
        let beat2 = WireFrame::new(
            13,
            Message::Heartbeat(Heartbeat {
                robot: 1,
                seq: 17,
                battery_mv: 0,
                car: Some(id),
            }),
        );
        let line = String::from_utf8(beat2.encode().as_bytes().to_vec()).unwrap();
        assert!(line.starts_with("$13,H,1,17,0,9E3779B1,2,90*"), "{line}");
        let back = decode(line.trim_end().as_bytes()).unwrap();
        assert_eq!(back, beat2);
        let led = WireFrame::new(
            5,
            Message::Led {
                robot: 1,
                r: 255,
                g: 0,
                b: 0,
            },
        );
        assert_eq!(led.encode().as_bytes(), b"$5,L,1,255,0,0*8508\n");
        let tick = WireFrame::new(42, Message::Tick { dt_us: 50_000 });
        assert_eq!(tick.encode().as_bytes(), b"$42,T,50000*59A4\n");
        let place = WireFrame::new(
            7,
            Message::Place {
                robot: 0,
                x_um: 125_000,
                y_um: 725_000,
                heading_urad: 0,
            },
        );
        assert_eq!(place.encode().as_bytes(), b"$7,W,0,125000,725000,0*3C8A\n");
        let t = Telemetry {
            robot: 0,
            robots: 3,
            x_um: 1_250_000,
            y_um: -340_500,
            heading_urad: 1_570_796,
            time_us: 12_500_000,
        };
        assert_eq!(
            WireFrame::new(42, Message::Telemetry(t))
                .encode()
                .as_bytes(),
            b"$42,D,0,3,1250000,-340500,1570796,12500000*EC66\n"
        );
        assert_eq!(
            WireFrame::new(42, Message::Ack).encode().as_bytes(),
            b"$42,A*D273\n"
        );
        let nak = WireFrame::new(
            0,
            Message::Error {
                code: ErrorCode::BAD_FRAME,
            },
        );
        assert_eq!(nak.encode().as_bytes(), b"$0,E,1*F63A\n");
        assert_eq!(&crate::link::microbit::STOP_FRAME, b"$0,S*2024\n");
    }

    #[test]
    fn longest_frame_fits() {
        let t = Telemetry {
            robot: 254,
            robots: 255,
            x_um: i32::MIN + 1,
            y_um: -i32::MAX,
            heading_urad: -HEADING_MAX_URAD,
            time_us: u64::MAX,
        };
        let e = WireFrame::new(u16::MAX, Message::Telemetry(t)).encode();
        assert!(e.len() <= MAX_FRAME, "{}", e.len());
        assert_eq!(
            decode(&e[..e.len() - 1]).unwrap().msg,
            Message::Telemetry(t)
        );
    }

    #[test]
    fn refuses_non_canonical_numbers() {
        for body in [
            "01,P",
            "1,M,0,07,1",
            "1,M,0,-0,1",
            "1,M,0,256,1",
            "1,M,0,1",
            "1,PP",
            "1,W,0,1,2",
            "1,W,0,1,2,3141594",
            "1,W,0,-0,2,3",
            "1,W,0,2147483648,2,3",
            "1,F,84",
            "1,C,0,1,2,3,4,5",
            "1,C,0,1,2,3,4,5,256",
            "1,R,1,42",
            "1,H,0,65536,0",
        ] {
            let line = format!("${body}*{:04X}", crc16(body.as_bytes()));
            assert!(decode(line.as_bytes()).is_err(), "{line}");
        }
    }

    #[test]
    fn unknown_type_keeps_seq() {
        let line = format!("$9,Z*{:04X}", crc16(b"9,Z"));
        let err = decode(line.as_bytes()).unwrap_err();
        assert_eq!(err.reply(), (9, ErrorCode::UNKNOWN_TYPE));
    }
}
