//! `--emit slurm`: a Slurm job-array script with one array task per run.
//!
//! Each array task trains its run with the same `vts train` arguments `experiments` would use
//! (resuming it if a checkpoint exists, skipping training if it finished), then evaluates it.
//! The results land in the same folder layout, so `cargo xtask report DIR` collects them.
//!
//! Near the time limit Slurm sends SIGINT to the job's steps (`--signal=INT@...`, not `B:INT`:
//! the signal goes straight to `vts train` inside its `srun` step, with no trap in the batch
//! shell and no reliance on how `srun` itself treats SIGINT). `vts train` writes a checkpoint,
//! records `stopped` in its `status` file and exits 0; the script then requeues its own array
//! task (`--requeue`), whose next start resumes the run. A task killed outright resumes when the
//! script is submitted again. `cargo xtask slurm-check` runs all of this under a real Slurm.

use std::path::Path;

use anyhow::{Context, Result};

use vts_report::Profile;

use super::plan::{self, PlannedRun};
use super::profile::Budget;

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

/// Seconds before the time limit at which Slurm sends SIGINT (`--signal=INT@...`). Writing a
/// checkpoint takes seconds (a few hundred MB at the paper's budget), but Slurm may send the
/// signal up to 60 seconds early or late (the resolution of its event loop, `man sbatch`), so
/// the margin is five minutes.
const SIGNAL_MARGIN_S: u64 = 300;

/// How many times a task requeues itself by default (`MAX_REQUEUES` overrides it at `sbatch`):
/// a guard against a loop when `--time` is set below [`SIGNAL_MARGIN_S`] and every start is
/// stopped at once.
const MAX_REQUEUES: u32 = 20;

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
        "#SBATCH --time={}  # an estimate: edit it for your cluster (keep it above 10 minutes)\n",
        time_limit(budget.steps)
    ));
    s.push_str(&format!(
        "# {SIGNAL_MARGIN_S} s before the limit, vts train gets SIGINT: it checkpoints and stops, and\n\
         # the task requeues itself to resume. Resubmitting the script also resumes every run.\n\
         #SBATCH --signal=INT@{SIGNAL_MARGIN_S}\n\
         #SBATCH --requeue\n\
         #SBATCH --open-mode=append\n"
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
        "VTS=\"${{VTS:-{}}}\"\n",
        vts.display().to_string().replace('"', "\\\"")
    ));
    s.push_str(&format!(
        "MAX_REQUEUES=\"${{MAX_REQUEUES:-{MAX_REQUEUES}}}\"\n\n"
    ));
    s.push_str("RUN_DIRS=(\n");
    for r in runs {
        s.push_str(&format!("  {}\n", quote(&r.dir.display().to_string())));
    }
    s.push_str(")\n\n# The vts train arguments of each run, as `cargo xtask experiments` passes them.\nTRAIN=(\n");
    for r in runs {
        let args = plan::train_args(r, budget);
        s.push_str(&format!("  {}\n", quote(&command_line(&args))));
    }
    s.push_str(")\n\n");
    let eval = plan::eval_args(Path::new("$dir"), budget);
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
restarts="${{SLURM_RESTART_COUNT:-0}}"
echo "$(date '+%F %T') task $i (job ${{SLURM_JOB_ID:-none}}, restart $restarts): $dir"
run_status() {{ head -n 1 "$dir/status" 2>/dev/null || true; }}
if [ "$(run_status)" = finished ]; then
  echo "$dir: training finished, skipped"
elif [ -f "$dir/checkpoint.ckpt" ] || [ -f "$dir/checkpoint.prev.ckpt" ]; then
  # vts train --resume falls back on the previous checkpoint if the newest is damaged or missing.
  echo "$dir: resuming from its checkpoint"
  srun "$VTS" train --resume "$dir" --threads 1 >>"$dir/stdout.log" 2>&1
else
  rm -rf "$dir" && mkdir -p "$dir"
  eval "srun \"\$VTS\" ${{TRAIN[$i]}}" >>"$dir/stdout.log" 2>&1
fi
case "$(run_status)" in
finished) ;;
stopped)
  # SIGINT (--signal above, or scancel --signal=INT) stopped training at a checkpoint.
  if [ "$restarts" -ge "$MAX_REQUEUES" ]; then
    echo "$dir: stopped after $restarts requeues (MAX_REQUEUES); submit the script again to resume" >&2
    exit 1
  fi
  echo "$dir: training stopped at a checkpoint; requeueing task $i to resume it"
  scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}"
  exit 0
  ;;
*)
  echo "$dir: training ended with status '$(run_status)'; see $dir/stdout.log" >&2
  exit 1
  ;;
