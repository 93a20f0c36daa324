//! Text from user files made safe to print. An experiment's `name`, a map's header or a
//! path can hold control characters (ESC sequences that move the cursor, retitle the
//! window or hide what follows); a message, a table or a screen that prints them raw hands
//! the terminal to whoever wrote the file. Every string read from input goes through
//! [`printable`] before it reaches a terminal.

use std::borrow::Cow;
use std::fmt;

/// `s` with every control character (C0, DEL, C1; newline and tab included) written as a
/// visible escape: `\n`, `\t`, `\r`, `\e` for ESC, `\u{..}` for the rest. Printable text,
/// non-ASCII letters included, comes back borrowed and unchanged.
///
/// ```
/// use amrlab_engine::text::printable;
/// assert_eq!(printable("QL run 3"), "QL run 3");
/// assert_eq!(printable("x\u{1b}]0;owned\u{7}"), "x\\e]0;owned\\u{7}");
/// assert_eq!(printable("Zürich"), "Zürich");
/// ```
pub fn printable(s: &str) -> Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            '\u{1b}' => out.push_str("\\e"),
            c if c.is_control() => out.push_str(&format!("\\u{{{:x}}}", u32::from(c))),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// [`printable`] as a `Display` wrapper, for `format!("{}", Printable(&name))`.
#[derive(Debug, Clone, Copy)]
pub struct Printable<'a>(pub &'a str);

impl fmt::Display for Printable<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&printable(self.0))
    }
}

/// [`printable`] keeping line breaks: for multi-line messages (an error with its excerpt)
/// whose lines are ours, but whose content may be the user's.
pub fn printable_lines(s: &str) -> String {
    s.split('\n')
        .map(|line| printable(line).into_owned())
        .collect::<Vec<_>>()
        .join("\n")
}

/// `v` with `decimals` fixed decimals; `n/a` for a value no run measured. A negative value
/// that rounds to zero is written as zero (no `-0.00`).
///
/// ```
/// use amrlab_engine::text::fixed;
/// assert_eq!(fixed(-0.004, 2), "0.00");
/// assert_eq!(fixed(-0.006, 2), "-0.01");
/// assert_eq!(fixed(f64::NAN, 1), "n/a");
/// ```
pub fn fixed(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_control_character_is_escaped_and_nothing_else() {
        for c in (0u32..0x20).chain(0x7f..0xa0).filter_map(char::from_u32) {
            let s = format!("a{c}b");
            let p = printable(&s);
            assert!(!p.chars().any(char::is_control), "{c:?} -> {p:?}");
            assert!(p.starts_with('a') && p.ends_with('b'));
        }
        assert!(matches!(printable("plain ÷ text"), Cow::Borrowed(_)));
        assert_eq!(printable_lines("a\u{1b}[2J\nb"), "a\\e[2J\nb");
        assert_eq!(Printable("\u{9b}31m").to_string(), "\\u{9b}31m");
    }
}
