//! `cargo xtask test`: set up (libtorch and the tests' Python packages), then every test (the
//! Python package's pytest suite too), clippy with `-D warnings` (inside the tests' build,
//! [`cargo::linted`]) and `rustfmt --check`; or, with `--cpu-levels`, the arithmetic crates'
//! tests once per CPU level (`crate::cpu_levels`).
//!
//! At the end, passed or failed, it prints where the minutes went: each phase, and the slowest
//! test binaries by the time between cargo's `Running` lines.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};

use crate::cpu_levels::{self, Level};
use crate::repeat::{self, TestBinary};
use crate::{cargo, py, python, setup};

/// How many of the slowest test binaries the summary names.
const SLOWEST: usize = 6;

/// Runs `cargo xtask test [--repeat N]`.
pub fn run(root: &Path, repeat: u32) -> Result<()> {
    let mut clock = Phases::default();
    let result = suite(root, repeat, &mut clock);
    eprint!("{}", clock.summary());
    result?;
    eprintln!("all tests, clippy and rustfmt passed");
    Ok(())
}

fn suite(root: &Path, repeat: u32, clock: &mut Phases) -> Result<()> {
    clock.time("setup (libtorch, the tests' Python packages)", || {
        python::check_first(root)?;
        setup::run(root)?;
        python::run(root)
    })?;
    if repeat == 1 {
        let binaries = clock.time("building the tests, clippy -D warnings over them", || {
            repeat::build_test_binaries(root)
        })?;
        let started = Instant::now();
        let (ok, slowest) = run_tests(root, &binaries)?;
        clock.push("running the tests", started.elapsed());
        clock.slowest = slowest;
        if !ok {
            bail!("cargo test --workspace failed");
        }
    } else {
        clock.time("the tests, repeated", || repeat::run(root, repeat))?;
    }
    clock.time("the Python tests (maturin, pytest)", || py::test(root))?;
    clock.time("rustfmt", || cargo::run(root, &["fmt", "--all", "--check"]))
}

/// `cargo test --workspace` (which builds nothing after [`repeat::build_test_binaries`]), its
/// output passed on as it comes; returns whether it passed and its slowest test binaries.
fn run_tests(root: &Path, binaries: &[TestBinary]) -> Result<(bool, Vec<(String, Duration)>)> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    eprintln!("$ cargo test --workspace");
    let mut cmd = Command::new(cargo);
    cmd.args(["test", "--workspace"])
        .envs(cargo::linted())
        .current_dir(root);
    let mut spans = Spans::default();
    let ok = repeat::run_lines(cmd, |line| {
        println!("{line}");
        spans.line(line, Instant::now(), binaries);
        Ok(())
    })?;
    Ok((ok, spans.slowest(Instant::now(), SLOWEST)))
}

/// The time each test binary (and each crate's doctests) ran, from the instants cargo announced
/// them: a binary runs from its `Running` line to the next `Running` or `Doc-tests` line.
#[derive(Debug, Default)]
struct Spans {
    done: Vec<(String, Duration)>,
    current: Option<(String, Instant)>,
}

impl Spans {
    fn line(&mut self, line: &str, at: Instant, binaries: &[TestBinary]) {
        let line = line.trim();
        let name = if let Some(rest) = line.strip_prefix("Running ") {
            label(rest, binaries)
        } else if let Some(krate) = line.strip_prefix("Doc-tests ") {
            format!("{krate} doctests")
        } else {
            return;
        };
        self.close(at);
        self.current = Some((name, at));
    }

    fn close(&mut self, at: Instant) {
        if let Some((name, since)) = self.current.take() {
            self.done.push((name, at - since));
        }
    }

    fn slowest(mut self, end: Instant, n: usize) -> Vec<(String, Duration)> {
        self.close(end);
        self.done.sort_by_key(|(_, took)| std::cmp::Reverse(*took));
        self.done.truncate(n);
        self.done
    }
}

/// `package source` for cargo's `tests/it/main.rs (target/debug/deps/it-0123)`: the package
/// is the one whose binary has that file name (every crate's `tests/it` binary is called `it`).
fn label(running: &str, binaries: &[TestBinary]) -> String {
    let (source, exe) = running
        .split_once(" (")
        .map_or((running, ""), |(s, e)| (s, e.trim_end_matches(')')));
    let file = PathBuf::from(exe);
    binaries
        .iter()
        .find(|b| {
            b.path
                .file_name()
                .is_some_and(|f| Some(f) == file.file_name())
        })
        .and_then(|b| b.name.split(' ').next())
        .map_or_else(
            || source.to_owned(),
            |package| format!("{package} {source}"),
        )
}

/// The phases of the command and how long each took.
#[derive(Debug, Default)]
struct Phases {
    phases: Vec<(String, Duration)>,
    slowest: Vec<(String, Duration)>,
}

impl Phases {
    fn time<T>(&mut self, name: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let started = Instant::now();
        let out = f();
        self.push(name, started.elapsed());
        out
    }

    fn push(&mut self, name: &str, took: Duration) {
        self.phases.push((name.to_owned(), took));
    }

    fn summary(&self) -> String {
        let mut out = String::from(
            "\nwhere the time went (seconds; xtask's own build is cargo's `Finished` line above):\n",
        );
        let row = |out: &mut String, indent: &str, name: &str, took: &Duration| {
            out.push_str(&format!("{indent}{name:<52} {:>7.1}\n", took.as_secs_f64()));
        };
        for (name, took) in &self.phases {
            row(&mut out, "  ", name, took);
            if name == "running the tests" {
                for (binary, took) in &self.slowest {
                    row(&mut out, "    ", binary, took);
                }
            }
        }
        let total: Duration = self.phases.iter().map(|(_, t)| *t).sum();
        row(&mut out, "  ", "total", &total);
        out
    }
}

/// Runs `cargo xtask test --cpu-levels LEVELS`: set up, then the arithmetic crates' tests once
/// per level ([`cpu_levels`]).
pub fn run_levels(root: &Path, levels: &[Level]) -> Result<()> {
    python::check_first(root)?;
    setup::run(root)?;
    python::run(root)?;
    cpu_levels::run(root, levels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_binary_runs_until_cargo_announces_the_next() {
        let binaries = vec![TestBinary {
            name: "sac test it".to_owned(),
            path: PathBuf::from("/w/target/debug/deps/it-ab12"),
            dir: PathBuf::from("/w/crates/sac"),
        }];
        let t0 = Instant::now();
        let s = |secs| t0 + Duration::from_secs(secs);
        let mut spans = Spans::default();
        spans.line("   Compiling sac v0.1.0", s(0), &binaries);
        spans.line(
            "     Running tests/it/main.rs (target/debug/deps/it-ab12)",
            s(1),
            &binaries,
        );
        spans.line("test checkpoint::resumes ... ok", s(2), &binaries);
        spans.line(
            "     Running unittests src/lib.rs (target/debug/deps/vts_env-9)",
            s(11),
            &binaries,
        );
        spans.line("   Doc-tests vts_env", s(14), &binaries);
        let slowest = spans.slowest(s(20), 2);
        assert_eq!(
            slowest,
            vec![
                ("sac tests/it/main.rs".to_owned(), Duration::from_secs(10)),
                ("vts_env doctests".to_owned(), Duration::from_secs(6)),
            ]
        );
    }
}
