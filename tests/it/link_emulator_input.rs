//! The emulator's input path takes 10,000 random byte frames without panicking and
//! answers each refused frame with an error, never a command.

use crate::link_support;

use amrlab_engine::link::{Emulator, EmulatorOptions};
use link_support::{PointWorld, link_path};
use rand::{RngExt, SeedableRng};

#[test]
fn ten_thousand_random_frames() {
    let world = PointWorld::new(3);
    let log = world.log.clone();
    let emu_link = link_path("input");
    let mut emu = Emulator::start(EmulatorOptions::new(&emu_link), Box::new(world)).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let alphabet = b"$*0123456789ABCDEF,-MSLPTZ";
    for k in 0..10_000 {
        let len = rng.random_range(0..130);
        let line: Vec<u8> = if k % 2 == 0 {
            (0..len).map(|_| rng.random()).collect()
        } else {
            (0..len)
                .map(|_| alphabet[rng.random_range(0..alphabet.len())])
                .collect()
        };
        emu.on_raw_line(&line).unwrap();
    }
    let commands_after_start = log.lock().unwrap().len() - 1;
    assert_eq!(commands_after_start, 0, "garbage moved a robot");
    drop(emu);
    assert!(!emu_link.exists(), "the link is removed with the emulator");
}
