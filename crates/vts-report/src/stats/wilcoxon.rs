//! The Wilcoxon signed-rank test on paired differences, with SciPy's conventions.
//!
//! This reproduces `scipy.stats.wilcoxon(d, zero_method="wilcox", correction=False,
//! method="auto")` (SciPy 1.13 and later; fixtures made with 1.17): zero differences are
//! dropped, |d| gets average ranks, and `auto` picks the null distribution from the sample
//! size `n` counted *with* the zeros:
//!
//! - `n > 50`: the normal approximation with the tie-corrected variance;
//! - `n <= 50`, no ties and no zeros: the exact distribution of `R+`;
//! - `n <= 13` with ties or zeros: an exhaustive sign-flip permutation test (SciPy's
//!   `PermutationMethod`, deterministic because `2^13` is below its 9999 resamples);
//! - otherwise (`13 < n <= 50` with ties or zeros): the normal approximation.

use anyhow::{Result, bail};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

/// SciPy's `method="auto"` switches from exact to the normal approximation above this `n`.
const EXACT_MAX_N: usize = 50;
/// With ties or zeros, SciPy enumerates all `2^n` sign flips up to this `n` (`2^13 < 9999`).
const PERMUTATION_MAX_N: usize = 13;

/// Which null distribution produced the p-values, as SciPy's `method="auto"` chooses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The exact distribution of `R+` (no ties, no zeros, `n <= 50`).
    Exact,
    /// All `2^n` sign flips of the differences (ties or zeros, `n <= 13`).
    Permutation,
    /// The normal approximation with the tie-corrected variance and no continuity correction.
    Asymptotic,
}

impl Method {
    /// The label SciPy users know the branch by.
    pub fn label(self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Permutation => "permutation",
            Method::Asymptotic => "normal approximation",
        }
    }
}

/// The Wilcoxon signed-rank test of paired differences `d = a - b`, two-sided and one-sided.
///
/// Serialises to the fields of the `--json` output, the method by SciPy's name ("exact",
/// "permutation" or "asymptotic").
#[derive(Debug, Clone, Serialize)]
pub struct Wilcoxon {
    /// The two-sided statistic `min(R+, R-)`, as SciPy reports it.
    pub statistic_two_sided: f64,
    /// The normal-approximation z, `(R+ - n(n+1)/4) / sd` with the tie-corrected sd.
    ///
    /// It is negative when `a < b` tends to hold. It equals SciPy's `zstatistic` for
    /// `alternative="less"` with `method="asymptotic"`; SciPy's two-sided `zstatistic` is
    /// `-|z|`. It is computed whichever null distribution gave the p-values.
    pub z: f64,
    /// The same z with the variance `n(n+1)(2n+1)/24` that ignores ties, as the paper's z is
    /// computed: its W = 2080.5 and z = -1.823 on energy fit n = 102 non-zero differences only
    /// so (integer action counts tie often), and its time's W = 18561 and z = -2.669 fit
    /// n = 300. Equal to `z` when no two |d| are equal; nearer 0 otherwise.
    pub z_untied: f64,
    /// The two-sided p-value.
    pub p_two_sided: f64,
    /// The statistic of the one-sided test, `R+` (SciPy's statistic for `alternative="less"`).
    pub statistic_less: f64,
    /// The one-sided p-value for `alternative="less"`: `a - b` tends to be negative.
    pub p_less: f64,
    /// The null distribution that gave the p-values.
    pub method: Method,
    /// The number of non-zero differences, the `n` of the ranks.
    pub n_nonzero: usize,
    /// The number of zero differences, dropped before ranking (`zero_method="wilcox"`).
    pub n_zero: usize,
}

/// Runs the Wilcoxon signed-rank test on the paired differences `d`.
///
/// Fails when a difference is not finite or when every difference is zero (nothing to rank).
pub fn wilcoxon(d: &[f64]) -> Result<Wilcoxon> {
    if let Some(i) = d.iter().position(|x| !x.is_finite()) {
        bail!("difference {} is {}, not a finite number", i + 1, d[i]);
    }
    let nonzero: Vec<f64> = d.iter().copied().filter(|&x| x != 0.0).collect();
    let m = nonzero.len();
    if m == 0 {
        bail!(
            "all {} differences are zero: the Wilcoxon signed-rank test is undefined",
            d.len()
        );
    }
    let n_zero = d.len() - m;
    let ranks = Ranks::of_abs(&nonzero);

    // Sums of doubled ranks are integers, so R+ and R- are exact.
    let r_plus2: u64 = nonzero
        .iter()
        .zip(&ranks.doubled)
        .filter(|(x, _)| **x > 0.0)
        .map(|(_, r)| r)
        .sum();
    let total2 = (m * (m + 1)) as u64;
    let r_plus = r_plus2 as f64 / 2.0;
    let r_minus = (total2 - r_plus2) as f64 / 2.0;

    // The normal approximation, in SciPy's order of operations: mean n(n+1)/4 and
    // variance (n(n+1)(2n+1) - sum(t^3 - t)/2) / 24.
    let count = m as f64;
    let mean = count * (count + 1.0) * 0.25;
    let untied = count * (count + 1.0) * (2.0 * count + 1.0);
    let sd = ((untied - ranks.tie_term / 2.0) / 24.0).sqrt();
    let z = (r_plus - mean) / sd;
    let z_untied = (r_plus - mean) / (untied / 24.0).sqrt();

    let method = if d.len() > EXACT_MAX_N {
        Method::Asymptotic
    } else if !ranks.has_ties && n_zero == 0 {
        Method::Exact
    } else if d.len() <= PERMUTATION_MAX_N {
        Method::Permutation
    } else {
        Method::Asymptotic
    };

    let (p_less, p_two_sided) = match method {
        Method::Asymptotic => {
            let normal = Normal::standard();
            (normal.cdf(z), 2.0 * normal.sf(z.abs()))
        }
        Method::Exact => exact_p(m, r_plus2 / 2),
        Method::Permutation => permutation_p(&nonzero, &ranks.doubled, r_plus2),
    };

    Ok(Wilcoxon {
        statistic_two_sided: r_plus.min(r_minus),
        z,
        z_untied,
        p_two_sided,
        statistic_less: r_plus,
        p_less,
        method,
        n_nonzero: m,
        n_zero,
    })
}

