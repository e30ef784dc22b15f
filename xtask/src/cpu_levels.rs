//! `cargo xtask test --cpu-levels`: the tests of the crates that do arithmetic, once per CPU
//! level, as machines with other CPUs would run them.
//!
//! The numbers of the learner go through three pieces of code that choose their instructions at
//! run time from the CPU: MKL's products (`sgemm_`), libtorch's own kernels (ATen's CPU
//! capability), and sac's host loops (AVX2 or the baseline). Each has a switch, so one machine
//! can stand in for others:
//!
//! | level | what it sets |
//! |---|---|
//! | `native` | nothing: what this CPU chooses |
//! | `host-baseline` | `VTS_HOST_SIMD=baseline`: sac's host loops and vts-policy's layers without AVX2 (`sac::SIMD_ENV`), and every product through MKL (no `gemm` crate for the narrow ones on AMD) |
//! | `aten-default` | `ATEN_CPU_CAPABILITY=default`: libtorch's kernels without vector extensions |
//! | `mkl-sse4-2` | `MKL_ENABLE_INSTRUCTIONS=SSE4_2`: MKL's SSE4.2 kernels |
//! | `mkl-avx2` | `MKL_ENABLE_INSTRUCTIONS=AVX2` |
//! | `mkl-avx512` | `MKL_ENABLE_INSTRUCTIONS=AVX512`, only where the CPU has AVX-512 (else skipped) |
//! | `oldest` | all three at their lowest at once: an x86-64 CPU with SSE4.2 and nothing newer |
//!
//! The suite is the test binaries of [`PACKAGES`], built once with `cargo test --workspace
//! --no-run` (nothing new after `cargo test --workspace`) and run per level with the level's
//! variables set; the end-to-end tests' child processes (`vts`) inherit them. Every failing test
//! is named with its level; each level's output is kept in `target/test-levels/<level>.log`.
//! A test must pass at every level: what a test proves must not depend on the kernels chosen.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use crate::repeat::{self, TestBinary};

/// The packages whose tests run at every level: the learner, the policy file's loops, the
/// training loop, the `vts` binary with its end-to-end tests (which train, resume and evaluate
/// through `vts`), and the cross-crate tests (the shipped and exported policies against
/// libtorch).
pub const PACKAGES: [&str; 5] = ["sac", "vts-policy", "baselines", "cli", "workspace-tests"];

/// One way to run the suite as another CPU would.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Level {
    /// What this CPU chooses.
    Native,
    /// sac's host loops and vts-policy's layers without AVX2.
    HostBaseline,
    /// libtorch's kernels at their default (no vector extensions) capability.
    AtenDefault,
    /// MKL limited to SSE4.2.
    #[value(name = "mkl-sse4-2")]
    MklSse42,
    /// MKL limited to AVX2.
    MklAvx2,
    /// MKL's AVX-512 kernels (on a CPU with AVX-512 only).
    MklAvx512,
    /// Everything at its lowest: host loops, libtorch and MKL.
    Oldest,
}

impl Level {
    /// Every level, in the order they run.
    pub const ALL: [Level; 7] = [
        Level::Native,
        Level::HostBaseline,
        Level::AtenDefault,
        Level::MklSse42,
        Level::MklAvx2,
        Level::MklAvx512,
        Level::Oldest,
    ];

    /// The level's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Level::Native => "native",
            Level::HostBaseline => "host-baseline",
            Level::AtenDefault => "aten-default",
            Level::MklSse42 => "mkl-sse4-2",
            Level::MklAvx2 => "mkl-avx2",
            Level::MklAvx512 => "mkl-avx512",
            Level::Oldest => "oldest",
        }
    }

    /// The environment variables the level sets.
    pub fn env(self) -> Vec<(&'static str, &'static str)> {
        const HOST: (&str, &str) = ("VTS_HOST_SIMD", "baseline");
        const ATEN: (&str, &str) = ("ATEN_CPU_CAPABILITY", "default");
        const MKL_SSE: (&str, &str) = ("MKL_ENABLE_INSTRUCTIONS", "SSE4_2");
        match self {
            Level::Native => vec![],
            Level::HostBaseline => vec![HOST],
            Level::AtenDefault => vec![ATEN],
            Level::MklSse42 => vec![MKL_SSE],
            Level::MklAvx2 => vec![("MKL_ENABLE_INSTRUCTIONS", "AVX2")],
            Level::MklAvx512 => vec![("MKL_ENABLE_INSTRUCTIONS", "AVX512")],
            Level::Oldest => vec![HOST, ATEN, MKL_SSE],
        }
    }

    /// Why this CPU cannot run the level, if it cannot.
    fn unavailable(self) -> Option<&'static str> {
        (self == Level::MklAvx512 && !has_avx512()).then_some("this CPU has no AVX-512")
    }
}

/// Whether the CPU has AVX-512 (the foundation), which MKL's AVX-512 kernels need.
fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx512f");
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}

