//! Each planner against the reference, metric by metric: Welch's t-test and the
//! Mann-Whitney U test (two-sided p-values), and two effect sizes, Cohen's d and Cliff's
//! delta. The samples are the runs a metric's summary is over (a rate's runs as 0 and 1).
//!
//! The tests follow SciPy's `ttest_ind(x, y, equal_var=False)` and `mannwhitneyu(x, y)`
//! (the exact distribution of U when a sample has at most 8 values and no value is tied,
//! else the normal approximation with the tie correction and the continuity correction),
//! `x` the planner's values and `y` the reference's, so a positive t, d or delta says the
//! planner's values are larger. A value that is not defined (too few runs, no spread) is
//! `None`, `null` in JSON.

use super::metric::{Fold, Level, Metric, Metrics};
use super::summary::sample;
use crate::experiment::record::RunRecord;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// One planner against the reference on one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The metric's level and summary key (`path_length`, `success_rate`): in JSON the
    /// keys the comparison is listed under.
    #[serde(skip)]
    pub level: Level,
    #[serde(skip)]
    pub metric: &'static str,
    pub planner: String,
    pub reference: String,
    /// The planner's runs in the sample, and the reference's.
    pub n: u32,
    pub n_reference: u32,
    pub welch_t: Option<f64>,
    pub welch_df: Option<f64>,
    pub welch_p: Option<f64>,
    /// U of the planner's sample (SciPy's U1).
    pub mann_whitney_u: Option<f64>,
    pub mann_whitney_p: Option<f64>,
    pub cohens_d: Option<f64>,
    pub cliffs_delta: Option<f64>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample variance (n - 1).
fn var(v: &[f64]) -> f64 {
    let m = mean(v);
    v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Welch's t-test: (t, degrees of freedom, two-sided p).
pub fn welch(x: &[f64], y: &[f64]) -> Option<(f64, f64, f64)> {
    if x.len() < 2 || y.len() < 2 {
        return None;
    }
    let (nx, ny) = (x.len() as f64, y.len() as f64);
    let (ax, ay) = (var(x) / nx, var(y) / ny);
    let se = (ax + ay).sqrt();
    if se <= 0.0 || !se.is_finite() {
        return None;
    }
    let t = (mean(x) - mean(y)) / se;
    // Welch-Satterthwaite.
    let df = (ax + ay).powi(2) / (ax * ax / (nx - 1.0) + ay * ay / (ny - 1.0));
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let p = (2.0 * dist.sf(t.abs())).min(1.0);
    Some((t, df, p))
}

/// Average ranks (from 1) of `all`, ties sharing the mean of their ranks; and the tie
/// term sum(t^3 - t) over the groups of tied values.
fn ranks(all: &[f64]) -> (Vec<f64>, f64) {
    let mut order: Vec<usize> = (0..all.len()).collect();
    order.sort_by(|&a, &b| all[a].total_cmp(&all[b]));
    let mut rank = vec![0.0; all.len()];
    let mut ties = 0.0;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && all[order[j + 1]] == all[order[i]] {
            j += 1;
        }
        let r = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            rank[k] = r;
        }
        let t = (j - i + 1) as f64;
        ties += t * t * t - t;
        i = j + 1;
    }
    (rank, ties)
}

/// P(U >= u) for U of samples of `m` and `n` values with no ties: the coefficients of the
/// Gaussian binomial [m + n choose m]_q count the orderings by U.
fn exact_sf(u: f64, m: usize, n: usize) -> f64 {
    let top = m * n;
    let mut c = vec![0.0f64; top + 1];
    c[0] = 1.0;
    for i in 1..=m {
        // Times (1 - q^(n + i)), then over (1 - q^i).
        for k in (n + i..=top).rev() {
            c[k] -= c[k - n - i];
        }
        for k in i..=top {
            c[k] += c[k - i];
        }
    }
    let total: f64 = c.iter().sum();
    let from = u.ceil().max(0.0) as usize;
    c.iter().skip(from).sum::<f64>() / total
}

