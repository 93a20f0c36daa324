//! Property tests of the frame codec (docs/protocol.md): every message round-trips; every
//! corrupted, truncated or oversized frame is refused; random garbage never panics and
//! decodes only as often as a 16-bit checksum allows.

use amrlab_engine::link::protocol::{
    CarIdentity, DecodeError, ErrorCode, HEADING_MAX_URAD, Heartbeat, LineReader, MAX_FRAME,
    MAX_RADIO_BAND, Message, Rgb, Telemetry, WireFrame, crc16, decode,
};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};

fn message() -> impl Strategy<Value = Message> {
    let wheel = -255i16..=255;
    prop_oneof![
        (any::<u8>(), wheel.clone(), wheel).prop_map(|(robot, left, right)| Message::Motors {
            robot,
            left,
            right
        }),
        Just(Message::StopAll),
        (any::<u8>(), any::<u8>(), any::<u8>(), any::<u8>())
            .prop_map(|(robot, r, g, b)| Message::Led { robot, r, g, b }),
        Just(Message::Ping),
        any::<u32>().prop_map(|dt_us| Message::Tick { dt_us }),
        (
            any::<u8>(),
            -i32::MAX..=i32::MAX,
            -i32::MAX..=i32::MAX,
            -HEADING_MAX_URAD..=HEADING_MAX_URAD
        )
            .prop_map(|(robot, x_um, y_um, heading_urad)| Message::Place {
                robot,
                x_um,
                y_um,
                heading_urad
            }),
        Just(Message::Ack),
        (any::<u32>(), any::<u8>(), 0u8..=MAX_RADIO_BAND).prop_map(
            |(uptime_ms, radio_group, radio_band)| Message::Pong {
                uptime_ms,
                radio_group,
                radio_band
            }
        ),
        (any::<u8>(), any::<[u8; 6]>()).prop_map(|(robot, c)| Message::Markers {
            robot,
            front: Rgb::new(c[0], c[1], c[2]),
            rear: Rgb::new(c[3], c[4], c[5]),
        }),
        (0u8..=MAX_RADIO_BAND).prop_map(|band| Message::Band { band }),
        (
            any::<u8>(),
            any::<u16>(),
            any::<u16>(),
            proptest::option::of(any::<(u32, u8, u8)>())
        )
            .prop_map(|(robot, seq, battery_mv, id)| {
                Message::Heartbeat(Heartbeat {
                    robot,
                    seq,
                    battery_mv,
                    car: id.map(|(serial, version, markers_crc)| CarIdentity {
                        serial,
                        version,
                        markers_crc,
                    }),
                })
            }),
        (
            1u8..=255,
            any::<u8>(),
            -i32::MAX..=i32::MAX,
            -i32::MAX..=i32::MAX,
            -HEADING_MAX_URAD..=HEADING_MAX_URAD,
            any::<u64>()
        )
            .prop_map(|(robots, r, x_um, y_um, heading_urad, time_us)| {
                Message::Telemetry(Telemetry {
                    robot: r % robots,
                    robots,
                    x_um,
                    y_um,
                    heading_urad,
                    time_us,
                })
            }),
        any::<u8>().prop_map(|c| Message::Error { code: ErrorCode(c) }),
    ]
}

fn frame() -> impl Strategy<Value = WireFrame> {
    (any::<u16>(), message()).prop_map(|(seq, msg)| WireFrame { seq, msg })
}

fn line_of(f: &WireFrame) -> Vec<u8> {
    let e = f.encode();
    assert_eq!(e.last(), Some(&b'\n'));
    e[..e.len() - 1].to_vec()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn round_trip(f in frame()) {
        let e = f.encode();
        prop_assert!(e.len() <= MAX_FRAME);
        prop_assert_eq!(decode(&line_of(&f)), Ok(f));
        // And through the stream reader, in arbitrary chunks.
        let mut r = LineReader::new();
        let mut got = Vec::new();
        for chunk in e.chunks(3) {
            r.feed(chunk, |x| got.push(x));
        }
        prop_assert_eq!(got, vec![Ok(f)]);
    }

    /// Any one byte changed to any other value is refused (CRC-16 catches every burst of
    /// up to 16 bits; changes of '$', '*' and the CRC digits break the syntax or the match).
    #[test]
    fn every_single_byte_corruption_is_refused(f in frame(), at in any::<prop::sample::Index>(), x in 1u8..=255) {
        let mut line = line_of(&f);
        let i = at.index(line.len());
        line[i] ^= x;
        prop_assert!(decode(&line).is_err(), "{:?} accepted", String::from_utf8_lossy(&line));
    }

    #[test]
    fn every_truncation_is_refused(f in frame()) {
        let line = line_of(&f);
        for cut in 0..line.len() {
            prop_assert!(decode(&line[..cut]).is_err());
            prop_assert!(decode(&line[cut + 1..]).is_err());
        }
    }

    /// Two frames run together (a lost newline) are refused, not read as either.
    #[test]
    fn merged_frames_are_refused(a in frame(), b in frame()) {
        let mut line = line_of(&a);
        line.extend(line_of(&b));
        prop_assert!(decode(&line).is_err());
    }

    #[test]
    fn decode_then_encode_is_identity(bytes in prop::collection::vec(any::<u8>(), 0..120)) {
        if let Ok(f) = decode(&bytes) {
            prop_assert_eq!(line_of(&f), bytes);
        }
    }
}

