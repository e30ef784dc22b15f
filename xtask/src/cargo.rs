//! Running cargo itself from a task: the same cargo that runs xtask, in the workspace root.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};

/// Runs cargo in the workspace root, failing with the command line when it fails.
pub fn run(root: &Path, args: &[&str]) -> Result<()> {
    run_with_env(root, args, &[])
}

/// [`run`] with the variables `envs` set in cargo's environment (and so its children's) alone.
pub fn run_with_env(root: &Path, args: &[&str], envs: &[(&str, &str)]) -> Result<()> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let shown: String = envs.iter().map(|(k, v)| format!("{k}={v} ")).collect();
    eprintln!("$ {shown}cargo {}", args.join(" "));
    let status = Command::new(cargo)
        .args(args)
        .envs(envs.iter().copied())
        .current_dir(root)
        .status()
        .with_context(|| format!("starting cargo {}", args.join(" ")))?;
    if !status.success() {
        bail!("cargo {} failed ({status})", args.join(" "));
    }
    Ok(())
}

/// The variables under which the tests' builds lint as they compile: clippy's driver wraps
/// rustc for the workspace's own crates (as `cargo clippy` itself does, `RUSTC_WORKSPACE_WRAPPER`)
/// with `-D warnings` (clippy's `CLIPPY_ARGS`, its arguments joined by `__CLIPPY_HACKERY__`),
/// so one build both compiles the tests and runs clippy over them, instead of a second pass that
/// type-checks every dependency again. The dependencies are compiled as without it; the
/// workspace's crates carry the wrapper in their hashes, so every test build of xtask
/// (`test`, `--cpu-levels`, `--repeat`, `fuzz`, the Python tests' `vts`) uses these same
/// variables and shares one build.
pub fn linted() -> Vec<(&'static str, String)> {
    // The driver of the toolchain that runs this cargo (rustup's proxy otherwise).
    let driver = std::env::var_os("CARGO")
        .map(std::path::PathBuf::from)
        .map(|cargo| cargo.with_file_name("clippy-driver"))
        .filter(|d| d.exists())
        .map_or_else(
            || "clippy-driver".to_owned(),
            |d| d.to_string_lossy().into_owned(),
        );
    vec![
        ("RUSTC_WORKSPACE_WRAPPER", driver),
        (
            "CLIPPY_ARGS",
            "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__".to_owned(),
        ),
    ]
}