/// The Mann-Whitney U test: (U of `x`, two-sided p). p is `None` when every value is the
/// same (no ordering to test).
pub fn mann_whitney(x: &[f64], y: &[f64]) -> Option<(f64, Option<f64>)> {
    if x.is_empty() || y.is_empty() {
        return None;
    }
    let (n1, n2) = (x.len(), y.len());
    let all: Vec<f64> = x.iter().chain(y).copied().collect();
    let (rank, ties) = ranks(&all);
    let r1: f64 = rank[..n1].iter().sum();
    let (f1, f2) = (n1 as f64, n2 as f64);
    let u1 = r1 - f1 * (f1 + 1.0) / 2.0;
    let u = u1.max(f1 * f2 - u1);
    let p = if (n1 <= 8 || n2 <= 8) && ties == 0.0 {
        Some(2.0 * exact_sf(u, n1.min(n2), n1.max(n2)))
    } else {
        let n = f1 + f2;
        let s = (f1 * f2 / 12.0 * ((n + 1.0) - ties / (n * (n - 1.0)))).sqrt();
        (s > 0.0)
            .then(|| {
                let z = (u - f1 * f2 / 2.0 - 0.5) / s;
                Normal::new(0.0, 1.0).ok().map(|d| 2.0 * d.sf(z))
            })
            .flatten()
    };
    Some((u1, p.map(|p| p.clamp(0.0, 1.0))))
}

/// Cohen's d with the pooled standard deviation.
pub fn cohens_d(x: &[f64], y: &[f64]) -> Option<f64> {
    let (nx, ny) = (x.len() as f64, y.len() as f64);
    if nx + ny < 3.0 || x.is_empty() || y.is_empty() {
        return None;
    }
    let vx = if x.len() > 1 { var(x) } else { 0.0 };
    let vy = if y.len() > 1 { var(y) } else { 0.0 };
    let pooled = (((nx - 1.0) * vx + (ny - 1.0) * vy) / (nx + ny - 2.0)).sqrt();
    finite((mean(x) - mean(y)) / pooled).filter(|_| pooled > 0.0)
}

/// Cliff's delta: P(x > y) - P(x < y) over every pair.
pub fn cliffs_delta(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.is_empty() || y.is_empty() {
        return None;
    }
    let (mut more, mut less) = (0u64, 0u64);
    for a in x {
        for b in y {
            more += u64::from(a > b);
            less += u64::from(a < b);
        }
    }
    Some((more as f64 - less as f64) / (x.len() * y.len()) as f64)
}

/// `comparisons` as `{level: {metric: [comparison, ...]}}`, in the order they come.
pub fn by_level_and_metric<S: serde::Serializer>(
    list: &[Comparison],
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    struct Of<'a>(&'a [Comparison], Level);
    impl Serialize for Of<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let mut keys: Vec<&str> = Vec::new();
            for c in self.0.iter().filter(|c| c.level == self.1) {
                if !keys.contains(&c.metric) {
                    keys.push(c.metric);
                }
            }
            let mut m = s.serialize_map(Some(keys.len()))?;
            for k in keys {
                let of: Vec<&Comparison> = self
                    .0
                    .iter()
                    .filter(|c| c.level == self.1 && c.metric == k)
                    .collect();
                m.serialize_entry(k, &of)?;
            }
            m.end()
        }
    }
    let levels: Vec<Level> = Level::ALL
        .into_iter()
        .filter(|l| list.iter().any(|c| c.level == *l))
        .collect();
    let mut m = s.serialize_map(Some(levels.len()))?;
    for l in levels {
        m.serialize_entry(l.as_str(), &Of(list, l))?;
    }
    m.end()
}

/// The comparison of sample `x` (`planner`) with `y` (the reference) on `m`.
pub fn compare(m: &Metric, planner: &str, reference: &str, x: &[f64], y: &[f64]) -> Comparison {
    let w = welch(x, y);
    let u = mann_whitney(x, y);
    Comparison {
        level: m.level,
        metric: m.key,
        planner: planner.to_string(),
        reference: reference.to_string(),
        n: x.len() as u32,
        n_reference: y.len() as u32,
        welch_t: w.map(|w| w.0),
        welch_df: w.map(|w| w.1),
        welch_p: w.map(|w| w.2),
        mann_whitney_u: u.map(|u| u.0),
        mann_whitney_p: u.and_then(|u| u.1),
        cohens_d: cohens_d(x, y),
        cliffs_delta: cliffs_delta(x, y),
    }
}