/// Exhaustive for one frame of each type: every position, every other byte value.
#[test]
fn single_byte_corruption_exhaustive() {
    let frames = [
        WireFrame::new(
            17,
            Message::Motors {
                robot: 0,
                left: 120,
                right: -80,
            },
        ),
        WireFrame::new(0, Message::StopAll),
        WireFrame::new(
            5,
            Message::Led {
                robot: 1,
                r: 255,
                g: 0,
                b: 0,
            },
        ),
        WireFrame::new(3, Message::Ping),
        WireFrame::new(42, Message::Tick { dt_us: 50_000 }),
        WireFrame::new(
            7,
            Message::Place {
                robot: 0,
                x_um: 125_000,
                y_um: -725_000,
                heading_urad: -3_141_593,
            },
        ),
        WireFrame::new(42, Message::Ack),
        WireFrame::new(
            3,
            Message::Pong {
                uptime_ms: 52_113,
                radio_group: 42,
                radio_band: 76,
            },
        ),
        WireFrame::new(
            42,
            Message::Telemetry(Telemetry {
                robot: 0,
                robots: 3,
                x_um: 1_250_000,
                y_um: -340_500,
                heading_urad: 1_570_796,
                time_us: 12_500_000,
            }),
        ),
        WireFrame::new(
            0,
            Message::Error {
                code: ErrorCode::BAD_FRAME,
            },
        ),
    ];
    let mut tried = 0;
    for f in frames {
        let line = line_of(&f);
        for i in 0..line.len() {
            for x in 1..=255u8 {
                let mut bad = line.clone();
                bad[i] ^= x;
                assert!(decode(&bad).is_err(), "{:?}", String::from_utf8_lossy(&bad));
                tried += 1;
            }
        }
    }
    assert!(tried > 30_000, "{tried}");
}

#[test]
fn oversized_lines_are_refused() {
    let long = vec![b'1'; MAX_FRAME];
    assert_eq!(decode(&long), Err(DecodeError::TooLong));
    let mut r = LineReader::new();
    let mut got = Vec::new();
    let mut stream = b"$1,P".to_vec();
    stream.extend(std::iter::repeat_n(b'0', 1000));
    stream.push(b'\n');
    stream.extend_from_slice(&WireFrame::new(2, Message::Ping).encode());
    r.feed(&stream, |x| got.push(x));
    assert_eq!(
        got,
        vec![
            Err(DecodeError::TooLong),
            Ok(WireFrame::new(2, Message::Ping))
        ]
    );
}

/// 10,000 random byte frames of three kinds: no panic, and acceptance no more often than the
/// checksum allows (raw noise: never; checksum-shaped noise: about 1 in 65,536 at most).
#[test]
fn random_garbage_never_panics_and_rarely_decodes() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0xA11);
    let alphabet = b"0123456789,-MSLPTARDEZ";
    let mut accepted = 0;
    let mut reader = LineReader::new();
    for k in 0..10_000 {
        let len = rng.random_range(0..130);
        let line: Vec<u8> = match k % 3 {
            0 => (0..len).map(|_| rng.random()).collect(),
            1 => {
                // '$' + body-alphabet noise + a random CRC: right shape, wrong content.
                let mut l = vec![b'$'];
                l.extend((0..len % 60).map(|_| alphabet[rng.random_range(0..alphabet.len())]));
                l.extend(format!("*{:04X}", rng.random::<u16>()).bytes());
                l
            }
            _ => {
                // A real body with a correct CRC but random fields (syntax must refuse most).
                let body: Vec<u8> = (0..len % 40)
                    .map(|_| alphabet[rng.random_range(0..alphabet.len())])
                    .collect();
                let mut l = vec![b'$'];
                l.extend(&body);
                l.extend(format!("*{:04X}", crc16(&body)).bytes());
                l
            }
        };
        let r = decode(&line);
        if k % 3 != 2 && r.is_ok() {
            accepted += 1;
        }
        if let Ok(f) = r {
            // Whatever decodes must be canonical: it encodes back to the same bytes.
            assert_eq!(line_of(&f), line);
        }
        reader.feed(&line, |_| {});
        reader.feed(b"\n", |_| {});
    }
    // Expected well under 1 for 6,667 checksum-guarded lines; 2 would be a 1-in-10^4 event.
    assert!(accepted <= 1, "{accepted} random lines passed the checksum");
}
