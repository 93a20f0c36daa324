//! Where the console's `s` saves: `<root>/<name>-<seed>/`, the experiment's name reduced
//! to a plain file name (so `name = "../../x"` or an absolute name stays inside the root),
//! and the results files written together.

use amrlab_engine::experiment::report;
use amrlab_engine::experiment::results::Results;
use std::path::{Path, PathBuf};

/// Longest folder name kept from an experiment name.
const MAX_NAME: usize = 64;

/// `name` as one safe path component: letters, digits, `.`, `_` and `-` kept, any other
/// character `_`, no leading dot (no `..`, no hidden folder), at most 64 characters.
pub fn safe_name(name: &str) -> String {
    let kept: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .take(MAX_NAME)
        .collect();
    let kept = kept.trim_start_matches('.');
    if kept.is_empty() {
        "experiment".into()
    } else {
        kept.to_string()
    }
}

/// The folder `s` writes the results of experiment `name` with `seed` to.
pub fn save_dir(root: &Path, name: &str, seed: u64) -> PathBuf {
    root.join(format!("{}-{seed}", safe_name(name)))
}

/// Write the results files of `results` into `dir`, together
/// ([`report::write_results_dir`]).
pub fn save(dir: &Path, results: &Results) -> std::io::Result<Vec<PathBuf>> {
    report::write_results_dir(dir, results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_cannot_leave_the_root() {
        let root = Path::new("results");
        for (name, want) in [
            ("paper-static", "results/paper-static-1"),
            ("../../x", "results/_.._x-1"),
            ("/etc/passwd", "results/_etc_passwd-1"),
            ("..", "results/experiment-1"),
            ("", "results/experiment-1"),
            ("a b/c\\d", "results/a_b_c_d-1"),
        ] {
            let dir = save_dir(root, name, 1);
            assert_eq!(dir, Path::new(want), "{name}");
            assert_eq!(dir.parent(), Some(root), "{name}");
        }
        assert_eq!(safe_name(&"x".repeat(500)).len(), MAX_NAME);
    }
}
