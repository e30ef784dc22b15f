//! `cargo xtask fuzz [--cases N]`: the fuzz properties of the test suite (the policy-file
//! parser, the checkpoint reader, `--set`, `vts rollout`'s `--task` and `--actions` parsers),
//! each for N cases instead of the suite's. N reaches the tests as proptest's own
//! `PROPTEST_CASES`, set in the cargo command's environment alone.

use std::path::Path;

use anyhow::Result;

use crate::{cargo, setup};

/// The arguments of `cargo xtask fuzz`.
#[derive(clap::Args)]
pub struct Args {
    /// Cases per property (the test suite runs proptest's default of 256, or a test's own).
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u32).range(1..))]
    cases: u32,
}

/// The fuzz tests: a cargo test command's arguments after `test`.
const TESTS: &[&[&str]] = &[
    &["-p", "vts-policy", "--test", "it", "fuzz::"],
    &["-p", "cli", "--bin", "vts", "fuzz::"],
    &["-p", "sac", "--test", "it", "refused_or_read"],
];

/// Runs each fuzz test with `PROPTEST_CASES` = `args.cases`.
pub fn run(root: &Path, args: Args) -> Result<()> {
    setup::run(root)?;
    let cases = args.cases.to_string();
    for test in TESTS {
        let mut line = vec!["test"];
        line.extend_from_slice(test);
        let linted = cargo::linted();
        let mut env: Vec<(&str, &str)> = linted.iter().map(|(k, v)| (*k, v.as_str())).collect();
        env.push(("PROPTEST_CASES", &cases));
        cargo::run_with_env(root, &line, &env)?;
    }
    eprintln!("every fuzz test passed {cases} cases per property");
    Ok(())
}
