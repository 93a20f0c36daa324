//! Host <-> relay line frames over USB serial, as specified in `docs/protocol.md`.
//!
//! A frame is one ASCII line `$SEQ,TYPE[,ARG]...*CRC\n`: `SEQ` a decimal `u16`, `TYPE` one
//! capital letter, `ARG`s canonical decimal integers, `CRC` four upper-case hex digits of the
//! CRC-16/CCITT-FALSE of the bytes between `$` and `*`. A frame is at most [`MAX_FRAME`]
//! bytes. Encoding writes into a fixed buffer and decoding reads the line in place: neither
//! allocates.
//!
//! The decoder accepts only the canonical form the encoder writes (no leading zeros, no
//! `-0`, no spaces, exact argument count), checks the CRC before it parses, and rejects:
//! - every frame with one byte changed (a CRC-16 catches every error burst of up to 16 bits;
//!   a changed CRC digit no longer matches; a changed `$`, `*` or newline breaks the syntax),
//! - every truncated frame (the `*CRC` tail is missing or wrong),
//! - every line longer than [`MAX_FRAME`],
//!
//! and accepts random garbage with probability at most 2^-16 per line (the CRC's width).

mod codec;
mod lines;
mod message;

pub use codec::{DecodeError, Encoded, WireFrame, decode};
pub use lines::LineReader;
pub use message::{
    CarIdentity, ErrorCode, Heartbeat, Message, Rgb, Telemetry, markers_crc, pose_of, quantise_pose,
};

/// Longest frame on the wire, counting the leading `$` and the final `\n`.
pub const MAX_FRAME: usize = 96;
/// Longest line the decoder takes: a frame without its `\n`.
pub const MAX_LINE: usize = MAX_FRAME - 1;
/// Wheel command limit, the Tiny:bit's PWM range.
pub const MOTOR_MAX: i16 = 255;
/// Highest radio band: the micro:bit radio tunes 2400 + band MHz, band 0..=83.
pub const MAX_RADIO_BAND: u8 = 83;
/// Headings travel in micro-radians, normalised to -pi..=pi.
pub const HEADING_MAX_URAD: i32 = 3_141_593;

/// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor).
/// Check value: `crc16(b"123456789") == 0x29B1`.
pub const fn crc16(data: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    let mut i = 0;
    while i < data.len() {
        crc ^= (data[i] as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
            bit += 1;
        }
        i += 1;
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_check_value() {
        assert_eq!(crc16(b"123456789"), 0x29B1);
    }
}
