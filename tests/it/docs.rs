//! The docs hold what the code does: every path and name docs/architecture.md gives
//! exists, its layer table matches the engine's imports, and no file of the repository
//! cites a document or tracker that a clone does not contain.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

const ENGINE_SRC: &str = "crates/engine/src";

fn architecture() -> String {
    fs::read_to_string(root().join("docs/architecture.md")).expect("docs/architecture.md")
}

/// Every `code span` of a Markdown text.
fn code_spans(md: &str) -> Vec<&str> {
    md.split('`').skip(1).step_by(2).collect()
}

/// Every file under `dir` (recursively), skipping build output, git's files and hidden
/// folders other than `.ci`.
fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if name == "target" || name == "results" || name == ".git" {
            continue;
        }
        if path.is_dir() {
            if !name.starts_with('.') || name == ".ci" {
                files_under(&path, out);
            }
        } else {
            out.push(path);
        }
    }
}

fn rust_sources(dir: &Path) -> Vec<PathBuf> {
    let mut all = Vec::new();
    files_under(dir, &mut all);
    all.retain(|p| p.extension().is_some_and(|e| e == "rs"));
    all
}

#[test]
fn every_path_and_name_in_the_architecture_exists() {
    let md = architecture();
    let mut code = String::new();
    for dir in ["crates", "src", "tests", "benches", "examples"] {
        for f in rust_sources(&root().join(dir)) {
            code.push_str(&fs::read_to_string(f).unwrap_or_default());
        }
    }
    let mut missing = Vec::new();
    let (mut paths, mut names) = (0, 0);
    for span in code_spans(&md) {
        if span.contains(' ') || span.contains("NAME") {
            continue;
        }
        let is_path =
            span.contains('/') || [".rs", ".md", ".toml"].iter().any(|e| span.ends_with(e));
        if is_path {
            paths += 1;
            let found = root().join(span).exists() || root().join(ENGINE_SRC).join(span).exists();
            if !found {
                missing.push(format!("path `{span}`"));
            }
            continue;
        }
        // A Rust name (`Registry::builtin`, `METRICS`, `LocalController`): its last
        // segment is defined or used somewhere in the code.
        let ident = span.trim_end_matches("()");
        let rusty = ident
            .split("::")
            .all(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'));
        if rusty && ident.chars().any(|c| c.is_ascii_uppercase()) {
            names += 1;
            let last = ident.rsplit("::").next().unwrap();
            if !code.contains(last) {
                missing.push(format!("name `{span}`"));
            }
        }
    }
    assert!(
        paths > 30 && names > 15,
        "too few references read: {paths} paths, {names} names"
    );
    assert!(
        missing.is_empty(),
        "docs/architecture.md names what does not exist: {missing:?}"
    );
}

/// The layer table of docs/architecture.md: engine module -> layer.
fn layers() -> BTreeMap<String, usize> {
    let md = architecture();
    let mut out = BTreeMap::new();
    let section = md
        .split("## Layering rules")
        .nth(1)
        .expect("a Layering rules section");
    for line in section.lines().take_while(|l| !l.starts_with("## ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let Some(Ok(layer)) = cells.get(1).map(|c| c.parse::<usize>()) else {
            continue;
        };
        for m in code_spans(cells[2]) {
            out.insert(m.to_string(), layer);
        }
    }
    out
}

/// The engine modules a source text imports through `crate::`.
fn crate_imports(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (at, _) in text.match_indices("crate::") {
        let rest = &text[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = &group[..group.find('}').unwrap_or(group.len())];
            out.extend(group.split(',').map(|p| head(p.trim())));
        } else {
            out.push(head(rest));
        }
    }
    out
}

fn head(path: &str) -> String {
    path.chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect()
}

#[test]
fn the_engine_imports_only_lower_layers() {
    let layers = layers();
    let engine = root().join(ENGINE_SRC);
    let mut modules = Vec::new();
    for e in fs::read_dir(&engine).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let name = name.trim_end_matches(".rs").to_string();
        if name != "lib" {
            modules.push((name, e.path()));
        }
    }
    let mut wrong = Vec::new();
    for (m, path) in &modules {
        let Some(&own) = layers.get(m) else {
            wrong.push(format!("`{m}` is in no layer of docs/architecture.md"));
            continue;
        };
        let files = if path.is_dir() {
            rust_sources(path)
        } else {
            vec![path.clone()]
        };
        for f in files {
            let text = fs::read_to_string(&f).unwrap();
            for dep in crate_imports(&text) {
                // Items of the crate root (`crate::Rng`) belong to no layer.
                let theirs = layers.get(&dep).copied();
                if let Some(theirs) = theirs.filter(|&l| dep != *m && l >= own) {
                    let f = f.strip_prefix(root()).unwrap().display();
                    wrong.push(format!(
                        "{f}: `{m}` (layer {own}) imports `{dep}` (layer {theirs})"
                    ));
                }
            }
        }
    }
    assert!(modules.len() >= 13, "engine modules: {modules:?}");
    assert!(wrong.is_empty(), "layering broken:\n{}", wrong.join("\n"));
}