esac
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
    println!(
        "   (a task near its time limit checkpoints and requeues itself; resubmitting the script \
         resumes interrupted runs and skips finished ones)"
    );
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

    /// The script of a two-run matrix (MOSEAC and SEAC, seed 0) into `out`.
    fn two_runs(out: &Path, vts: &Path) -> String {
        let runs: Vec<PlannedRun> = [vts_run::Algo::Moseac, vts_run::Algo::Seac]
            .into_iter()
            .map(|algo| PlannedRun {
                algo,
                seed: 0,
                point: vts_run::sweep::Point::default(),
                dir: out.join("runs").join(plan::run_name(algo, 0)),
                start: plan::Start::Fresh,
            })
            .collect();
        script(
            out,
            vts,
            &runs,
            &super::super::profile::budget(Profile::Quick),
            Profile::Quick,
        )
    }

    #[test]
    fn script_asks_for_sigint_before_the_limit_and_requeues() {
        let s = two_runs(Path::new("/scratch/m"), Path::new("/opt/vts"));
        let directives: Vec<&str> = s.lines().filter(|l| l.starts_with("#SBATCH")).collect();
        assert!(directives.contains(&"#SBATCH --array=0-1"));
        assert!(directives.contains(&"#SBATCH --signal=INT@300"));
        assert!(directives.contains(&"#SBATCH --requeue"));
        // A requeued task appends to its log instead of truncating the first attempt's.
        assert!(directives.contains(&"#SBATCH --open-mode=append"));
        // sbatch reads directives only up to the first command.
        let lines: Vec<&str> = s.lines().collect();
        let first_command = lines
            .iter()
            .position(|l| !l.is_empty() && !l.starts_with('#'))
            .unwrap();
        let last_directive = lines
            .iter()
            .rposition(|l| l.starts_with("#SBATCH"))
            .unwrap();
        assert!(last_directive < first_command);
        assert!(s.contains(r#"scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}""#));
        // The evaluation comes after the status check, so a stopped run is never evaluated.
        assert!(s.find("stopped)").unwrap() < s.find(" eval --run ").unwrap());
    }

    /// Runs the script as array task 0 of job 7 with fake `srun` (runs its command), `scontrol`
    /// (logs its arguments) and `vts` (logs its arguments; `train` writes `$FAKE_STATUS` to the
    /// run's status and a checkpoint, `eval` writes its output), returning the exit status.
    #[cfg(unix)]
    fn run_task(root: &Path, fake_status: &str, restarts: u32) -> bool {
        std::process::Command::new("bash")
            .arg(root.join("slurm.sh"))
            .env(
                "PATH",
                format!("{}:/usr/bin:/bin", root.join("bin").display()),
            )
            .env("SLURM_ARRAY_JOB_ID", "7")
            .env("SLURM_ARRAY_TASK_ID", "0")
            .env("SLURM_JOB_ID", "8")
            .env("SLURM_RESTART_COUNT", restarts.to_string())
            .env("MAX_REQUEUES", "3")
            .env("FAKE_STATUS", fake_status)
            .env("LOG", root.join("calls.log"))
            .output()
            .expect("bash runs")
            .status
            .success()
    }

    #[cfg(unix)]
    #[test]
    fn a_stopped_run_requeues_itself_and_a_resumed_one_is_evaluated() {
        use std::os::unix::fs::PermissionsExt as _;
        let root = std::env::temp_dir().join(format!("xtask-slurm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(root.join("bin")).unwrap();
        let fakes = [
            ("srun", "#!/bin/sh\nexec \"$@\"\n"),
            ("scontrol", "#!/bin/sh\necho \"scontrol $*\" >>\"$LOG\"\n"),
            (
                "vts",
                r#"#!/bin/bash
echo "vts $*" >>"$LOG"
cmd="$1"; shift
while [ $# -gt 0 ]; do
  case "$1" in
    --run-dir|--resume|--run) dir="$2"; shift ;;
    --out) out="$2"; shift ;;
  esac
  shift
done
if [ "$cmd" = train ]; then printf '%s\n' "$FAKE_STATUS" >"$dir/status"; : >"$dir/checkpoint.ckpt"; fi
if [ "$cmd" = eval ]; then echo tasks >"$out"; fi
"#,
            ),
        ];
        for (name, text) in fakes {
            let p = root.join("bin").join(name);
            std::fs::write(&p, text).unwrap();
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        std::fs::write(
            root.join("slurm.sh"),
            two_runs(&root, &root.join("bin").join("vts")),
        )
        .unwrap();
        let run = root.join("runs").join("moseac__seed0");
        let log = || std::fs::read_to_string(root.join("calls.log")).unwrap_or_default();

        // A fresh run stopped by SIGINT requeues its own task and is not evaluated.
        assert!(run_task(&root, "stopped", 0));
        assert!(log().contains("vts train --algo moseac --seed 0"));
        assert!(log().contains("scontrol requeue 7_0"));
        assert!(!run.join("eval.csv").exists());

        // The requeued task resumes it; once finished, it is evaluated and not requeued.
        std::fs::remove_file(root.join("calls.log")).unwrap();
        assert!(run_task(&root, "finished", 1));
        assert!(log().contains(&format!("vts train --resume {}", run.display())));
        assert!(!log().contains("scontrol"));
        assert!(run.join("eval.csv").exists());

        // Submitted again, the finished and evaluated run is skipped.
        std::fs::remove_file(root.join("calls.log")).unwrap();
        assert!(run_task(&root, "finished", 0));
        assert_eq!(log(), "");

        // Past MAX_REQUEUES a stopped run fails the task instead of requeueing it again.
        std::fs::write(run.join("status"), "stopped\n").unwrap();
        std::fs::remove_file(run.join("eval.csv")).unwrap();
        assert!(!run_task(&root, "stopped", 3));
        assert!(!log().contains("scontrol"));

        // A failed run fails the task and is not evaluated.
        assert!(!run_task(&root, "failed", 0));
        assert!(!log().contains("scontrol"));
        assert!(!run.join("eval.csv").exists());
        std::fs::remove_dir_all(&root).ok();
    }
}
