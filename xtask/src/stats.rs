//! Paired statistics for MOSEAC against SEAC: the paper's Tables 3-5.
//!
//! For two paired columns `a` and `b` (energy in actions, or time in seconds, per task) this
//! module computes the Wilcoxon signed-rank test of `d = a - b` ([`Wilcoxon`]), the
//! Shapiro-Wilk test of `d` ([`ShapiroWilk`]) and the descriptives of each column
//! ([`Descriptives`]), bundled as [`PairedStats`]. [`run`] is what `cargo xtask stats` calls.
//!
//! Every number follows SciPy's conventions (`scipy.stats.wilcoxon` with
//! `zero_method="wilcox"`, `correction=False`, `method="auto"`; `scipy.stats.shapiro`), and
//! the unit tests compare against SciPy's own output, saved in `tests/fixtures/stats.json` by
//! `fixtures-gen/make_stats_fixtures.py`, so the tests need no Python.

mod shapiro;
mod wilcoxon;

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail, ensure};
use serde::Serialize;

pub use shapiro::{ShapiroWilk, shapiro_wilk};
pub use wilcoxon::{Method, Wilcoxon, wilcoxon};

/// The smallest number of pairs [`paired`] accepts: Shapiro-Wilk needs three.
pub const MIN_PAIRS: usize = 3;

/// The descriptives of one column, as in the paper's descriptive-statistics table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Descriptives {
    /// The number of values.
    pub n: usize,
    /// The arithmetic mean, in the column's unit.
    pub mean: f64,
    /// The sample standard deviation (ddof = 1), in the column's unit.
    pub sd: f64,
    /// The standard error of the mean, `sd / sqrt(n)`, in the column's unit.
    pub se: f64,
    /// The coefficient of variation `sd / mean`, as a ratio (not a percentage).
    pub cv: f64,
}

/// Computes the descriptives of `x`; fails for fewer than two values (no sample SD).
pub fn descriptives(x: &[f64]) -> Result<Descriptives> {
    let n = x.len();
    ensure!(n >= 2, "descriptives need at least 2 values, got {n}");
    let nf = n as f64;
    let mean = x.iter().sum::<f64>() / nf;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt();
    Ok(Descriptives {
        n,
        mean,
        sd,
        se: sd / nf.sqrt(),
        cv: sd / mean,
    })
}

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
/// Serialises to `{"wilcoxon": {...}, "shapiro": {"w", "p"}, "descriptives": {"a", "b"}}`.
#[derive(Debug, Clone, Serialize)]
pub struct PairedStats {
    /// The Wilcoxon signed-rank test of `a - b`.
    pub wilcoxon: Wilcoxon,
    /// The Shapiro-Wilk test of `a - b` (zero differences included).
    pub shapiro: ShapiroWilk,
    /// The descriptives of each column.
    pub descriptives: DescriptivesPair,
}

/// Runs every paired statistic on `a` and `b`; the differences are `a - b`.
///
/// Fails, rather than report a partial table, when the columns differ in length, hold a
/// value that is not finite, have fewer than [`MIN_PAIRS`] pairs (Shapiro-Wilk is undefined,
/// and a Wilcoxon test of two pairs cannot reach p < 0.5), have only zero differences, or
/// have differences that are all equal (Shapiro-Wilk is undefined for zero range).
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
        shapiro: shapiro_wilk(&d).context("Shapiro-Wilk test of a - b")?,
        descriptives: DescriptivesPair {
            a: descriptives(a)?,
            b: descriptives(b)?,
        },
    })
}

/// Reads the numeric columns `col_a` and `col_b` of the CSV file at `path` (header row first).
///
/// Cells are trimmed. Errors name the file; a missing column lists the available ones, and a
/// cell that is empty, not a number, or not finite is named by its data row and column.
pub fn read_columns(path: &Path, col_a: &str, col_b: &str) -> Result<(Vec<f64>, Vec<f64>)> {
    let shown = path.display();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot open {shown}"))?;
    let header = reader
        .headers()
        .with_context(|| format!("{shown}: cannot read the header row"))?
        .clone();
    let index = |col: &str| -> Result<usize> {
        let hits: Vec<usize> = (0..header.len()).filter(|&i| &header[i] == col).collect();
        match hits[..] {
            [i] => Ok(i),
            [] => {
                let available: Vec<&str> = header.iter().collect();
                bail!(
                    "{shown}: no column named '{col}'; the columns are: {}",
                    available.join(", ")
                )
            }
            _ => bail!(
                "{shown}: the header names column '{col}' {} times",
                hits.len()
            ),
        }
    };
    let (ia, ib) = (index(col_a)?, index(col_b)?);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (i, record) in reader.records().enumerate() {
        let row = i + 1;
        let record = record.with_context(|| format!("{shown}: cannot read data row {row}"))?;
        for (col, idx, out) in [(col_a, ia, &mut a), (col_b, ib, &mut b)] {
            let cell = &record[idx];
            let value: f64 = cell.parse().map_err(|_| {
                let what = if cell.is_empty() {
                    "is empty".to_string()
                } else {
                    format!("'{cell}' is not a number")
                };
                anyhow::anyhow!("{shown}: data row {row}, column '{col}': {what}")
            })?;
            ensure!(
                value.is_finite(),
                "{shown}: data row {row}, column '{col}': '{cell}' is not a finite number"
            );
            out.push(value);
        }
    }
    Ok((a, b))
}

