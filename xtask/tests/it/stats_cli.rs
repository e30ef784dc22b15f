//! `cargo xtask stats FILE --a COL --b COL [--json]` end to end, against SciPy's numbers.
//!
//! The statistics themselves are unit-tested in `crates/vts-report/src/stats.rs`; this checks
//! what a user sees: the JSON shape, the markdown tables and the error for a missing column.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

/// SciPy's numbers and the paper-like CSV, kept beside the statistics they test.
fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../crates/vts-report/tests/fixtures")
}

fn xtask_stats(args: &[&str]) -> Output {
    let csv = fixtures().join("stats_paper_like.csv");
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .arg("stats")
        .arg(&csv)
        .args(args)
        .output()
        .expect("the xtask binary runs")
}

fn scipy_case(name: &str) -> Value {
    let text = std::fs::read_to_string(fixtures().join("stats.json")).expect("stats.json");
    let doc: Value = serde_json::from_str(&text).expect("stats.json parses");
    doc["wilcoxon"]
        .as_array()
        .expect("wilcoxon cases")
        .iter()
        .find(|c| c["name"] == name)
        .cloned()
        .expect("the case exists")
}

#[track_caller]
fn close(got: &Value, want: &Value, rel: f64) {
    let (g, w) = (
        got.as_f64().expect("number"),
        want.as_f64().expect("number"),
    );
    assert!((g - w).abs() <= rel * w.abs(), "got {g:e}, SciPy {w:e}");
}

#[test]
fn json_output_matches_scipy_for_the_paper_like_time_columns() {
    let out = xtask_stats(&["--a", "time_moseac", "--b", "time_seac", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("stdout is one JSON object");
    let case = scipy_case("paper_time_300");
    let w = &v["wilcoxon"];
    close(
        &w["statistic_two_sided"],
        &case["two-sided"]["statistic"],
        1e-12,
    );
    close(&w["p_two_sided"], &case["two-sided"]["pvalue"], 1e-9);
    close(&w["statistic_less"], &case["less"]["statistic"], 1e-12);
    close(&w["p_less"], &case["less"]["pvalue"], 1e-9);
    close(&w["z"], &case["z_less_asymptotic"], 1e-9);
    assert!(v["shapiro"]["w"].is_f64() && v["shapiro"]["p"].is_f64());
    assert_eq!(v["descriptives"]["a"]["n"], 300);
    assert_eq!(v["descriptives"]["b"]["n"], 300);
}

#[test]
fn markdown_output_is_the_default() {
    let out = xtask_stats(&["--a", "energy_moseac", "--b", "energy_seac"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        md.contains("### Wilcoxon signed-rank test: energy_moseac - energy_seac"),
        "{md}"
    );
    assert!(md.contains("| two-sided | 3387.5 |"), "{md}");
    assert!(md.contains("### Shapiro-Wilk test"), "{md}");
    assert!(md.contains("| energy_seac | 300 |"), "{md}");
}

#[test]
fn a_missing_column_fails_and_lists_the_columns() {
    let out = xtask_stats(&["--a", "energy_moseac", "--b", "energy"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no column named 'energy'; the columns are: episode, energy_moseac"),
        "{err}"
    );
}
