//! `cargo xtask test`: set up (libtorch and the tests' Python packages), then every test (the
//! Python package's pytest suite too), clippy with `-D warnings` and `rustfmt --check`; or, with
//! `--cpu-levels`, the arithmetic crates' tests once per CPU level (`crate::cpu_levels`).

use std::path::Path;

use anyhow::Result;

use crate::cpu_levels::{self, Level};
use crate::{cargo, py, python, repeat, setup};

/// Runs `cargo xtask test [--repeat N]`.
pub fn run(root: &Path, repeat: u32) -> Result<()> {
    python::check_first(root)?;
    setup::run(root)?;
    python::run(root)?;
    if repeat == 1 {
        cargo::run(root, &["test", "--workspace"])?;
    } else {
        repeat::run(root, repeat)?;
    }
    py::test(root)?;
    cargo::run(
        root,
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    )?;
    cargo::run(root, &["fmt", "--all", "--check"])?;
    eprintln!("all tests, clippy and rustfmt passed");
    Ok(())
}

/// Runs `cargo xtask test --cpu-levels LEVELS`: set up, then the arithmetic crates' tests once
/// per level ([`cpu_levels`]).
pub fn run_levels(root: &Path, levels: &[Level]) -> Result<()> {
    python::check_first(root)?;
    setup::run(root)?;
    python::run(root)?;
    cpu_levels::run(root, levels)
}