/// Renders `stats` as markdown tables like the paper's Tables 3-5, naming the columns.
pub fn markdown(stats: &PairedStats, name_a: &str, name_b: &str) -> String {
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
         differences.\n",
        w.n_nonzero + w.n_zero,
        w.n_zero,
        match w.method {
            Method::Asymptotic =>
                "normal approximation (tie-corrected, no continuity correction)".to_string(),
            m => format!("{} distribution", m.label()),
        },
        w.n_nonzero
    );
    let _ = writeln!(out, "### Shapiro-Wilk test of {name_a} - {name_b}\n");
    let _ = writeln!(out, "| W | p |");
    let _ = writeln!(out, "| ---: | ---: |");
    let _ = writeln!(out, "| {} | {} |\n", num(s.w), num(s.p));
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

/// Runs `cargo xtask stats FILE --a COL --b COL [--json]` and returns what it prints.
///
/// The differences are `a - b`. With `json` the output is one pretty-printed JSON object
/// (see [`PairedStats`]; a non-finite CV, from a zero mean, is written as `null`), otherwise
/// the markdown of [`markdown`].
pub fn run(path: &Path, col_a: &str, col_b: &str, json: bool) -> Result<String> {
    let (a, b) = read_columns(path, col_a, col_b)?;
    let stats = paired(&a, &b)
        .with_context(|| format!("{}: columns '{col_a}' - '{col_b}'", path.display()))?;
    if json {
        Ok(serde_json::to_string_pretty(&stats)? + "\n")
    } else {
        Ok(markdown(&stats, col_a, col_b))
    }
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

    const FIXTURE: &str = include_str!("../tests/fixtures/stats.json");

    fn fixture() -> Value {
        serde_json::from_str(FIXTURE).expect("stats.json parses")
    }

    /// Inputs are stored as decimal strings so Rust parses the very doubles NumPy used.
    fn values(v: &Value) -> Vec<f64> {
        v.as_array()
            .expect("an array of decimal strings")
            .iter()
            .map(|s| s.as_str().expect("a string").parse().expect("a number"))
            .collect()
    }

    fn f(v: &Value) -> f64 {
        v.as_f64().expect("a number")
    }

    #[track_caller]
    fn close(what: &str, got: f64, want: f64, rel: f64) {
        let tol = rel * want.abs().max(f64::MIN_POSITIVE);
        assert!(
            (got - want).abs() <= tol,
            "{what}: got {got:e}, SciPy {want:e} (relative tolerance {rel:e})"
        );
    }

    #[test]
    fn fixture_records_scipy_version() {
        let fx = fixture();
        assert!(fx["scipy_version"].as_str().is_some_and(|v| !v.is_empty()));
        assert!(fx["wilcoxon"].as_array().is_some_and(|c| c.len() >= 10));
        assert!(fx["shapiro"].as_array().is_some_and(|c| c.len() >= 10));
    }

    #[test]
    fn wilcoxon_matches_scipy() {
        for case in fixture()["wilcoxon"].as_array().unwrap() {
            let name = case["name"].as_str().unwrap();
            let a = values(&case["a"]);
            let b = values(&case["b"]);
            let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
            let w = wilcoxon(&d).unwrap();
            let method = match w.method {
                Method::Exact => "exact",
                Method::Permutation => "permutation",
                Method::Asymptotic => "asymptotic",
            };
            assert_eq!(method, case["method"].as_str().unwrap(), "{name}: method");
            let two = &case["two-sided"];
            let less = &case["less"];
            close(
                &format!("{name} two-sided W"),
                w.statistic_two_sided,
                f(&two["statistic"]),
                1e-12,
            );
            close(
                &format!("{name} two-sided p"),
                w.p_two_sided,
                f(&two["pvalue"]),
                1e-9,
            );
            close(
                &format!("{name} less W"),
                w.statistic_less,
                f(&less["statistic"]),
                1e-12,
            );
            close(
                &format!("{name} less p"),
                w.p_less,
                f(&less["pvalue"]),
                1e-9,
            );
            close(
                &format!("{name} z"),
                w.z,
                f(&case["z_less_asymptotic"]),
                1e-9,
            );
            close(
                &format!("{name} two-sided z is -|z|"),
                -w.z.abs(),
                f(&case["z_two_sided_asymptotic"]),
                1e-9,
            );
        }
    }

    #[test]
    fn wilcoxon_tie_correction_changes_the_paper_energy_z() {
        // Guards the fixture itself: without the tie correction z would differ visibly, so
        // the comparison above would catch a wrong correction.
        let fx = fixture();
        let case = fx["wilcoxon"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == "paper_energy_300")
            .unwrap();
        let d: Vec<f64> = values(&case["a"])
            .iter()
            .zip(values(&case["b"]))
            .map(|(x, y)| x - y)
            .collect();
        let w = wilcoxon(&d).unwrap();
        let m = w.n_nonzero as f64;
        let uncorrected = (w.statistic_less - m * (m + 1.0) / 4.0)
            / (m * (m + 1.0) * (2.0 * m + 1.0) / 24.0).sqrt();
        assert!((uncorrected - f(&case["z_less_asymptotic"])).abs() > 0.1);
    }

    #[test]
    fn shapiro_matches_scipy() {
        for case in fixture()["shapiro"].as_array().unwrap() {
            let name = case["name"].as_str().unwrap();
            let s = shapiro_wilk(&values(&case["x"])).unwrap();
            close(&format!("{name} W"), s.w, f(&case["w"]), 1e-12);
            close(&format!("{name} p"), s.p, f(&case["p"]), 1e-9);
        }
    }

    #[test]
    fn descriptives_match_numpy() {
        for case in fixture()["descriptives"].as_array().unwrap() {
            let name = case["name"].as_str().unwrap();
            let d = descriptives(&values(&case["x"])).unwrap();
            assert_eq!(d.n as u64, case["n"].as_u64().unwrap(), "{name} n");
            close(&format!("{name} mean"), d.mean, f(&case["mean"]), 1e-12);
            close(&format!("{name} sd"), d.sd, f(&case["sd"]), 1e-10);
            close(&format!("{name} se"), d.se, f(&case["se"]), 1e-10);
            close(&format!("{name} cv"), d.cv, f(&case["cv"]), 1e-10);
        }
    }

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
    fn constant_differences_are_an_error_for_shapiro() {
        let err = paired(&[2.0, 3.0, 4.0, 5.0], &[1.0, 2.0, 3.0, 4.0]).unwrap_err();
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
                "p_less",
                "p_two_sided",
                "statistic_less",
                "statistic_two_sided",
                "z"
            ]
        );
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
        let md = markdown(&paired(&a, &b).unwrap(), "time_moseac", "time_seac");
        assert!(md.contains("### Wilcoxon signed-rank test: time_moseac - time_seac"));
        assert!(md.contains("| two-sided | 0 |"), "{md}");
        assert!(md.contains("| one-sided, time_moseac lower | 0 |"), "{md}");
        assert!(md.contains("exact distribution"), "{md}");
        assert!(md.contains("### Shapiro-Wilk test"));
        assert!(md.contains("| Column | N | Mean | SD | SE | CV |"));
        assert!(md.contains("| time_seac | 6 | 0.9233 |"), "{md}");
    }

    fn temp_csv(name: &str, body: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("xtask-stats-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, body).unwrap();
        path
    }

    #[test]
    fn read_columns_reads_named_columns() {
        let path = temp_csv("ok.csv", "task, x ,y\n1, 3 ,4\n2,0.5,1e-3\n");
        let (a, b) = read_columns(&path, "y", "x").unwrap();
        assert_eq!(a, [4.0, 1e-3]);
        assert_eq!(b, [3.0, 0.5]);
    }

    #[test]
    fn read_columns_errors_are_specific() {
        let missing = Path::new("/nonexistent/stats.csv");
        let err = read_columns(missing, "a", "b").unwrap_err();
        assert!(
            format!("{err:#}").contains("cannot open /nonexistent/stats.csv"),
            "{err:#}"
        );

        let path = temp_csv("cols.csv", "task,energy_moseac,energy_seac\n1,3,4\n");
        let err = read_columns(&path, "energy_moseac", "energy").unwrap_err();
        assert!(
            err.to_string().contains(
                "no column named 'energy'; the columns are: task, energy_moseac, energy_seac"
            ),
            "{err}"
        );

        let path = temp_csv("bad.csv", "a,b\n1,2\n3,x\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string()
                .contains("data row 2, column 'b': 'x' is not a number"),
            "{err}"
        );

        let path = temp_csv("empty.csv", "a,b\n1,\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string().contains("data row 1, column 'b': is empty"),
            "{err}"
        );

        let path = temp_csv("nan.csv", "a,b\n1,2\nNaN,2\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string()
                .contains("data row 2, column 'a': 'NaN' is not a finite"),
            "{err}"
        );

        let path = temp_csv("dup.csv", "a,a,b\n1,2,3\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string().contains("names column 'a' 2 times"),
            "{err}"
        );
    }

    #[test]
    fn run_on_the_paper_like_csv_matches_the_fixture() {
        let csv = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/stats_paper_like.csv"
        );
        let out = run(Path::new(csv), "energy_moseac", "energy_seac", true).unwrap();
        let v: Value = serde_json::from_str(&out).unwrap();
        let fx = fixture();
        let case = fx["wilcoxon"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == "paper_energy_300")
            .unwrap();
        close(
            "statistic",
            f(&v["wilcoxon"]["statistic_two_sided"]),
            f(&case["two-sided"]["statistic"]),
            1e-12,
        );
        close(
            "p_less",
            f(&v["wilcoxon"]["p_less"]),
            f(&case["less"]["pvalue"]),
            1e-9,
        );
        assert_eq!(v["descriptives"]["a"]["n"], 300);
    }
}