#[test]
fn the_console_and_the_figures_stay_apart_and_the_engine_draws_nothing() {
    for (dir, other) in [("src/tui", "crate::plot"), ("src/plot", "crate::tui")] {
        for f in rust_sources(&root().join(dir)) {
            let text = fs::read_to_string(&f).unwrap();
            assert!(!text.contains(other), "{} uses {other}", f.display());
        }
    }
    let manifest = fs::read_to_string(root().join("crates/engine/Cargo.toml")).unwrap();
    for dep in ["ratatui", "crossterm", "clap", "plotters"] {
        assert!(
            !manifest.lines().any(|l| l.trim_start().starts_with(dep)),
            "the engine depends on {dep}"
        );
    }
}

/// Where `text` names an issue by number: "issue" or "issues", a space, an optional `#`, a digit.
fn issue_number(text: &str) -> Option<usize> {
    let lower = text.to_ascii_lowercase();
    lower.match_indices("issue").map(|(at, _)| at).find(|&at| {
        let after = &lower[at + "issue".len()..];
        let after = after.strip_prefix('s').unwrap_or(after);
        let Some(after) = after.strip_prefix(' ') else {
            return false;
        };
        let after = after.strip_prefix('#').unwrap_or(after);
        after.starts_with(|c: char| c.is_ascii_digit())
    })
}

#[test]
fn no_file_cites_a_document_or_tracker_outside_the_repository() {
    // Spelt in pieces, so that this file does not cite them itself.
    let outside = [
        concat!("DESIGN", ".md"),
        concat!("ALGORITHMS", ".md"),
        concat!("STYLE", ".md"),
        concat!("shared", "/"),
    ];
    let mut all = Vec::new();
    files_under(root(), &mut all);
    let mut found = Vec::new();
    let mut read = 0;
    for f in &all {
        let rel = f.strip_prefix(root()).unwrap();
        // The changelog's history lines may name the issue a change came from.
        if rel == Path::new("CHANGELOG.md") {
            continue;
        }
        let Ok(text) = fs::read_to_string(f) else {
            continue; // not text
        };
        read += 1;
        for (n, line) in text.lines().enumerate() {
            let hit = outside
                .iter()
                .find(|o| line.contains(*o))
                .map(|o| o.to_string());
            let hit =
                hit.or_else(|| issue_number(line).map(|at| line[at..].chars().take(12).collect()));
            if let Some(hit) = hit {
                found.push(format!("{}:{}: {hit}", rel.display(), n + 1));
            }
        }
    }
    assert!(read > 300, "only {read} text files read");
    assert!(
        found.is_empty(),
        "citations outside the repository:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_issue_matcher_finds_numbers_only() {
    // Built at run time, so that this file does not match itself.
    let (one, many) = (
        format!("fixed in Issue {} of it", 12),
        format!("issues #{} and 10", 9),
    );
    assert!(issue_number(&one).is_some());
    assert!(issue_number(&many).is_some());
    assert!(issue_number("an issue with dead ends").is_none());
    assert!(issue_number("issues").is_none());
}