/// Every planner but the reference against it, on every summarised metric of every
/// level the runs have (`by_planner[i]` planner i's runs, `names[i]` its name).
pub fn comparisons(
    metrics: Metrics,
    levels: &[Level],
    names: &[String],
    reference: usize,
    by_planner: &[Vec<RunRecord>],
) -> Vec<Comparison> {
    let mut out = Vec::new();
    for &level in levels {
        for m in metrics
            .iter()
            .filter(|m| m.level == level && m.fold != Fold::PerRun)
        {
            let y = sample(m, &by_planner[reference]);
            for (i, runs) in by_planner.iter().enumerate() {
                if i != reference {
                    out.push(compare(
                        m,
                        &names[i],
                        &names[reference],
                        &sample(m, runs),
                        &y,
                    ));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_distribution_of_u_sums_to_one_and_is_symmetric() {
        // m = 2, n = 2: U takes 0..=4 with counts 1, 1, 2, 1, 1.
        assert!((exact_sf(0.0, 2, 2) - 1.0).abs() < 1e-12);
        assert!((exact_sf(4.0, 2, 2) - 1.0 / 6.0).abs() < 1e-12);
        assert!((exact_sf(3.0, 2, 2) - 2.0 / 6.0).abs() < 1e-12);
        assert!((exact_sf(2.0, 3, 5) + exact_sf(14.0, 3, 5) - 1.0).abs() < 1e-12);
        let (u, p) = mann_whitney(&[1.0, 2.0], &[3.0, 4.0]).unwrap();
        assert_eq!(u, 0.0);
        assert!((p.unwrap() - 2.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn undefined_values_are_none() {
        assert!(welch(&[1.0], &[2.0, 3.0]).is_none());
        assert!(welch(&[1.0, 1.0], &[1.0, 1.0]).is_none(), "no spread");
        assert_eq!(mann_whitney(&[1.0, 1.0], &[1.0, 1.0]), Some((2.0, None)));
        assert_eq!(cohens_d(&[1.0, 1.0], &[1.0, 1.0]), None);
        assert_eq!(cliffs_delta(&[2.0, 2.0], &[1.0, 3.0]), Some(0.0));
        assert_eq!(cliffs_delta(&[], &[1.0]), None);
    }
}

#[cfg(test)]
mod scipy {
    //! Against SciPy's values on the same samples (tests/data/stats/make.py made them).
    use super::*;

    #[test]
    fn the_tests_and_effect_sizes_match_scipy() {
        let text = std::fs::read_to_string("../../tests/data/stats/scipy.json").unwrap();
        let data: serde_json::Value = serde_json::from_str(&text).unwrap();
        let cases = data["cases"].as_array().unwrap();
        assert!(cases.len() >= 8);
        let close = |name: &str, what: &str, have: Option<f64>, want: &serde_json::Value| {
            let (have, want) = (have.unwrap(), want.as_f64().unwrap());
            let tol = 1e-9 * want.abs().max(1e-300) + 1e-12;
            assert!(
                (have - want).abs() <= tol.max(want.abs() * 1e-7),
                "{name} {what}: {have} vs SciPy {want}"
            );
        };
        for c in cases {
            let name = c["name"].as_str().unwrap();
            let v = |k: &str| -> Vec<f64> {
                c[k].as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            };
            let (x, y) = (v("x"), v("y"));
            let (t, df, p) = welch(&x, &y).unwrap();
            close(name, "welch_t", Some(t), &c["welch_t"]);
            close(name, "welch_df", Some(df), &c["welch_df"]);
            close(name, "welch_p", Some(p), &c["welch_p"]);
            let (u, up) = mann_whitney(&x, &y).unwrap();
            close(name, "mann_whitney_u", Some(u), &c["mann_whitney_u"]);
            close(name, "mann_whitney_p", up, &c["mann_whitney_p"]);
            close(name, "cohens_d", cohens_d(&x, &y), &c["cohens_d"]);
            close(
                name,
                "cliffs_delta",
                cliffs_delta(&x, &y),
                &c["cliffs_delta"],
            );
        }
    }
}
