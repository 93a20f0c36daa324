//! amrlab's engine: Q-learning path-planning experiments for mobile robots (Low, Ong &
//! Low) without any screen. The console and the command line (the `amrlab` crate) sit on
//! top; nothing here draws or parses arguments.

mod cancel;
pub mod control;
pub mod exec;
pub mod experiment;
pub mod files;
pub mod grid;
pub mod link;
pub mod optim;
pub mod plan;
pub mod predict;
pub mod ranges;
pub mod robot;
pub mod text;
pub mod vision;

/// The portable seeded generator every run uses: identical streams on every machine.
pub type Rng = rand_chacha::ChaCha8Rng;

/// CPU time of the calling thread, in seconds. Planning time is CPU time so that parallel
/// runs on a loaded machine do not inflate each other.
pub fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes only into the timespec we pass it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// A file of the repository (maps, experiments, test data, docs) for the unit tests, which
/// cargo runs from this crate's folder, two below the repository's root.
#[cfg(test)]
pub(crate) fn repo_file(relative: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(relative)
}

/// Assert that the generated document `relative` (under the repository) is `want`; with
/// `AMRLAB_BLESS` set, write it first. `test` is the filter that reruns the check.
#[cfg(test)]
pub(crate) fn assert_generated_doc(relative: &str, want: &str, test: &str) {
    let path = repo_file(relative);
    if std::env::var_os("AMRLAB_BLESS").is_some() {
        std::fs::write(&path, want).unwrap();
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == want,
        "{relative} is out of date; run `AMRLAB_BLESS=1 cargo test --lib {test}`"
    );
}
