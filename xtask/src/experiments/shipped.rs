//! The main job's first step: the trained policies that ship with the repository, evaluated on
//! this machine before anything trains, so that the report opens with the paper's comparison
//! from converged policies and says whether this machine reproduces the committed evaluation
//! (the format and the comparison are `vts_report::shipped`'s).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result};
use vts_report::{
    SHIPPED, ShippedFailure, ShippedManifest, ShippedPolicy, load_shipped, shipped_summary,
};
use vts_run::protocol::{EVAL_SEED, EVAL_TASKS};

/// Where the repository ships its converged policies, relative to the workspace.
pub const DEFAULT_SOURCE: &str = "docs/results/paper-budget/policies";

/// Evaluates every `<algo>.safetensors` of `source` with `vts eval --policy` into
/// `<out>/shipped/`, beside a copy of the committed `<algo>.eval.csv`, records it in
/// `shipped.json` and prints the comparison and each reproduction check. `<out>/shipped/` is
/// made afresh, so a report never shows an earlier invocation's policies. A policy that cannot
/// be read or evaluated is reported and left out; none of this stops the matrix.
pub fn evaluate(root: &Path, vts: &Path, source: &Path, out: &Path) -> Result<()> {
    let folder = out.join(SHIPPED);
    clear(out)?;
    let shown = source.strip_prefix(root).map_or_else(
        |_| source.display().to_string(),
        |p| p.display().to_string(),
    );
    let files = match policy_files(source) {
        Ok(files) if !files.is_empty() => files,
        Ok(_) => {
            eprintln!(
                "shipped policies: none in {shown}; the report starts with this matrix's runs"
            );
            return Ok(());
        }
        Err(why) => {
            eprintln!(
                "shipped policies: {shown}: {why}; the report starts with this matrix's runs"
            );
            return Ok(());
        }
    };
    std::fs::create_dir_all(&folder)
        .with_context(|| format!("cannot create {}", folder.display()))?;
    eprintln!(
        "shipped policies: evaluating {} file(s) of {shown} on {EVAL_TASKS} tasks (seed {EVAL_SEED})",
        files.len()
    );
    let mut policies = Vec::new();
    let mut failed = Vec::new();
    for file in files {
        match evaluate_one(vts, &file, &folder) {
            Ok(p) => policies.push(p),
            Err(e) => {
                eprintln!("error: shipped policy {}: {e:#}", file.display());
                failed.push(ShippedFailure {
                    file: file_name(&file),
                    error: format!("{e:#}"),
                });
            }
        }
    }
    let manifest = ShippedManifest {
        source: shown,
        tasks: EVAL_TASKS,
        seed: EVAL_SEED,
        policies,
        failed,
    };
    manifest.save(out)?;
    let mut notes = Vec::new();
    if let Some(s) = load_shipped(out, &mut notes) {
        for line in shipped_summary(&s) {
            eprintln!("{line}");
        }
        let why = s.not_reproduced();
        if !why.is_empty() {
            let rule = "warning: ============================================================";
            eprintln!("\n{rule}\nwarning: the shipped result was NOT reproduced on this machine:");
            for w in why {
                eprintln!("warning:   {w}");
            }
            eprintln!("warning: (see above and the report's first section)\n{rule}\n");
        }
    }
    for n in notes {
        eprintln!("shipped policies: {n}");
    }
    Ok(())
}

/// Removes `<out>/shipped/`, so that a skipped or failed step leaves no earlier record behind.
pub fn clear(out: &Path) -> Result<()> {
    let folder = out.join(SHIPPED);
    if folder.exists() {
        std::fs::remove_dir_all(&folder)
            .with_context(|| format!("cannot remove {}", folder.display()))?;
    }
    Ok(())
}

/// A file's name, as the record and the report show it.
fn file_name(file: &Path) -> String {
    file.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The `.safetensors` files of `source`, by name.
fn policy_files(source: &Path) -> Result<Vec<PathBuf>, String> {
    let entries = std::fs::read_dir(source).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => "no folder there".to_owned(),
        _ => e.to_string(),
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .collect();
    files.sort();
    Ok(files)
}

/// One policy: its metadata, `vts eval --policy` into `<folder>/<stem>.eval.csv`, and the
/// committed `<stem>.eval.csv` beside the file copied to `<folder>/<stem>.committed.eval.csv`.
fn evaluate_one(vts: &Path, file: &Path, folder: &Path) -> Result<ShippedPolicy> {
    let info = vts_policy::PolicyFile::read(file)
        .map_err(anyhow::Error::msg)?
        .info;
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let eval = format!("{stem}.eval.csv");
    let output = Command::new(vts)
        .arg("eval")
        .arg("--policy")
        .arg(file)
        .args(["--tasks", &EVAL_TASKS.to_string()])
        .args(["--seed", &EVAL_SEED.to_string()])
        .arg("--out")
        .arg(folder.join(&eval))
        .output()
        .with_context(|| format!("running {} eval", vts.display()))?;
    if !output.status.success() {
        anyhow::bail!(
            "vts eval --policy failed: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let committed = file.with_file_name(&eval);
    let committed_eval = if committed.is_file() {
        let name = format!("{stem}.committed.eval.csv");
        std::fs::copy(&committed, folder.join(&name))
            .with_context(|| format!("cannot copy {}", committed.display()))?;
        Some(name)
    } else {
        None
    };
    Ok(ShippedPolicy {
        file: file_name(file),
        algorithm: info.algorithm,
        env_step: info.env_step,
        seed: training_seed(&info.config_toml)
            .with_context(|| format!("{}: its run configuration", file.display()))?,
        commit: info.commit,
        eval,
        committed_eval,
    })
}

/// The `seed` of a policy file's run configuration (the TOML of its run's `config.toml`).
fn training_seed(config_toml: &str) -> Result<u64> {
    let table: toml::Table = config_toml.parse().context("not TOML")?;
    match table.get("seed") {
        Some(toml::Value::Integer(seed)) => {
            u64::try_from(*seed).with_context(|| format!("seed = {seed} is not a seed"))
        }
        Some(other) => anyhow::bail!("seed = {other} is not an integer"),
        None => anyhow::bail!("it names no seed"),
    }
}

#[cfg(test)]
mod tests {
    use super::training_seed;

    #[test]
    fn the_seed_is_read_from_the_run_configuration() {
        assert_eq!(
            training_seed("algo = \"seac\"\nseed = 2\n[env]\nmass = 20.0\n").unwrap(),
            2
        );
        assert!(training_seed("algo = \"seac\"\n").is_err());
        assert!(training_seed("seed = -1\n").is_err());
        assert!(training_seed("seed = \"1\"\n").is_err());
    }
}
