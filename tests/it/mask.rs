//! Results files with their timing values masked: CPU and wall timings (the keys and
//! columns whose name contains `time`) differ between any two runs, and so does the
//! command line that made them (`command_line`); everything else must not. The masked text keeps the files' layout, so comparing it compares every other
//! byte.

// Each test binary that includes this module uses a part of it.

use std::path::Path;

/// A pretty-printed JSON results file with the value of every key containing `time`
/// replaced by `T` (a whole nested object or array under such a key included), line by
/// line, so the text keeps the file's own key order and layout.
pub fn json(text: &str) -> String {
    serde_json::from_str::<serde_json::Value>(text).expect("results.json parses");
    let mut out: Vec<String> = Vec::new();
    // The indent of a timed key whose object or array is being skipped.
    let mut skipping: Option<usize> = None;
    for line in text.lines() {
        let t = line.trim_start();
        let indent = line.len() - t.len();
        if let Some(at) = skipping {
            if indent == at && (t.starts_with('}') || t.starts_with(']')) {
                skipping = None;
                let last = out.last_mut().expect("the key line came first");
                if t.ends_with(',') {
                    last.push(',');
                }
            }
            continue;
        }
        let timed = t
            .strip_prefix('"')
            .and_then(|k| k.split_once("\": "))
            .filter(|(key, _)| key.contains("time") || *key == "command_line");
        match timed {
            Some((key, value)) => {
                let value = value.trim_end();
                if value == "{" || value == "[" {
                    skipping = Some(indent);
                    out.push(format!("{}\"{key}\": T", " ".repeat(indent)));
                } else {
                    let comma = if value.ends_with(',') { "," } else { "" };
                    out.push(format!("{}\"{key}\": T{comma}", " ".repeat(indent)));
                }
            }
            None => out.push(line.to_string()),
        }
    }
    out.join("\n")
}

/// A CSV results file with the cells of every column whose header contains `time`
/// replaced by `T`, written back in the same CSV dialect.
pub fn csv(text: &str) -> String {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut timed: Vec<bool> = Vec::new();
    for (i, row) in r.records().enumerate() {
        let row = row.expect("results.csv parses");
        if i == 0 {
            timed = row.iter().map(|h| h.contains("time")).collect();
        }
        let cells: Vec<&str> = row
            .iter()
            .enumerate()
            .map(|(k, c)| {
                if i > 0 && timed.get(k) == Some(&true) {
                    "T"
                } else {
                    c
                }
            })
            .collect();
        w.write_record(&cells).unwrap();
    }
    String::from_utf8(w.into_inner().unwrap()).unwrap()
}

/// Every file under `dir` whose name starts with `results.`: (path relative to `dir`,
/// the file), sorted by path.
fn results_files(dir: &Path) -> Vec<(String, std::path::PathBuf)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("results."))
            {
                out.push((p.strip_prefix(dir).unwrap().display().to_string(), p));
            }
        }
    }
    out.sort();
    out
}

/// Every results file under `dir` (relative path, masked text), sorted by path.
pub fn results_under(dir: &Path) -> Vec<(String, String)> {
    results_files(dir)
        .into_iter()
        .map(|(rel, p)| {
            let text = std::fs::read_to_string(&p).unwrap();
            let masked = if rel.ends_with(".json") {
                json(&text)
            } else {
                csv(&text)
            };
            (rel, masked)
        })
        .collect()
}

/// The bytes of every results file under `dir` (not the run log), sorted by path, with
/// only the command line that made them masked.
pub fn raw_results_under(dir: &Path) -> Vec<(String, Vec<u8>)> {
    results_files(dir)
        .into_iter()
        .map(|(rel, p)| {
            let text = std::fs::read_to_string(&p).unwrap();
            let mut out: Vec<String> = Vec::new();
            let mut skipping = false;
            for line in text.lines() {
                if skipping {
                    skipping = !line.trim_start().starts_with(']');
                    continue;
                }
                if line.trim_start().starts_with("\"command_line\": [") {
                    skipping = !line.trim_end().ends_with("],");
                    out.push("\"command_line\": C".into());
                    continue;
                }
                out.push(line.to_string());
            }
            (rel, out.join("\n").into_bytes())
        })
        .collect()
}

/// Assert two sets of (path, masked text) are equal, showing the first line that differs.
pub fn assert_same(have: &[(String, String)], want: &[(String, String)], context: &str) {
    let names = |v: &[(String, String)]| v.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(have), names(want), "{context}: files");
    for ((path, a), (_, b)) in have.iter().zip(want) {
        if let Some((i, (x, y))) = a
            .lines()
            .zip(b.lines())
            .enumerate()
            .find(|(_, (x, y))| x != y)
        {
            panic!("{context}: {path} line {}: `{x}` vs `{y}`", i + 1);
        }
        assert_eq!(
            a.lines().count(),
            b.lines().count(),
            "{context}: {path} length"
        );
    }
}
