//! The valid range of every numeric input key, as data. Each parameters struct lists its
//! keys in a [`RangeTable`] beside its definition; the experiment loader checks the file
//! against these tables (pointing at the key, not its table) and `docs/ranges.md` is
//! generated from them, so the documented and the enforced ranges cannot drift apart.
//!
//! The bounds keep an experiment finite (time, memory) and meaningful (a probability in
//! 0..=1); they are not tuned to any experiment.

use std::fmt::Write;

/// The values a key accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyRange {
    /// The key inside its table (`control_rate_hz`).
    pub key: &'static str,
    pub min: f64,
    pub max: f64,
    /// The minimum itself is refused (`0 < value`).
    pub min_open: bool,
    /// Only whole numbers.
    pub whole: bool,
    /// 0 is accepted as a switch (off, or automatic) besides `min..=max`.
    pub zero_ok: bool,
    /// Unit or meaning, shown with the range (`Hz`, `cells per step`).
    pub unit: &'static str,
}

impl KeyRange {
    /// A real number in `min..=max`.
    pub const fn real(key: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        KeyRange {
            key,
            min,
            max,
            min_open: false,
            whole: false,
            zero_ok: false,
            unit,
        }
    }

    /// A real number in `min < value <= max`.
    pub const fn above(key: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        KeyRange {
            min_open: true,
            ..KeyRange::real(key, min, max, unit)
        }
    }

    /// A whole number in `min..=max`.
    pub const fn whole(key: &'static str, min: u64, max: u64, unit: &'static str) -> Self {
        KeyRange {
            whole: true,
            ..KeyRange::real(key, min as f64, max as f64, unit)
        }
    }

    /// The same range, with 0 accepted as well (a switch: off, automatic).
    pub const fn or_zero(self) -> Self {
        KeyRange {
            zero_ok: true,
            ..self
        }
    }

    /// Whether `v` is accepted.
    pub fn accepts(&self, v: f64) -> bool {
        if self.zero_ok && v == 0.0 {
            return true;
        }
        let low = if self.min_open {
            v > self.min
        } else {
            v >= self.min
        };
        v.is_finite() && low && v <= self.max && (!self.whole || v.fract() == 0.0)
    }

    /// The range in words: `0 < value <= 1000`, `a whole number in 1..=1000000`.
    pub fn describe(&self) -> String {
        let n = |v: f64| {
            if v == std::f64::consts::PI {
                "pi".to_string()
            } else if v.fract() == 0.0 && v.abs() < 1e15 {
                format!("{}", v as i64)
            } else {
                format!("{v}")
            }
        };
        let mut s = if self.whole {
            format!("a whole number in {}..={}", n(self.min), n(self.max))
        } else if self.min_open {
            format!("{} < value <= {}", n(self.min), n(self.max))
        } else {
            format!("{} <= value <= {}", n(self.min), n(self.max))
        };
        if self.zero_ok {
            s = format!("0 or {s}");
        }
        if !self.unit.is_empty() {
            let _ = write!(s, " ({})", self.unit);
        }
        s
    }
}

/// The ranges of one table of keys, and of the tables nested in it (`[execution.avoid]`).
#[derive(Debug, Clone, Copy)]
pub struct RangeTable {
    pub keys: &'static [KeyRange],
    pub tables: &'static [(&'static str, &'static RangeTable)],
}

impl RangeTable {
    pub const EMPTY: RangeTable = RangeTable {
        keys: &[],
        tables: &[],
    };

    /// The range of `key` in this table.
    pub fn key(&self, key: &str) -> Option<&KeyRange> {
        self.keys.iter().find(|k| k.key == key)
    }

    /// The nested table `name`.
    pub fn table(&self, name: &str) -> Option<&'static RangeTable> {
        self.tables
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
    }

    /// Every key with its dotted path below `prefix`, in table order.
    pub fn flatten(&self, prefix: &str) -> Vec<(String, KeyRange)> {
        let join = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        let mut out: Vec<(String, KeyRange)> =
            self.keys.iter().map(|k| (join(k.key), *k)).collect();
        for (name, t) in self.tables {
            out.extend(t.flatten(&join(name)));
        }
        out
    }
}

/// At most `max` characters of `s`, with an ellipsis and the length when cut: error
/// messages quote input, never all of it.
pub fn excerpt(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n <= max {
        s.to_string()
    } else {
        let head: String = s.chars().take(max).collect();
        format!("{head}... ({n} characters)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_accept_and_describe() {
        let r = KeyRange::above("rate", 0.0, 1000.0, "Hz");
        assert!(r.accepts(20.0) && r.accepts(1000.0));
        assert!(!r.accepts(0.0) && !r.accepts(1e12) && !r.accepts(f64::NAN));
        assert!(!r.accepts(f64::INFINITY));
        assert_eq!(r.describe(), "0 < value <= 1000 (Hz)");
        let w = KeyRange::whole("n", 1, 10, "");
        assert!(w.accepts(3.0) && !w.accepts(3.5) && !w.accepts(0.0));
        assert_eq!(w.describe(), "a whole number in 1..=10");
        let z = KeyRange::real("pacing", 0.01, 100.0, "x real time").or_zero();
        assert!(z.accepts(0.0) && z.accepts(1.0) && !z.accepts(1e-9) && !z.accepts(-1.0));
        assert_eq!(z.describe(), "0 or 0.01 <= value <= 100 (x real time)");
    }

    #[test]
    fn excerpts_are_short() {
        assert_eq!(excerpt("abc", 5), "abc");
        assert_eq!(excerpt("abcdef", 3), "abc... (6 characters)");
    }

    #[test]
    fn tables_nest() {
        const INNER: RangeTable = RangeTable {
            keys: &[KeyRange::real("b", 0.0, 1.0, "")],
            tables: &[],
        };
        const OUTER: RangeTable = RangeTable {
            keys: &[KeyRange::real("a", 0.0, 1.0, "")],
            tables: &[("in", &INNER)],
        };
        let keys: Vec<String> = OUTER.flatten("x").into_iter().map(|(k, _)| k).collect();
        assert_eq!(keys, ["x.a", "x.in.b"]);
        assert!(OUTER.table("in").is_some_and(|t| t.key("b").is_some()));
    }
}
