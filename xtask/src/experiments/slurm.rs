//! `--emit slurm`: a Slurm job-array script with one array task per run.
//!
//! Each array task trains its run with the same `vts train` arguments `experiments` would use
//! (resuming it if a checkpoint exists, skipping training if it finished), then evaluates it.
//! The results land in the same folder layout, so `cargo xtask report DIR` collects them.

use std::path::Path;

use anyhow::{Context, Result};

use super::{Budget, PlannedRun, Profile};

/// Quotes one argument for bash: single quotes, with each `'` written as `'\''`.
fn quote(arg: &str) -> String {
    if !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        arg.to_owned()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

/// Joins arguments into one bash command line.
fn command_line(args: &[String]) -> String {
    args.iter().map(|a| quote(a)).collect::<Vec<_>>().join(" ")
}

/// A generous wall-time limit for one run: 50 environment steps per second (a third of what one
/// core manages with the paper's networks), plus half an hour for the evaluation, in whole hours.
fn time_limit(steps: u64) -> String {
    let hours = (steps as f64 / 50.0 / 3600.0 + 0.5).ceil().max(1.0) as u64;
    format!("{hours}:00:00")
}

/// The script's text.
fn script(
    out: &Path,
    vts: &Path,
    runs: &[PlannedRun],
    budget: &Budget,
    profile: Profile,
) -> String {
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!(
        "# The moseac-rs experiment matrix, profile {profile}: one array task per run.\n\
         # Written by `cargo xtask experiments --profile {profile} --emit slurm`; after every task\n\
         # has ended, collect the results with `cargo xtask report {}`.\n",
        quote(&out.display().to_string())
    ));
    s.push_str(&format!("#SBATCH --job-name=moseac-{profile}\n"));
    s.push_str(&format!(
        "#SBATCH --array=0-{}\n",
        runs.len().saturating_sub(1)
    ));
    s.push_str("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n#SBATCH --mem=8G\n");
    s.push_str(&format!(
        "#SBATCH --time={}  # an estimate: edit it for your cluster\n",
        time_limit(budget.steps)
    ));
    s.push_str(&format!(
        "#SBATCH --output={}\n",
        out.join("runs").join("slurm-%A_%a.out").display()
    ));
    s.push_str("set -euo pipefail\n\n");
    s.push_str(
        "# The vts binary: build it on the cluster with `cargo xtask setup && cargo build --release -p cli`.\n",
    );
    s.push_str(&format!(
        "VTS=\"${{VTS:-{}}}\"\n\n",
        vts.display().to_string().replace('"', "\\\"")
    ));
    s.push_str("RUN_DIRS=(\n");
    for r in runs {
        s.push_str(&format!("  {}\n", quote(&r.dir.display().to_string())));
    }
    s.push_str(")\n\n# The vts train arguments of each run, as `cargo xtask experiments` passes them.\nTRAIN=(\n");
    for r in runs {
        let args = super::train_args(r.algo, r.seed, &r.dir, budget);
        s.push_str(&format!("  {}\n", quote(&command_line(&args))));
    }
    s.push_str(")\n\n");
    let eval = super::eval_args(Path::new("$dir"), budget);
    // `$dir` is expanded by bash, so these arguments are written unquoted but for the path.
    let eval_line = eval
        .iter()
        .map(|a| {
            if a.starts_with("$dir") {
                format!("\"{a}\"")
            } else {
                quote(a)
            }
        })
        .collect::<Vec<_>>()
        .join(" ");
    s.push_str(&format!(
        r#"i="${{SLURM_ARRAY_TASK_ID:?run this script with sbatch, or set SLURM_ARRAY_TASK_ID}}"
dir="${{RUN_DIRS[$i]}}"
status="$(head -n 1 "$dir/status" 2>/dev/null || true)"
if [ "$status" = finished ]; then
  echo "$dir: training finished, skipped"
elif [ -f "$dir/checkpoint.ckpt" ]; then
  srun "$VTS" train --resume "$dir" --threads 1 >>"$dir/stdout.log" 2>&1
else
  rm -rf "$dir" && mkdir -p "$dir"
  eval "srun \"\$VTS\" ${{TRAIN[$i]}}" >>"$dir/stdout.log" 2>&1
fi
if [ ! -f "$dir/eval.csv" ]; then
  srun "$VTS" {eval_line} >>"$dir/stdout.log" 2>&1
  mv "$dir/eval.partial.csv" "$dir/eval.csv"
fi
"#
    ));
    s
}

/// Writes `<out>/slurm.sh` and prints how to submit it and collect the results.
pub(super) fn emit(
    out: &Path,
    vts: &Path,
    runs: &[PlannedRun],
    budget: &Budget,
    profile: Profile,
) -> Result<()> {
    let path = out.join("slurm.sh");
    std::fs::write(&path, script(out, vts, runs, budget, profile))
        .with_context(|| format!("cannot write {}", path.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))?;
    }
    let shown = quote(&out.display().to_string());
    println!(
        "wrote {}: a Slurm job array of {} task(s), one per run",
        path.display(),
        runs.len()
    );
    println!("1. build vts where the jobs run: cargo xtask setup && cargo build --release -p cli");
    println!(
        "   (the script uses {}; set VTS=/path/to/vts to use another)",
        vts.display()
    );
    println!("2. submit:  sbatch {}", quote(&path.display().to_string()));
    println!("3. when every task has ended, collect:  cargo xtask report {shown}");
    println!("   (resubmitting the script resumes interrupted runs and skips finished ones)");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_survives_bash() {
        assert_eq!(quote("sac.hidden=64"), "sac.hidden=64");
        assert_eq!(quote("sac.hidden=[64,64]"), "'sac.hidden=[64,64]'");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote(""), "''");
        assert_eq!(time_limit(3_000_000), "18:00:00");
        assert_eq!(time_limit(12_000), "1:00:00");
    }
}
