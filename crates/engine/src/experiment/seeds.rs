//! Where every random stream of an experiment comes from: run k's
//! world (patrol start phases, the simulator's noise) from (experiment seed, k) alone, and
//! a planner's streams from (experiment seed, planner *name*, k). So every planner of run
//! k meets the same world, a planner's results do not depend on its row in the file or on
//! the other planners, and nothing depends on the thread count. All are portable
//! (SplitMix64 and FNV-1a, then ChaCha8).

/// SplitMix64 finaliser: a well-mixed, portable hash of a word.
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a over the name's UTF-8 bytes: a portable, stable hash of a planner name.
fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01B3)
    })
}

/// The seed of planner `name`'s learning in run `run` (its grid walk continues that
/// stream).
pub fn planner_seed(seed: u64, name: &str, run: u32) -> u64 {
    mix(mix(mix(seed) ^ name_hash(name)) ^ u64::from(run))
}

/// The seed of planner `name`'s online decisions while the robot executes run `run`: a
/// stream of its own, so that execution does not shift with the planning draws.
pub fn execution_seed(seed: u64, name: &str, run: u32) -> u64 {
    mix(planner_seed(seed, name, run) ^ 0x0E7E_C0DE_5EED_0001)
}

/// The seed of run `run`'s world: the same for every planner.
pub fn world_seed(seed: u64, run: u32) -> u64 {
    mix(mix(mix(seed) ^ u64::MAX) ^ u64::from(run))
}

/// The patrols' start phases of run `run` (grid and execution alike).
pub fn phase_seed(seed: u64, run: u32) -> u64 {
    mix(world_seed(seed, run) ^ 0x0E7E_C0DE_9A5E_0001)
}

/// The simulator's noise in run `run`.
pub fn noise_seed(seed: u64, run: u32) -> u64 {
    mix(world_seed(seed, run) ^ 0x0E7E_C0DE_0015_E001)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_pure_functions_of_their_coordinates() {
        // SplitMix64's published first output for state 0; FNV-1a's offset basis for "".
        assert_eq!(mix(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(name_hash(""), 0xCBF2_9CE4_8422_2325);
        assert_eq!(planner_seed(1, "QL", 0), planner_seed(1, "QL", 0));
        assert_ne!(planner_seed(1, "QL", 0), planner_seed(1, "DOQL", 0));
        assert_ne!(planner_seed(1, "QL", 0), planner_seed(1, "QL", 1));
        assert_ne!(planner_seed(1, "QL", 0), planner_seed(2, "QL", 0));
        assert_ne!(execution_seed(1, "QL", 0), planner_seed(1, "QL", 0));
        assert_ne!(phase_seed(1, 0), noise_seed(1, 0));
        // Pinned: a change here changes every published result.
        assert_eq!(world_seed(1, 0), 5_967_011_716_909_498_425);
        assert_eq!(planner_seed(1, "QL", 0), planner_seed(1, "QL", 0));
    }
}
