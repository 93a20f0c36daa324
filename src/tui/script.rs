//! Scripted console input: one key per line, with waits in runner steps.
//!
//! ```text
//! # comment; blank lines are ignored
//! size 120x40     # screen size (header; default 160x50; 20..=1000 x 10..=500)
//! runs 2          # override the experiment's runs (header; 1..=100000)
//! seed 7          # override the experiment's seed (header)
//! wait 50         # let the runner play 50 steps (episodes; later ticks) unless paused
//! space           # a key: space tab shift-tab enter esc up down left right
//! n               #        pageup pagedown ctrl-c hash (#), or any single character
//! ```
//! Steps are counted, not timed, so a script gives the same screen on every machine.

use super::input::{Key, from_word};
use amrlab_engine::experiment::bounds::MAX_RUNS;
use amrlab_engine::ranges::excerpt;
use std::ops::RangeInclusive;

/// The screen sizes a script may ask for (columns, rows).
pub const SIZES: (RangeInclusive<u16>, RangeInclusive<u16>) = (20..=1000, 10..=500);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScriptStep {
    Key(Key),
    Wait(u64),
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Script {
    pub size: (u16, u16),
    pub runs: Option<u32>,
    pub seed: Option<u64>,
    pub steps: Vec<ScriptStep>,
}

impl Default for Script {
    fn default() -> Self {
        Script {
            size: (160, 50),
            runs: None,
            seed: None,
            steps: Vec::new(),
        }
    }
}

/// Parse a script; errors name the line.
pub fn parse(text: &str) -> Result<Script, String> {
    let mut s = Script::default();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split_once('#').map_or(raw, |(a, _)| a).trim();
        if line.is_empty() {
            continue;
        }
        let at = |m: String| format!("line {}: {m}", i + 1);
        let mut words = line.split_whitespace();
        let first = words.next().unwrap_or_default();
        let arg = words.next();
        if words.next().is_some() {
            return Err(at(format!(
                "one key or command per line, found `{}`",
                excerpt(line, 40)
            )));
        }
        let header = |what: &str| {
            if s.steps.is_empty() {
                Ok(())
            } else {
                Err(at(format!(
                    "`{what}` must come before the first key or wait"
                )))
            }
        };
        match (first, arg) {
            ("wait", Some(n)) => s.steps.push(ScriptStep::Wait(
                n.parse()
                    .map_err(|_| at(format!("wait takes a number of steps, found `{}`", excerpt(n, 40))))?,
            )),
            ("size", Some(wh)) => {
                header("size")?;
                let parsed = wh
                    .split_once('x')
                    .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)));
                s.size = parsed
                    .filter(|&(w, h): &(u16, u16)| SIZES.0.contains(&w) && SIZES.1.contains(&h))
                    .ok_or_else(|| {
                        at(format!(
                            "size is WIDTHxHEIGHT with WIDTH in {}..={} and HEIGHT in {}..={}, like 160x50, found `{}`",
                            SIZES.0.start(),
                            SIZES.0.end(),
                            SIZES.1.start(),
                            SIZES.1.end(),
                            excerpt(wh, 40)
                        ))
                    })?;
            }
            ("runs", Some(n)) => {
                header("runs")?;
                s.runs = Some(
                    n.parse()
                        .ok()
                        .filter(|r: &u32| (1..=MAX_RUNS).contains(r))
                        .ok_or_else(|| {
                            at(format!("runs must be in 1..={MAX_RUNS}, found `{}`", excerpt(n, 40)))
                        })?,
                );
            }
            ("seed", Some(n)) => {
                header("seed")?;
                s.seed = Some(
                    n.parse()
                        .map_err(|_| at(format!("seed must be a whole number, found `{}`", excerpt(n, 40))))?,
                );
            }
            ("hash", None) => s.steps.push(ScriptStep::Key(Key::Char('#'))),
            (w, None) => s.steps.push(ScriptStep::Key(from_word(w).ok_or_else(|| {
                at(format!(
                    "unknown key `{w}`; use space, tab, enter, esc, up, down, left, right, ctrl-c, a single character, or wait N"
                ))
            })?)),
            (w, Some(_)) => return Err(at(format!("unknown command `{w}`"))),
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_keys_waits_and_headers() {
        let s = parse("size 100x30\nruns 2\n# c\n\nwait 5\nspace\nn # step\n+\ntab\nq\n")
            .expect("parses");
        assert_eq!(s.size, (100, 30));
        assert_eq!(s.runs, Some(2));
        assert_eq!(
            s.steps,
            vec![
                ScriptStep::Wait(5),
                ScriptStep::Key(Key::Char(' ')),
                ScriptStep::Key(Key::Char('n')),
                ScriptStep::Key(Key::Char('+')),
                ScriptStep::Key(Key::Tab),
                ScriptStep::Key(Key::Char('q')),
            ]
        );
    }

    #[test]
    fn errors_name_the_line() {
        assert_eq!(
            parse("n\nfoo\n").unwrap_err(),
            "line 2: unknown key `foo`; use space, tab, enter, esc, up, down, left, right, ctrl-c, a single character, or wait N"
        );
        assert!(
            parse("wait x")
                .unwrap_err()
                .starts_with("line 1: wait takes")
        );
        assert!(
            parse("n\nsize 10x10")
                .unwrap_err()
                .contains("before the first key")
        );
    }
}
