//! The project's Python: `.venv` with the packages of `python/requirements.txt`, for the tests
//! that read TensorBoard's files and drive the Gymnasium environment.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

/// The pinned requirements, relative to the workspace root.
pub const REQUIREMENTS: &str = "python/requirements.txt";

/// The interpreter of the project's virtual environment, relative to the workspace root. The tests
/// look for it here.
pub const PYTHON: &str = ".venv/bin/python";

/// Makes `.venv` hold every pinned requirement, idempotently, and returns its interpreter.
pub fn run(root: &Path) -> Result<PathBuf> {
    let python = root.join(PYTHON);
    let venv = root.join(".venv");
    if !python.exists() {
        eprintln!(
            "python: creating a virtual environment at {}",
            venv.display()
        );
        let ok = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .context("running python3 -m venv: the tests need Python 3.10+")?
            .success();
        if !ok {
            bail!(
                "python3 -m venv {} failed (on Debian: apt-get install python3-venv)",
                venv.display()
            );
        }
    }
    let requirements = root.join(REQUIREMENTS);
    let text = std::fs::read_to_string(&requirements)
        .with_context(|| format!("reading {}", requirements.display()))?;
    let pins: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    if missing(&python, &pins)?.is_empty() {
        eprintln!(
            "python: {} packages already installed in {}",
            pins.len(),
            venv.display()
        );
        return Ok(python);
    }
    eprintln!(
        "python: installing {} into {}",
        pins.join(" "),
        venv.display()
    );
    let ok = Command::new(&python)
        .args(["-m", "pip", "install", "--progress-bar", "off", "-r"])
        .arg(&requirements)
        .status()
        .context("running pip")?
        .success();
    if !ok {
        bail!(
            "pip install -r {} failed; see pip's output above",
            requirements.display()
        );
    }
    let left = missing(&python, &pins)?;
    if !left.is_empty() {
        bail!(
            "pip finished but {} are still not installed",
            left.join(", ")
        );
    }
    Ok(python)
}

/// The pins `name==version` that `python` does not have at exactly that version.
fn missing<'a>(python: &Path, pins: &[&'a str]) -> Result<Vec<&'a str>> {
    let out = Command::new(python)
        .args([
            "-m",
            "pip",
            "list",
            "--format=freeze",
            "--disable-pip-version-check",
        ])
        .output()
        .with_context(|| format!("running {} -m pip list", python.display()))?;
    if !out.status.success() {
        bail!("{} -m pip list failed", python.display());
    }
    let installed: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(normalise)
        .collect();
    Ok(pins
        .iter()
        .copied()
        .filter(|pin| !installed.contains(&normalise(pin)))
        .collect())
}

/// `Stable_Baselines3==2.9.2` and `stable-baselines3==2.9.2` are one package to pip.
fn normalise(pin: &str) -> String {
    pin.trim().to_lowercase().replace('_', "-")
}

#[cfg(test)]
mod tests {
    use super::normalise;

    #[test]
    fn names_compare_as_pip_compares_them() {
        assert_eq!(
            normalise("Stable_Baselines3==2.9.2"),
            normalise("stable-baselines3==2.9.2")
        );
        assert_ne!(normalise("numpy==2.4.6"), normalise("numpy==2.4.5"));
    }
}