/// The levels to run: those named, or every level if none is, in [`Level::ALL`]'s order, once.
pub fn chosen(named: &[Level]) -> Vec<Level> {
    let mut levels = if named.is_empty() {
        Level::ALL.to_vec()
    } else {
        named.to_vec()
    };
    levels.sort();
    levels.dedup();
    levels
}

/// The binaries of `binaries` that belong to [`PACKAGES`] (a binary's name starts with its
/// package's).
pub fn of_packages(binaries: &[TestBinary]) -> Vec<TestBinary> {
    binaries
        .iter()
        .filter(|b| {
            let package = b.name.split(' ').next().unwrap_or_default();
            PACKAGES.contains(&package)
        })
        .cloned()
        .collect()
}

/// What one level gave.
struct LevelOutcome {
    level: Level,
    passed: usize,
    failed: Vec<(String, String)>,
    seconds: f64,
}

/// Runs the suite at each of `levels` and fails if any test failed at any level.
pub fn run(root: &Path, levels: &[Level]) -> Result<()> {
    let logs = root.join("target").join("test-levels");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let binaries = of_packages(&repeat::build_test_binaries(root)?);
    if binaries.is_empty() {
        bail!("cargo test --no-run named no test binary of {PACKAGES:?}");
    }
    eprintln!(
        "{} test binaries of {}, at {} level(s)",
        binaries.len(),
        PACKAGES.join(", "),
        levels.len()
    );
    let mut outcomes = Vec::new();
    for &level in levels {
        if let Some(why) = level.unavailable() {
            eprintln!("level {}: skipped, {why}", level.name());
            continue;
        }
        let env = level.env();
        let shown: Vec<String> = env.iter().map(|(k, v)| format!("{k}={v}")).collect();
        eprintln!(
            "level {}: {}",
            level.name(),
            if shown.is_empty() {
                "(no variable set)".to_owned()
            } else {
                shown.join(" ")
            }
        );
        let path = logs.join(format!("{}.log", level.name()));
        let mut log = std::io::BufWriter::new(
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?,
        );
        let t = Instant::now();
        let outcome = repeat::run_suite(root, &binaries, false, &env, &mut log)?;
        let done = LevelOutcome {
            level,
            passed: outcome.passed,
            failed: outcome.failed,
            seconds: t.elapsed().as_secs_f64(),
        };
        eprintln!(
            "level {}: {} passed, {} failed, {:.0} s ({})",
            level.name(),
            done.passed,
            done.failed.len(),
            done.seconds,
            path.display()
        );
        outcomes.push(done);
    }
    eprintln!("\n| level | tests passed | failed | seconds |\n|---|---:|---:|---:|");
    for o in &outcomes {
        eprintln!(
            "| {} | {} | {} | {:.0} |",
            o.level.name(),
            o.passed,
            o.failed.len(),
            o.seconds
        );
    }
    let failures: Vec<String> = outcomes
        .iter()
        .flat_map(|o| {
            o.failed.iter().map(move |(binary, test)| {
                let test = if test.is_empty() {
                    "(the binary itself)"
                } else {
                    test
                };
                format!("  {}: {binary}: {test}", o.level.name())
            })
        })
        .collect();
    if failures.is_empty() {
        eprintln!("every test passed at every level run");
        return Ok(());
    }
    eprintln!("failed (level: binary: test):");
    for f in &failures {
        eprintln!("{f}");
    }
    bail!("{} test failure(s) across the CPU levels", failures.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn every_level_parses_by_its_name_and_sets_what_it_says() {
        for level in Level::ALL {
            assert_eq!(Level::from_str(level.name(), false), Ok(level));
        }
        assert!(Level::Native.env().is_empty());
        assert_eq!(
            Level::Oldest.env(),
            [
                ("VTS_HOST_SIMD", "baseline"),
                ("ATEN_CPU_CAPABILITY", "default"),
                ("MKL_ENABLE_INSTRUCTIONS", "SSE4_2"),
            ]
        );
    }

    #[test]
    fn no_level_named_means_all_in_order_once() {
        assert_eq!(chosen(&[]), Level::ALL);
        assert_eq!(
            chosen(&[Level::Oldest, Level::Native, Level::Oldest]),
            [Level::Native, Level::Oldest]
        );
    }

    #[test]
    fn keeps_the_binaries_of_the_arithmetic_packages() {
        let bin = |name: &str| TestBinary {
            name: name.into(),
            path: "/t".into(),
            dir: "/d".into(),
        };
        let all = [
            bin("sac lib sac"),
            bin("vts-env test properties"),
            bin("workspace-tests test cli"),
            bin("baselines lib baselines"),
            bin("vts-report lib vts_report"),
        ];
        let names: Vec<String> = of_packages(&all).into_iter().map(|b| b.name).collect();
        // (vts-policy's binaries run too; the list above has none.)
        assert_eq!(
            names,
            [
                "sac lib sac",
                "workspace-tests test cli",
                "baselines lib baselines"
            ]
        );
    }
}
