//! `cargo xtask setup`: make libtorch 2.15 available to the build, idempotently.
//!
//! The order: `LIBTORCH` if the user set it; else a Python that already has `torch==2.15.*`; else a
//! project-local virtual environment `.venv` with `torch==2.15.0` from PyPI. Whichever wins is
//! linked at `.libtorch`, which `.cargo/config.toml` hands to torch-sys and which the crates that
//! link libtorch put in their binaries' rpath.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

/// The libtorch version tch 0.27 is built against.
const TORCH_VERSION: &str = "2.15";

/// Where the provisioned libtorch is linked, relative to the workspace root.
pub const LINK: &str = ".libtorch";

/// Provisions libtorch and returns the directory `.libtorch` points at.
pub fn run(root: &Path) -> Result<PathBuf> {
    let link = root.join(LINK);
    let torch = if let Some(user) = user_libtorch(root) {
        check(&user)
            .with_context(|| format!("LIBTORCH={} is not a usable libtorch", user.display()))?;
        user
    } else if check(&link).is_ok() {
        let target = std::fs::canonicalize(&link)?;
        eprintln!(
            "libtorch {TORCH_VERSION}: already set up at {}",
            target.display()
        );
        return Ok(target);
    } else if let Some(found) = python_torch("python3") {
        found
    } else {
        install_venv(root)?
    };
    relink(&link, &torch)?;
    eprintln!(
        "libtorch {TORCH_VERSION}: {} (linked at {LINK})",
        torch.display()
    );
    Ok(torch)
}

/// `LIBTORCH` as the user set it: cargo sets it to our own link for every `cargo run`, so only a
/// different value is the user's.
fn user_libtorch(root: &Path) -> Option<PathBuf> {
    let value = PathBuf::from(std::env::var_os("LIBTORCH")?);
    let ours = root.join(LINK);
    (value != ours && value != Path::new(LINK)).then_some(value)
}

/// Checks that `dir` holds a libtorch of the right version.
fn check(dir: &Path) -> Result<()> {
    let lib = dir.join("lib");
    if !lib.join("libtorch_cpu.so").exists() && !lib.join("libtorch_cpu.dylib").exists() {
        bail!("{} has no lib/libtorch_cpu.so", dir.display());
    }
    if !dir.join("include").join("torch").exists() {
        bail!("{} has no include/torch headers", dir.display());
    }
    if let Some(version) = version_of(dir)
        && !version.starts_with(&format!("{TORCH_VERSION}."))
    {
        bail!(
            "{} is libtorch {version}; moseac-rs needs {TORCH_VERSION}.x",
            dir.display()
        );
    }
    Ok(())
}

/// The version of a libtorch directory: `build-version` (the C++ distribution) or `version.py`
/// (a Python wheel).
fn version_of(dir: &Path) -> Option<String> {
    if let Ok(v) = std::fs::read_to_string(dir.join("build-version")) {
        return Some(v.trim().to_owned());
    }
    let py = std::fs::read_to_string(dir.join("version.py")).ok()?;
    py.lines()
        .find_map(|l| l.strip_prefix("__version__"))
        .map(|rest| {
            rest.trim_start_matches([' ', '=', ':'])
                .trim()
                .trim_matches(['\'', '"'])
                .to_owned()
        })
}

/// The `torch` directory of `python` when it has torch 2.15.
fn python_torch(python: &str) -> Option<PathBuf> {
    let out = Command::new(python)
        .args([
            "-c",
            "import os, torch; print(torch.__version__); print(os.path.dirname(torch.__file__))",
        ])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?;
    let mut lines = text.lines();
    let version = lines.next()?;
    let dir = PathBuf::from(lines.next()?);
    (version.starts_with(&format!("{TORCH_VERSION}.")) && check(&dir).is_ok()).then_some(dir)
}

fn install_venv(root: &Path) -> Result<PathBuf> {
    let venv = root.join(".venv");
    let python = venv.join("bin").join("python");
    if let Some(found) = python
        .exists()
        .then(|| python_torch(python.to_str()?))
        .flatten()
    {
        return Ok(found);
    }
    if !python.exists() {
        eprintln!(
            "libtorch: creating a virtual environment at {}",
            venv.display()
        );
        let ok = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .context("running python3 -m venv: moseac-rs needs Python 3.10+ to fetch libtorch (or set LIBTORCH to a libtorch 2.15 directory)")?
            .success();
        if !ok {
            bail!(
                "python3 -m venv {} failed (on Debian: apt-get install python3-venv), or set LIBTORCH to a libtorch 2.15 directory",
                venv.display()
            );
        }
    }
    eprintln!(
        "libtorch: installing torch==2.15.0 from PyPI into {} (about 4 GB with its CUDA libraries; a few minutes)",
        venv.display()
    );
    let ok = Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--progress-bar",
            "on",
            "torch==2.15.0",
        ])
        .status()
        .context("running pip")?
        .success();
    if !ok {
        bail!(
            "pip install torch==2.15.0 failed; see pip's output above (or set LIBTORCH to a libtorch 2.15 directory)"
        );
    }
    python_torch(python.to_str().context("venv path is not UTF-8")?)
        .context("torch was installed but its directory does not hold a usable libtorch 2.15")
}

fn relink(link: &Path, target: &Path) -> Result<()> {
    if link.symlink_metadata().is_ok() {
        std::fs::remove_file(link).with_context(|| format!("removing old {}", link.display()))?;
    }
    #[cfg(unix)]
    std::os::unix::fs::symlink(target, link)
        .with_context(|| format!("linking {} -> {}", link.display(), target.display()))?;
    #[cfg(not(unix))]
    bail!(
        "only Unix-like systems are supported; set LIBTORCH and link {} by hand",
        link.display()
    );
    Ok(())
}
