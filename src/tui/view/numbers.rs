//! How the console writes numbers: fixed decimals, `mean±std`, seconds in the unit that
//! reads best, `n/a` for what was not measured (never 0).

use amrlab_engine::experiment::metrics::Stat;
use amrlab_engine::text::fixed;

/// `mean±std` with fixed decimals; the mean alone for one run; `n/a` unmeasured.
pub fn pm(s: &Stat, decimals: usize) -> String {
    match (s.mean.is_finite(), s.std.is_finite()) {
        (false, _) => "n/a".into(),
        (true, false) => fixed(s.mean, decimals),
        (true, true) => format!("{}±{}", fixed(s.mean, decimals), fixed(s.std, decimals)),
    }
}

/// Seconds in the unit that reads best (s, ms, µs), three significant digits.
pub fn seconds(v: f64) -> String {
    let (scale, unit) = time_unit(v);
    format!("{} {unit}", three(v * scale))
}

/// `mean±std` of seconds, both in the mean's unit: `12.3±1.10 ms`.
pub fn pm_seconds(s: &Stat) -> String {
    if !s.mean.is_finite() {
        return "n/a".into();
    }
    let (scale, unit) = time_unit(s.mean);
    if s.std.is_finite() {
        format!("{}±{} {unit}", three(s.mean * scale), three(s.std * scale))
    } else {
        format!("{} {unit}", three(s.mean * scale))
    }
}

/// The mean alone, with fixed decimals; `n/a` unmeasured.
pub fn mean(s: &Stat, decimals: usize) -> String {
    fixed(s.mean, decimals)
}

/// The mean of seconds alone: `12.3 ms`.
pub fn mean_seconds(s: &Stat) -> String {
    if s.mean.is_finite() {
        seconds(s.mean)
    } else {
        "n/a".into()
    }
}

fn time_unit(v: f64) -> (f64, &'static str) {
    match v.abs() {
        a if a >= 1.0 || a == 0.0 => (1.0, "s"),
        a if a >= 1e-3 => (1e3, "ms"),
        _ => (1e6, "µs"),
    }
}

/// Three significant digits, no exponent (values are 0.001 .. 999 after the unit).
fn three(v: f64) -> String {
    let a = v.abs();
    let d = if a >= 100.0 {
        0
    } else if a >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.d$}")
}

pub fn pct(v: f64) -> String {
    fixed(v, 1)
}

/// A rate or plain value with two decimals; `n/a` unmeasured.
pub fn pct2(v: f64) -> String {
    fixed(v, 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readable_seconds() {
        assert_eq!(seconds(0.0401), "40.1 ms");
        assert_eq!(seconds(0.000198), "198 µs");
        assert_eq!(seconds(2.5), "2.50 s");
        let s = Stat::of([0.040, 0.042]);
        assert_eq!(pm_seconds(&s), "41.0±1.41 ms");
        assert_eq!(pm(&Stat::of([674.0]), 0), "674");
        assert_eq!(pm(&Stat::of([]), 2), "n/a");
    }
}
