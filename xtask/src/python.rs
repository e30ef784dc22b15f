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
            .context("running python3 -m venv: the tests need Python 3.11+")?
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
    too_old(&python)?;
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

/// The oldest Python the tests run on: numpy 2.4 (pinned) needs 3.11, and the tests read TOML with
/// `tomllib` (3.11). The package itself (crates/vts-env-py) serves 3.10 and later.
const OLDEST: (u32, u32) = (3, 11);

/// Refuses, before anything is downloaded, a Python the tests cannot run on: the project's
/// `.venv` interpreter where it exists, else the `python3` that would create it. (Otherwise a
/// Python 3.10 fetches the 4 GB torch wheel into `.venv` before pip finds no numpy 2.4 for it.)
pub fn check_first(root: &Path) -> Result<()> {
    let venv = root.join(PYTHON);
    let python = if venv.exists() {
        venv
    } else {
        PathBuf::from("python3")
    };
    too_old(&python)
}

/// Fails, naming the version found and the one needed, where `python` is older than [`OLDEST`]
/// (pip would otherwise say only that no numpy 2.4.6 exists for it).
fn too_old(python: &Path) -> Result<()> {
    let out = Command::new(python)
        .args(["-c", "import sys; print(*sys.version_info[:2])"])
        .output()
        .with_context(|| {
            format!(
                "running {}: the tests need Python {}.{} or later",
                python.display(),
                OLDEST.0,
                OLDEST.1
            )
        })?;
    let text = String::from_utf8_lossy(&out.stdout);
    let found = parse_version(&text)
        .with_context(|| format!("{} printed {text:?} for its version", python.display()))?;
    if found < OLDEST {
        bail!(
            "{} is Python {}.{}; the tests need Python {}.{} or later (numpy 2.4, tomllib): \
             put a newer python3 first on PATH (and remove .venv if it was made with this one)",
            python.display(),
            found.0,
            found.1,
            OLDEST.0,
            OLDEST.1
        );
    }
    Ok(())
}

/// `"3 11\n"` (what [`too_old`] asks the interpreter to print) as `(3, 11)`.
fn parse_version(text: &str) -> Option<(u32, u32)> {
    let mut parts = text.split_whitespace().map(str::parse::<u32>);
    match (parts.next(), parts.next(), parts.next()) {
        (Some(Ok(major)), Some(Ok(minor)), None) => Some((major, minor)),
        _ => None,
    }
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
    use super::{OLDEST, normalise, parse_version};

    #[test]
    fn the_interpreters_version_is_read_and_compared_as_numbers() {
        assert_eq!(parse_version("3 11\n"), Some((3, 11)));
        assert_eq!(parse_version("3 9"), Some((3, 9)));
        assert!(parse_version("3 9").unwrap() < OLDEST);
        assert!(parse_version("3 10").unwrap() < OLDEST);
        assert!(parse_version("3 12").unwrap() >= OLDEST);
        assert!(parse_version("4 0").unwrap() >= OLDEST);
        assert_eq!(parse_version("3.11"), None);
        assert_eq!(parse_version(""), None);
        assert_eq!(parse_version("3 11 2"), None);
    }

    #[test]
    fn names_compare_as_pip_compares_them() {
        assert_eq!(
            normalise("Stable_Baselines3==2.9.2"),
            normalise("stable-baselines3==2.9.2")
        );
        assert_ne!(normalise("numpy==2.4.6"), normalise("numpy==2.4.5"));
    }
}
