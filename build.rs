//! The git commit amrlab is built from, for the results' provenance: read from `.git`
//! (a checkout's folder, or a worktree's `gitdir:` file) without running git, and read
//! again only when HEAD or the branch it names moves. Not built from git: no commit.

use std::fs;
use std::path::{Path, PathBuf};

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let commit = git_dir(&root.join(".git")).and_then(|d| head_commit(&d));
    if let Some(c) = commit {
        println!("cargo:rustc-env=AMRLAB_SOURCE_COMMIT={c}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}

/// Build again when `p` changes (a path that does not exist would rebuild every time).
fn watch(p: &Path) {
    if p.exists() {
        println!("cargo:rerun-if-changed={}", p.display());
    }
}

/// The git folder: `.git` itself, or where a worktree's `.git` file points.
fn git_dir(dot_git: &Path) -> Option<PathBuf> {
    if dot_git.is_dir() {
        return Some(dot_git.to_path_buf());
    }
    let text = fs::read_to_string(dot_git).ok()?;
    let dir = PathBuf::from(text.strip_prefix("gitdir:")?.trim());
    let dir = if dir.is_absolute() {
        dir
    } else {
        dot_git.parent()?.join(dir)
    };
    watch(dot_git);
    Some(dir)
}

fn is_hash(s: &str) -> bool {
    s.len() == 40 && s.bytes().all(|b| b.is_ascii_hexdigit())
}

/// The commit HEAD names, through its branch (loose or packed).
fn head_commit(dir: &Path) -> Option<String> {
    let head = dir.join("HEAD");
    watch(&head);
    let text = fs::read_to_string(&head).ok()?;
    let text = text.trim();
    let Some(name) = text.strip_prefix("ref:").map(str::trim) else {
        return is_hash(text).then(|| text.to_string());
    };
    // A worktree's branches live in the main repository's folder.
    let common = fs::read_to_string(dir.join("commondir"))
        .ok()
        .map(|c| dir.join(c.trim()))
        .unwrap_or_else(|| dir.to_path_buf());
    for base in [dir, common.as_path()] {
        let loose = base.join(name);
        watch(&loose);
        if let Ok(hash) = fs::read_to_string(&loose) {
            let hash = hash.trim();
            if is_hash(hash) {
                return Some(hash.to_string());
            }
        }
    }
    let packed = common.join("packed-refs");
    watch(&packed);
    fs::read_to_string(&packed).ok()?.lines().find_map(|l| {
        let (hash, r) = l.split_once(' ')?;
        (r == name && is_hash(hash)).then(|| hash.to_string())
    })
}