/// Average ranks of |x| (doubled, so they stay integers) and their tie bookkeeping.
struct Ranks {
    /// Twice the average rank of each |x|, in the input's order.
    doubled: Vec<u64>,
    /// `sum(t^3 - t)` over groups of `t` tied values.
    tie_term: f64,
    /// Whether any two |x| are equal.
    has_ties: bool,
}

impl Ranks {
    fn of_abs(x: &[f64]) -> Ranks {
        let mut order: Vec<usize> = (0..x.len()).collect();
        order.sort_by(|&i, &j| x[i].abs().total_cmp(&x[j].abs()));
        let mut doubled = vec![0; x.len()];
        let mut tie_term = 0.0;
        let mut has_ties = false;
        let mut start = 0;
        while start < order.len() {
            let value = x[order[start]].abs();
            let mut end = start + 1;
            while end < order.len() && x[order[end]].abs() == value {
                end += 1;
            }
            let t = end - start;
            // Positions start+1 ..= end share the rank start + (t + 1) / 2.
            let rank2 = (2 * start + t + 1) as u64;
            for &i in &order[start..end] {
                doubled[i] = rank2;
            }
            let tf = t as f64;
            tie_term += tf * tf * tf - tf;
            has_ties |= t > 1;
            start = end;
        }
        Ranks {
            doubled,
            tie_term,
            has_ties,
        }
    }
}

/// One-sided ("less") and two-sided p-values of `R+ = r_plus` from its exact distribution.
///
/// The counts of each value of `R+` over the `2^n` sign patterns are built by adding ranks
/// 1..n one at a time (SciPy's `_get_wilcoxon_distr`, here in integers); `n <= 50` keeps
/// every count below `2^50`, exact in `u64` and in `f64`.
fn exact_p(n: usize, r_plus: u64) -> (f64, f64) {
    let max = n * (n + 1) / 2;
    let mut counts = vec![0u64; max + 1];
    counts[0] = 1;
    for k in 1..=n {
        let top = k * (k + 1) / 2;
        for s in (k..=top).rev() {
            counts[s] += counts[s - k];
        }
    }
    let total = (1u64 << n) as f64;
    let r = r_plus as usize;
    let cdf = counts[..=r].iter().sum::<u64>() as f64 / total;
    let sf = counts[r..].iter().sum::<u64>() as f64 / total;
    (cdf, (2.0 * sf.min(cdf)).min(1.0))
}

/// One-sided ("less") and two-sided p-values of `R+` over all sign flips of the differences.
///
/// Flipping a zero changes nothing, so enumerating the `2^m` flips of the `m` non-zero
/// differences gives SciPy's proportions over all `2^n`.
fn permutation_p(nonzero: &[f64], doubled: &[u64], r_plus2: u64) -> (f64, f64) {
    let m = nonzero.len();
    let mut less_or_equal = 0u64;
    let mut greater_or_equal = 0u64;
    for signs in 0u64..(1 << m) {
        let s: u64 = (0..m)
            .filter(|&i| signs >> i & 1 == 1)
            .map(|i| doubled[i])
            .sum();
        less_or_equal += u64::from(s <= r_plus2);
        greater_or_equal += u64::from(s >= r_plus2);
    }
    let total = (1u64 << m) as f64;
    let p_less = less_or_equal as f64 / total;
    let p_greater = greater_or_equal as f64 / total;
    (p_less, (2.0 * p_less.min(p_greater)).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_untied_z_ignores_ties_and_equals_z_without_them() {
        // |d| = 1, 1, 1, 2: ranks 2, 2, 2, 4, so R+ = 8 of n = 4 with a mean of 5; the untied
        // variance is 4 * 5 * 9 / 24 = 7.5, the tie-corrected one (180 - 24 / 2) / 24 = 7.
        let w = wilcoxon(&[1.0, 1.0, -1.0, 2.0]).unwrap();
        assert_eq!(w.statistic_less, 8.0);
        assert!(
            (w.z_untied - 3.0 / 7.5f64.sqrt()).abs() < 1e-15,
            "{}",
            w.z_untied
        );
        assert!((w.z - 3.0 / 7.0f64.sqrt()).abs() < 1e-15, "{}", w.z);
        let w = wilcoxon(&[1.0, -2.0, 3.5, 4.0, -0.5]).unwrap();
        assert_eq!(w.z_untied, w.z);
    }
}
