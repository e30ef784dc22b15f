//! `cargo xtask test --repeat N`: the workspace's tests N times, naming every test that ever
//! failed.
//!
//! A flaky test fails one run in twenty or fifty, so one green run says little. This builds the
//! test binaries once (`cargo test --workspace --no-run`, whose JSON messages name every binary
//! with its package), then N times runs each binary directly from its package's folder, as
//! `cargo test` does, and the doctests with `cargo test --workspace --doc`. It reads libtest's
//! lines (`test name ... FAILED`) and counts, per package, binary and test, how often each
//! failed. A binary that fails without naming a test (a crash, a signal) counts as a failure of
//! the binary. Every run's full output is kept under `target/test-repeat/`.
//!
//! Running the binaries, rather than `cargo test -p` per package, builds nothing after the first
//! step: a per-package build resolves features on its own and would rebuild shared dependencies.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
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

/// One test binary: which package and target it is, and where it runs.
#[derive(Debug, Clone, PartialEq)]
pub struct TestBinary {
    /// `package target`, e.g. `cli tests/cli.rs` (the target's kind and name as cargo has them).
    pub name: String,
    /// The executable.
    pub path: PathBuf,
    /// The package's folder, where cargo runs its tests.
    pub dir: PathBuf,
}

/// The test binaries in the JSON messages of `cargo test --no-run --message-format=json`.
pub fn test_binaries(messages: &str) -> Vec<TestBinary> {
    let mut out = Vec::new();
    for line in messages.lines() {
        let Ok(m) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        // Benches are built (so that clippy sees them) but are not tests.
        if m["reason"] != "compiler-artifact"
            || m["profile"]["test"] != true
            || m["target"]["kind"][0] == "bench"
        {
            continue;
        }
        let (Some(exe), Some(manifest)) = (m["executable"].as_str(), m["manifest_path"].as_str())
        else {
            continue;
        };
        let target = &m["target"];
        let kind = target["kind"][0].as_str().unwrap_or("?");
        let package = m["package_id"]
            .as_str()
            .and_then(package_name)
            .unwrap_or_else(|| "?".to_owned());
        out.push(TestBinary {
            name: format!(
                "{package} {kind} {}",
                target["name"].as_str().unwrap_or("?")
            ),
            path: PathBuf::from(exe),
            dir: Path::new(manifest)
                .parent()
                .map_or_else(PathBuf::new, Path::to_owned),
        });
    }
    out
}

/// The package's name in a cargo package id: `path+file:///w/crates/cli#0.1.0` (cargo >= 1.77,
/// the folder's name unless `#name@version`) or `cli 0.1.0 (path+file:///...)` (older).
fn package_name(id: &str) -> Option<String> {
    if let Some((_, frag)) = id.rsplit_once('#') {
        if let Some((name, _version)) = frag.split_once('@') {
            return Some(name.to_owned());
        }
        let url = id.split('#').next()?;
        return url.rsplit('/').next().map(str::to_owned);
    }
    id.split(' ').next().map(str::to_owned)
}

/// Runs `cmd` with its stdout and stderr merged into one pipe (so its lines keep the order they
/// were written in, cargo's `Running` lines among the tests' own), handing each line to `each`
/// as it comes; returns whether the command succeeded.
pub fn run_lines(mut cmd: Command, mut each: impl FnMut(&str) -> Result<()>) -> Result<bool> {
    let (reader, writer) = std::io::pipe().context("creating a pipe")?;
    cmd.stdout(writer.try_clone()?).stderr(writer);
    let mut child = cmd.spawn().with_context(|| format!("starting {cmd:?}"))?;
    // The parent's copies of the pipe's writing end must be closed, or the read never ends.
    drop(cmd);
    for line in BufReader::new(reader).lines() {
        each(&line.context("reading the tests' output")?)?;
    }
    Ok(child.wait()?.success())
}

/// Runs `cmd` with its stdout and stderr merged, copying them into `log`; returns the output
/// and whether it succeeded.
fn run_logged(cmd: Command, log: &mut impl Write) -> Result<(String, bool)> {
    let mut text = String::new();
    let ok = run_lines(cmd, |line| {
        writeln!(log, "{line}")?;
        text.push_str(line);
        text.push('\n');
        Ok(())
    })?;
    Ok((text, ok))
}

/// Builds the workspace's test binaries, and its benches and examples for clippy's sake
/// (`cargo test --workspace --all-targets --no-run` under [`crate::cargo::linted`]), and
/// returns the test binaries as cargo's JSON messages name them.
pub fn build_test_binaries(root: &Path) -> Result<Vec<TestBinary>> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    eprintln!(
        "$ cargo test --workspace --all-targets --no-run --message-format=json-render-diagnostics \
         (clippy -D warnings as it compiles)"
    );
    let build = Command::new(&cargo)
        .args([
            "test",
            "--workspace",
            "--all-targets",
            "--no-run",
            "--message-format=json-render-diagnostics",
        ])
        .envs(crate::cargo::linted())
        .current_dir(root)
        .stderr(std::process::Stdio::inherit())
        .output()
        .context("starting cargo test --no-run")?;
    if !build.status.success() {
        bail!("building the tests failed ({})", build.status);
    }
    let binaries = test_binaries(&String::from_utf8_lossy(&build.stdout));
    if binaries.is_empty() {
        bail!("cargo test --no-run named no test binary");
    }
    Ok(binaries)
}

