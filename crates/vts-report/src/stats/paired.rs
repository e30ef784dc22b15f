//! The paired tests of two columns together ([`paired`]): the Wilcoxon and Shapiro-Wilk tests of
//! their differences and the descriptives of each, and the markdown tables of the paper's
//! Tables 3-5 ([`paired_markdown`]).

use std::fmt::Write as _;

use anyhow::{Context, Result, bail, ensure};
use serde::Serialize;

use super::describe::{Descriptives, descriptives};
use super::shapiro::{ShapiroWilk, shapiro_wilk};
use super::wilcoxon::{Method, Wilcoxon, wilcoxon};

/// The smallest number of pairs [`paired`] accepts: Shapiro-Wilk needs three.
pub const MIN_PAIRS: usize = 3;

/// The descriptives of both columns, keyed `a` and `b` in the JSON output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DescriptivesPair {
    /// The descriptives of column `a` (MOSEAC in the paper).
    pub a: Descriptives,
    /// The descriptives of column `b` (SEAC in the paper).
    pub b: Descriptives,
}

/// Everything `cargo xtask stats` reports for one pair of columns.
///
/// Serialises to `{"wilcoxon": {...}, "shapiro": {"w", "p"} or null, "descriptives": {"a", "b"}}`.
#[derive(Debug, Clone, Serialize)]
pub struct PairedStats {
    /// The Wilcoxon signed-rank test of `a - b`.
    pub wilcoxon: Wilcoxon,
    /// The Shapiro-Wilk test of `a - b` (zero differences included); `None` when every
    /// difference is the same, where it is undefined (zero range) and the Wilcoxon test is not
    /// (every task one way: MOSEAC one action fewer on each, say).
    pub shapiro: Option<ShapiroWilk>,
    /// The descriptives of each column.
    pub descriptives: DescriptivesPair,
}

/// Runs every paired statistic on `a` and `b`; the differences are `a - b`.
///
/// Fails, rather than report a partial table, when the columns differ in length, hold a
/// value that is not finite, have fewer than [`MIN_PAIRS`] pairs (Shapiro-Wilk is undefined,
/// and a Wilcoxon test of two pairs cannot reach p < 0.5) or have only zero differences.
/// Differences that are all equal (and not zero) have no Shapiro-Wilk test (zero range) but
/// still the Wilcoxon test and the descriptives.
pub fn paired(a: &[f64], b: &[f64]) -> Result<PairedStats> {
    ensure!(
        a.len() == b.len(),
        "the columns differ in length: {} against {}",
        a.len(),
        b.len()
    );
    ensure!(
        a.len() >= MIN_PAIRS,
        "paired statistics need at least {MIN_PAIRS} pairs, got {}",
        a.len()
    );
    for (name, x) in [("a", a), ("b", b)] {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            bail!(
                "value {} of column {name} is {}, not a finite number",
                i + 1,
                x[i]
            );
        }
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    Ok(PairedStats {
        wilcoxon: wilcoxon(&d).context("Wilcoxon signed-rank test of a - b")?,
        shapiro: if d.iter().all(|x| *x == d[0]) {
            None
        } else {
            Some(shapiro_wilk(&d).context("Shapiro-Wilk test of a - b")?)
        },
        descriptives: DescriptivesPair {
            a: descriptives(a)?,
            b: descriptives(b)?,
        },
    })
}

/// Renders `stats` as markdown tables like the paper's Tables 3-5, naming the columns.
pub fn paired_markdown(stats: &PairedStats, name_a: &str, name_b: &str) -> String {
    let w = &stats.wilcoxon;
    let s = &stats.shapiro;
    let mut out = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(out, "### Wilcoxon signed-rank test: {name_a} - {name_b}\n");
    let _ = writeln!(out, "| Alternative | W | z | p |");
    let _ = writeln!(out, "| --- | ---: | ---: | ---: |");
    let _ = writeln!(
        out,
        "| two-sided | {} | {} | {} |",
        w.statistic_two_sided,
        num(w.z),
        num(w.p_two_sided)
    );
    let _ = writeln!(
        out,
        "| one-sided, {name_a} lower | {} | {} | {} |",
        w.statistic_less,
        num(w.z),
        num(w.p_less)
    );
    let _ = writeln!(
        out,
        "\n{} pairs, {} zero differences dropped; W is min(R+, R-) two-sided and R+ one-sided; \
         p from the {}; z = (R+ - n(n+1)/4) / sd with the tie-corrected sd, n = {} non-zero \
         differences (z = {} with the sd that ignores ties, as the paper computes its z).\n",
        w.n_nonzero + w.n_zero,
        w.n_zero,
        match w.method {
            Method::Asymptotic =>
                "normal approximation (tie-corrected, no continuity correction)".to_string(),
            m => format!("{} distribution", m.label()),
        },
        w.n_nonzero,
        num(w.z_untied)
    );
    let _ = writeln!(out, "### Shapiro-Wilk test of {name_a} - {name_b}\n");
    match s {
        Some(s) => {
            let _ = writeln!(out, "| W | p |");
            let _ = writeln!(out, "| ---: | ---: |");
            let _ = writeln!(out, "| {} | {} |\n", num(s.w), num(s.p));
        }
        None => {
            let _ = writeln!(
                out,
                "Undefined: every difference is {}, and the test needs a range.\n",
                num(stats.descriptives.a.mean - stats.descriptives.b.mean)
            );
        }
    }
    let _ = writeln!(out, "### Descriptive statistics\n");
    let _ = writeln!(out, "| Column | N | Mean | SD | SE | CV |");
    let _ = writeln!(out, "| --- | ---: | ---: | ---: | ---: | ---: |");
    for (name, d) in [
        (name_a, &stats.descriptives.a),
        (name_b, &stats.descriptives.b),
    ] {
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} | {} |",
            d.n,
            num(d.mean),
            num(d.sd),
            num(d.se),
            num(d.cv)
        );
    }
    out
}

