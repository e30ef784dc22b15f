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