/// One run of a suite: each of `binaries` from its package's folder, then (with `doctests`) the
/// workspace's doctests, each with `env` set, every line of output copied into `log`. The
/// failures name the test and its binary (`(binary, "")` for a binary that failed without
/// naming a test).
pub fn run_suite(
    root: &Path,
    binaries: &[TestBinary],
    doctests: bool,
    env: &[(&str, &str)],
    log: &mut impl Write,
) -> Result<Outcome> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let doc = doctests.then(|| {
        let mut c = Command::new(&cargo);
        c.args(["test", "--workspace", "--doc", "--no-fail-fast"])
            .envs(crate::cargo::linted())
            .current_dir(root);
        ("doctests".to_owned(), c)
    });
    let jobs = binaries
        .iter()
        .map(|b| {
            let mut c = Command::new(&b.path);
            c.current_dir(&b.dir);
            (b.name.clone(), c)
        })
        .chain(doc);
    let mut total = Outcome::default();
    for (name, mut cmd) in jobs {
        cmd.envs(env.iter().copied());
        writeln!(log, "==> {name}")?;
        let (text, ok) = run_logged(cmd, log)?;
        let outcome = parse(&text);
        total.passed += outcome.passed;
        let mut named = false;
        for (binary, test) in outcome.failed {
            named |= !test.is_empty();
            // Doctests name their binary in the output; a test binary is named by cargo.
            let who = if name == "doctests" {
                binary
            } else {
                name.clone()
            };
            total.failed.push((who, test));
        }
        if !ok && !named {
            total.failed.push((name, String::new()));
        }
    }
    log.flush()?;
    Ok(total)
}

/// Runs the suite `n` times in `root` and fails if any test ever failed.
pub fn run(root: &Path, n: u32) -> Result<()> {
    let logs = root.join("target").join("test-repeat");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let binaries = build_test_binaries(root)?;
    eprintln!("{} test binaries, and the doctests", binaries.len());
    let mut counts: BTreeMap<(String, String), u32> = BTreeMap::new();
    let mut red_runs = 0;
    let started = Instant::now();
    for k in 1..=n {
        let t = Instant::now();
        let path = logs.join(format!("run-{k}.log"));
        let mut log = std::io::BufWriter::new(
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?,
        );
        let outcome = run_suite(root, &binaries, true, &[], &mut log)?;
        let failed = outcome.failed.len();
        for key in outcome.failed {
            *counts.entry(key).or_default() += 1;
        }
        red_runs += u32::from(failed > 0);
        eprintln!(
            "run {k}/{n}: {} passed, {failed} failed, {:.0} s ({})",
            outcome.passed,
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

    #[test]
    fn reads_the_test_binaries_from_cargos_messages() {
        let messages = concat!(
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/crates/cli#0.1.0","manifest_path":"/w/crates/cli/Cargo.toml","target":{"kind":["test"],"name":"cli"},"profile":{"test":true},"executable":"/w/target/debug/deps/cli-1"}"#,
            "\n",
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/xtask#0.1.0","manifest_path":"/w/xtask/Cargo.toml","target":{"kind":["bin"],"name":"xtask"},"profile":{"test":false},"executable":"/w/target/debug/xtask"}"#,
            "\n",
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/crates/sac#0.1.0","manifest_path":"/w/crates/sac/Cargo.toml","target":{"kind":["bench"],"name":"update"},"profile":{"test":true},"executable":"/w/target/debug/deps/update-3"}"#,
            "\n",
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/crates/vts-env#vts-env@0.1.0","manifest_path":"/w/crates/vts-env/Cargo.toml","target":{"kind":["lib"],"name":"vts_env"},"profile":{"test":true},"executable":"/w/target/debug/deps/vts_env-2"}"#,
            "\n",
            r#"{"reason":"build-finished","success":true}"#,
        );
        assert_eq!(
            test_binaries(messages),
            [
                TestBinary {
                    name: "cli test cli".into(),
                    path: "/w/target/debug/deps/cli-1".into(),
                    dir: "/w/crates/cli".into(),
                },
                TestBinary {
                    name: "vts-env lib vts_env".into(),
                    path: "/w/target/debug/deps/vts_env-2".into(),
                    dir: "/w/crates/vts-env".into(),
                },
            ]
        );
        assert_eq!(
            package_name("cli 0.1.0 (path+file:///w)").as_deref(),
            Some("cli")
        );
    }
}