/// Formats a number for the tables: four decimals, or scientific notation when tiny or huge.
fn num(x: f64) -> String {
    if !x.is_finite() {
        "n/a".to_string()
    } else if x == 0.0 {
        "0".to_string()
    } else if x.abs() < 1e-3 || x.abs() >= 1e6 {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    #[test]
    fn too_few_pairs_is_an_error() {
        let err = paired(&[1.0, 2.0], &[0.0, 0.5]).unwrap_err();
        assert!(err.to_string().contains("at least 3 pairs"), "{err}");
        let err = shapiro_wilk(&[1.0, 2.0]).unwrap_err();
        assert!(err.to_string().contains("at least 3"), "{err}");
    }

    #[test]
    fn all_zero_differences_are_an_error() {
        let x = [3.0, 4.0, 3.0, 5.0];
        let err = paired(&x, &x).unwrap_err();
        assert!(
            format!("{err:#}").contains("all 4 differences are zero"),
            "{err:#}"
        );
    }

    #[test]
    fn constant_differences_have_no_shapiro_but_a_wilcoxon() {
        // a one lower on each of four pairs: every sign one way, the exact p 1/16.
        let stats = paired(&[1.0, 2.0, 3.0, 4.0], &[2.0, 3.0, 4.0, 5.0]).unwrap();
        assert!(stats.shapiro.is_none());
        assert_eq!(stats.wilcoxon.p_less, 0.0625);
        assert_eq!(stats.wilcoxon.n_zero, 0);
        let md = paired_markdown(&stats, "MOSEAC", "SEAC");
        assert!(
            md.contains("Undefined: every difference is -1.0000"),
            "{md}"
        );
        assert!(serde_json::to_value(&stats).unwrap()["shapiro"].is_null());
        let err = shapiro_wilk(&[1.0, 1.0, 1.0, 1.0]).unwrap_err();
        assert!(format!("{err:#}").contains("zero range"), "{err:#}");
    }

    #[test]
    fn unequal_lengths_and_non_finite_values_are_errors() {
        assert!(paired(&[1.0, 2.0, 3.0], &[1.0, 2.0]).is_err());
        let err = paired(&[1.0, f64::NAN, 3.0], &[0.0, 0.0, 0.0]).unwrap_err();
        assert!(err.to_string().contains("not a finite number"), "{err}");
    }

    #[test]
    fn json_has_exactly_the_documented_shape() {
        let a = [3.0, 4.0, 3.0, 3.0, 4.0, 3.0, 5.0];
        let b = [4.0, 4.0, 4.0, 5.0, 3.0, 4.0, 4.0];
        let v = serde_json::to_value(paired(&a, &b).unwrap()).unwrap();
        let keys = |v: &Value| {
            let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
            k.sort();
            k
        };
        assert_eq!(keys(&v), ["descriptives", "shapiro", "wilcoxon"]);
        assert_eq!(
            keys(&v["wilcoxon"]),
            [
                "method",
                "n_nonzero",
                "n_zero",
                "p_less",
                "p_two_sided",
                "statistic_less",
                "statistic_two_sided",
                "z",
                "z_untied"
            ]
        );
        assert_eq!(v["wilcoxon"]["method"], "permutation");
        assert!(v["wilcoxon"]["z_untied"].is_f64());
        assert_eq!(v["wilcoxon"]["n_zero"], 1);
        assert_eq!(keys(&v["shapiro"]), ["p", "w"]);
        assert_eq!(keys(&v["descriptives"]), ["a", "b"]);
        assert_eq!(
            keys(&v["descriptives"]["a"]),
            ["cv", "mean", "n", "sd", "se"]
        );
        assert_eq!(v["descriptives"]["b"]["n"], 7);
    }

    #[test]
    fn markdown_has_the_three_tables() {
        let a = [0.91, 0.88, 0.87, 0.93, 0.85, 0.9];
        let b = [0.95, 0.9, 0.92, 0.94, 0.86, 0.97];
        let md = paired_markdown(&paired(&a, &b).unwrap(), "time_moseac", "time_seac");
        assert!(md.contains("### Wilcoxon signed-rank test: time_moseac - time_seac"));
        assert!(md.contains("| two-sided | 0 |"), "{md}");
        assert!(md.contains("| one-sided, time_moseac lower | 0 |"), "{md}");
        assert!(md.contains("exact distribution"), "{md}");
        assert!(md.contains("### Shapiro-Wilk test"));
        assert!(md.contains("| Column | N | Mean | SD | SE | CV |"));
        assert!(md.contains("| time_seac | 6 | 0.9233 |"), "{md}");
    }
}
