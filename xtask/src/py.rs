//! `cargo xtask py`: the Python package of `crates/vts-env-py` (vts-env as a Gymnasium
//! environment), built into a wheel by maturin and installed into `.venv`; and its Python tests,
//! which `cargo xtask test` runs.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::python;

/// The crate of the Python package, relative to the workspace root.
const CRATE: &str = "crates/vts-env-py";
/// Where maturin puts the wheel, relative to the workspace root (maturin's own default).
const WHEELS: &str = "target/wheels";

/// `cargo xtask py`: makes `.venv` (with `python/requirements.txt`, which holds maturin), then
/// builds the package and installs it there.
pub fn run(root: &Path) -> Result<()> {
    let python = python::run(root)?;
    install(root, &python, Profile::Release)
}

/// Which build of the package a wheel holds.
#[derive(Debug, Clone, Copy)]
enum Profile {
    /// What a user installs: `maturin build --release`.
    Release,
    /// The dev profile under [`crate::cargo::linted`], whose build the test suite shares.
    Dev,
}

/// Builds the wheel (one wheel for CPython 3.10 and later, of `profile`'s build) and installs
/// it into the environment of `python`, replacing an earlier build; the release wheel is what a
/// user gets from `pip install crates/vts-env-py`, the same code built as the tests are.
fn install(root: &Path, python: &Path, profile: Profile) -> Result<()> {
    let out = root.join(WHEELS);
    // Only this build's wheel is left to install.
    for wheel in wheels(&out)? {
        std::fs::remove_file(&wheel).with_context(|| format!("removing {}", wheel.display()))?;
    }
    let maturin = python.with_file_name("maturin");
    let mut build = Command::new(&maturin);
    match profile {
        Profile::Release => build.args(["build", "--release"]),
        // The dev profile, whose settings the test profile shares (so the suite's build serves
        // it), under the suite's clippy. Not `--profile test`: maturin builds through `cargo
        // rustc`, where that name still means "compile the unit tests".
        Profile::Dev => build.arg("build").envs(crate::cargo::linted()),
    };
    build
        .arg("--manifest-path")
        .arg(root.join(CRATE).join("Cargo.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--interpreter")
        .arg(python)
        .current_dir(root);
    status(&mut build, "maturin build")?;
    let found = wheels(&out)?;
    let [wheel] = found.as_slice() else {
        bail!(
            "maturin build left no single vts_env wheel in {}",
            out.display()
        );
    };
    let mut pip = Command::new(python);
    pip.args([
        "-m",
        "pip",
        "install",
        "--no-deps",
        "--force-reinstall",
        "--disable-pip-version-check",
        "--quiet",
    ])
    .arg(wheel);
    status(&mut pip, "pip install")?;
    eprintln!(
        "py: installed {} into {}",
        wheel.display(),
        python.display()
    );
    Ok(())
}

/// Builds and installs the package (in the dev profile, which the Rust tests' build serves),
/// makes sure of the `vts` binary that build made, and runs the package's tests
/// (`crates/vts-env-py/tests`, pytest) with the binary's path in `VTS_BIN` for the comparison
/// with `vts rollout`.
pub fn test(root: &Path) -> Result<()> {
    let python = python::run(root)?;
    // `target/debug/vts` as the suite's build left it (cli's tests need it): a `cargo build -p
    // cli` of its own would resolve features for cli alone and compile dozens of crates again.
    // Before the wheel, whose build configures pyo3 for its interpreter (after it, this build
    // would compile pyo3 and what uses it once more).
    crate::repeat::build_test_binaries(root)?;
    install(root, &python, Profile::Dev)?;
    let mut pytest = Command::new(&python);
    pytest
        .args(["-m", "pytest"])
        .arg(root.join(CRATE).join("tests"))
        .env("VTS_BIN", root.join("target/debug/vts"))
        .current_dir(root.join(CRATE));
    status(&mut pytest, "the Python tests of vts-env-py (pytest)")
}

/// The `vts_env` wheels in `dir` (none if `dir` does not exist).
fn wheels(dir: &Path) -> Result<Vec<PathBuf>> {
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry?.path();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default();
        if name.starts_with("vts_env-") && name.ends_with(".whl") {
            found.push(path);
        }
    }
    Ok(found)
}

/// Runs `command`, failing with `what` when it cannot start or exits unsuccessfully.
fn status(command: &mut Command, what: &str) -> Result<()> {
    eprintln!("$ {what}");
    let status = command
        .status()
        .with_context(|| format!("starting {what}"))?;
    if !status.success() {
        bail!("{what} failed ({status})");
    }
    Ok(())
}
