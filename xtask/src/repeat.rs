//! `cargo xtask test --repeat N`: the workspace's tests N times, naming every test that ever
//! failed.
//!
//! A flaky test fails one run in twenty or fifty, so one green run says little. This builds the
//! tests once, then N times runs `cargo test -p <package> --no-fail-fast` for every package of
//! the workspace, reads libtest's lines (`Running tests/cli.rs (...)`, `test name ... FAILED`)
//! and counts, per package, test binary and test, how often each failed. A binary that dies
//! without naming a test (a crash, a signal) counts as a failure of the binary. Every run's full
//! output is kept under `target/test-repeat/`.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};

/// What one run of the suite gave.
#[derive(Debug, Default, PartialEq)]
pub struct Outcome {
    /// Tests that passed.
    pub passed: usize,
    /// `(binary, test)` of every test that failed, the binary as cargo names its source
    /// (`tests/cli.rs`, `unittests src/lib.rs`); `(binary, "")` for a binary that failed without
    /// naming a test.
    pub failed: Vec<(String, String)>,
}

/// Reads the merged stdout and stderr of one `cargo test --no-fail-fast`.
pub fn parse(output: &str) -> Outcome {
    let mut outcome = Outcome::default();
    let mut binary = String::new();
    let mut named_in_binary = false;
    for line in output.lines() {
        let line = line.trim_end();
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("Running ") {
            // `Running tests/cli.rs (target/debug/deps/cli-0123)`: the source names the binary.
            binary = rest.split(" (").next().unwrap_or(rest).to_owned();
            named_in_binary = false;
        } else if let Some(rest) = trimmed.strip_prefix("Doc-tests ") {
            binary = format!("doc-tests {rest}");
            named_in_binary = false;
        } else if let Some(test) = line.strip_prefix("test ") {
            if test.ends_with(" ... ok") {
                outcome.passed += 1;
            } else if let Some(name) = test.strip_suffix(" ... FAILED") {
                outcome.failed.push((binary.clone(), name.to_owned()));
                named_in_binary = true;
            }
        } else if trimmed.starts_with("error: test failed") && !named_in_binary {
            // The binary failed but named no test: it crashed, or a test aborted it.
            outcome.failed.push((binary.clone(), String::new()));
        }
    }
    outcome
}

/// The workspace's packages, from `cargo metadata`.
fn packages(root: &Path, cargo: &std::ffi::OsStr) -> Result<Vec<String>> {
    let out = Command::new(cargo)
        .args(["metadata", "--no-deps", "--format-version", "1"])
        .current_dir(root)
        .output()
        .context("starting cargo metadata")?;
    if !out.status.success() {
        bail!(
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let meta: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("reading cargo metadata's JSON")?;
    let names = meta["packages"]
        .as_array()
        .context("cargo metadata lists no packages")?
        .iter()
        .filter_map(|p| p["name"].as_str().map(str::to_owned))
        .collect();
    Ok(names)
}

/// Runs `cargo test -p package --no-fail-fast`, copying its merged output into `log`; returns
/// the output and whether it succeeded.
fn test_package(
    root: &Path,
    cargo: &std::ffi::OsStr,
    package: &str,
    log: &mut impl Write,
) -> Result<(String, bool)> {
    let (reader, writer) = std::io::pipe().context("creating a pipe")?;
    let mut cmd = Command::new(cargo);
    cmd.args(["test", "-p", package, "--no-fail-fast"])
        .current_dir(root)
        .stdout(writer.try_clone()?)
        .stderr(writer);
    let mut child = cmd.spawn().context("starting cargo test")?;
    // The parent's copies of the pipe's writing end must be closed, or the read never ends.
    drop(cmd);
    let mut text = String::new();
    for line in BufReader::new(reader).lines() {
        let line = line.context("reading cargo test's output")?;
        writeln!(log, "{line}")?;
        text.push_str(&line);
        text.push('\n');
    }
    Ok((text, child.wait()?.success()))
}

/// Runs the suite `n` times in `root` and fails if any test ever failed.
pub fn run(root: &Path, n: u32) -> Result<()> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let logs = root.join("target").join("test-repeat");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    crate::cargo(root, &["test", "--workspace", "--no-run"])?;
    let packages = packages(root, &cargo)?;
    let mut counts: BTreeMap<(String, String), u32> = BTreeMap::new();
    let mut red_runs = 0;
    let started = Instant::now();
    for k in 1..=n {
        let t = Instant::now();
        let path = logs.join(format!("run-{k}.log"));
        let mut log = std::io::BufWriter::new(
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?,
        );
        let (mut passed, mut failed) = (0, 0);
        for package in &packages {
            let (text, ok) = test_package(root, &cargo, package, &mut log)?;
            let outcome = parse(&text);
            if !ok && outcome.failed.is_empty() {
                // Failed before any test ran (a build error): there is nothing to count.
                bail!(
                    "cargo test -p {package} failed without a failing test; see {}",
                    path.display()
                );
            }
            passed += outcome.passed;
            failed += outcome.failed.len();
            for (binary, test) in outcome.failed {
                *counts
                    .entry((format!("{package} {binary}"), test))
                    .or_default() += 1;
            }
        }
        log.flush()?;
        red_runs += u32::from(failed > 0);
        eprintln!(
            "run {k}/{n}: {passed} passed, {failed} failed, {:.0} s ({})",
            t.elapsed().as_secs_f64(),
            path.display()
        );
    }
    eprintln!(
        "{n} runs of the whole suite in {:.0} s, {red_runs} with a failure",
        started.elapsed().as_secs_f64()
    );
    if counts.is_empty() {
        eprintln!("no test failed in any run");
        return Ok(());
    }
    eprintln!("tests that failed at least once (runs failed / runs):");
    for ((binary, test), times) in &counts {
        let test = if test.is_empty() {
            "(the binary itself)"
        } else {
            test
        };
        eprintln!("  {times}/{n}  {binary}: {test}");
    }
    bail!("{} test(s) failed at least once in {n} runs", counts.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_failing_tests_with_their_binary_and_crashed_binaries() {
        let output = "\
   Compiling cli v0.1.0
     Running unittests src/lib.rs (target/debug/deps/sac-1)

running 2 tests
test adam::tests::step ... ok
test flat::tests::round_trip ... FAILED

failures:
error: test failed, to rerun pass `-p sac --lib`
     Running tests/cli.rs (target/debug/deps/cli-2)
test a ... ok
error: test failed, to rerun pass `-p cli --test cli`
   Doc-tests vts_env
test crates/vts-env/src/lib.rs - (line 10) ... ok
";
        let o = parse(output);
        assert_eq!(o.passed, 3);
        assert_eq!(
            o.failed,
            vec![
                (
                    "unittests src/lib.rs".to_owned(),
                    "flat::tests::round_trip".to_owned()
                ),
                ("tests/cli.rs".to_owned(), String::new()),
            ]
        );
    }
}
