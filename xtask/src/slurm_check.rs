//! `cargo xtask slurm-check`: the script of `experiments --emit slurm` under a real Slurm.
//!
//! On the one-node cluster that `scripts/slurm-local.sh` brings up on this machine, it submits a
//! two-run matrix (MOSEAC and SEAC, seed 0) at a small budget. While they train it stops the
//! MOSEAC task as the time limit does (SIGINT to its steps, as `--signal=INT@...` sends it), so
//! that the run checkpoints and the task requeues itself, and kills the SEAC task outright
//! (SIGKILL to its processes, as a node failure would; `scancel` would send SIGTERM first, which
//! `vts train` also answers with a checkpoint). Once the array has ended it submits the script again,
//! which must resume the killed run and skip the finished one. Then both runs must be finished
//! and evaluated, their `metrics.csv` without a repeated step and equal, but for the wall time,
//! to the same runs trained without interruption (the same script run as plain bash processes,
//! at the same time as the cluster's), their `eval.csv` identical, and `cargo xtask report`
//! must collect them.
//!
//! The small budget comes from a wrapper around `vts` given to `sbatch` as `VTS=...`, which the
//! script allows: it changes a fresh `vts train`'s `--steps` and adds a few `--set` overrides,
//! so the script under test is byte for byte the one `experiments` writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use vts_run::{MetricsRow, Status, files};

use cluster::{Cleanup, Slurm, note_states, submit, wait_for};

mod cluster;

/// The arguments of `cargo xtask slurm-check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The check's results folder, cleared first [default: <temp>/vts-slurm-check].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Use this vts binary instead of building `cargo build --release -p cli`.
    #[arg(long)]
    pub vts: Option<PathBuf>,
    /// Environment steps per run: enough for the check to catch each run between its first
    /// checkpoints and its end.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1000..))]
    pub steps: u64,
    /// Seconds to wait for each phase (the array's end, a run's progress) before failing.
    #[arg(long, default_value_t = 900)]
    pub timeout: u64,
}

/// The `--set` overrides the wrapper adds to a fresh run: learning soon, a training evaluation
/// (one `metrics.csv` row) every 50 steps, a checkpoint every 250, so that the killed run has
/// rows past its last checkpoint that the resume must drop, and a small replay buffer, so that
/// a checkpoint is quick to write.
const OVERRIDES: [(&str, &str); 5] = [
    ("train.random_steps", "300"),
    ("train.learning_starts", "300"),
    ("train.eval_every", "50"),
    ("train.checkpoint_every", "250"),
    ("sac.buffer_capacity", "10000"),
];

/// The run the check stops with SIGINT, as the time limit does; it must requeue itself.
const STOPPED: &str = "moseac__seed0";

/// The run the check kills with SIGKILL; it must resume when the script is submitted again.
const KILLED: &str = "seac__seed0";

/// The check's verdicts, printed as they are reached.
#[derive(Default)]
struct Verdicts {
    failed: Vec<String>,
    passed: usize,
}

impl Verdicts {
    fn check(&mut self, ok: bool, what: impl Into<String>) {
        let what = what.into();
        if ok {
            eprintln!("PASS {what}");
            self.passed += 1;
        } else {
            eprintln!("FAIL {what}");
            self.failed.push(what);
        }
    }
}

/// The rows of a `metrics.csv`, in file order, with `wall_time_s` set to 0 (the one value a
/// resumed run cannot repeat).
fn metrics_rows(path: &Path) -> Result<Vec<MetricsRow>> {
    Ok(vts_run::read_metrics(path)?
        .into_iter()
        .map(|r| MetricsRow {
            wall_time_s: 0.0,
            ..r
        })
        .collect())
}

/// The `step` of each row.
fn steps_of(rows: &[MetricsRow]) -> Vec<u64> {
    rows.iter().map(|r| r.step).collect()
}

/// The last step a run's `metrics.csv` records, 0 before its first row.
fn last_step(run: &Path) -> u64 {
    vts_run::last_metrics_step(&run.join(files::METRICS)).unwrap_or(0)
}

/// The step the last `vts train` of a run started from, as its log says (`from=N`).
fn resumed_from(run: &Path) -> Option<u64> {
    let log = read(&run.join(files::STDOUT_LOG));
    let tail = log.rsplit_once(" from=")?.1;
    tail.split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

/// The run folders of an emitted script, in array-task order.
fn run_dirs(script: &str) -> Vec<PathBuf> {
    script
        .lines()
        .skip_while(|l| *l != "RUN_DIRS=(")
        .skip(1)
        .take_while(|l| *l != ")")
        .map(|l| PathBuf::from(l.trim().trim_matches('\'')))
        .collect()
}

/// The `vts` the check submits: the real one at the check's budget. A fresh `vts train` gets
/// `--steps steps` and [`OVERRIDES`]; under Slurm (`SLURM_JOB_ID` set), a fresh run whose
/// `--run-dir` ends in one of `pauses`' names also gets `--pause-at` its step, so that it stops
/// there and waits for the check's signal, however loaded the machine is. The reference runs,
/// outside Slurm, run straight through.
fn wrapper(vts: &Path, steps: u64, pauses: &[(&str, u64)]) -> String {
    let sets: Vec<String> = OVERRIDES
        .iter()
        .map(|(k, v)| format!("--set {k}={v}"))
        .collect();
    let cases: String = pauses
        .iter()
        .map(|(name, at)| format!("    */{name}) args+=(--pause-at {at}) ;;\n"))
        .collect();
    format!(
        r#"#!/bin/bash
# Written by `cargo xtask slurm-check`: vts at the check's budget. A fresh `vts train` gets
# --steps {steps} and the overrides below (a later --set wins), and under Slurm a pause at the
# step where the check interrupts it; the rest passes through.
set -euo pipefail
fresh=0
[ "${{1:-}}" = train ] && fresh=1
args=()
dir=
while [ $# -gt 0 ]; do
  case "$1" in
  --steps) args+=(--steps {steps}); shift 2 ;;
  --resume) fresh=0; args+=("$1"); shift ;;
  --run-dir) dir="$2"; args+=("$1" "$2"); shift 2 ;;
  *) args+=("$1"); shift ;;
  esac
done
if [ $fresh = 1 ]; then
  args+=({sets})
  if [ -n "${{SLURM_JOB_ID:-}}" ]; then
    case "$dir" in
{cases}    esac
  fi
fi
exec '{vts}' "${{args[@]}}"
"#,
        sets = sets.join(" "),
        vts = vts.display().to_string().replace('\'', r"'\''"),
    )
}

/// Whether the run has stopped at `step` under `--pause-at` (vts says so on stderr, which the
/// script appends to the run's `stdout.log`).
fn paused_at(run: &Path, step: u64) -> bool {
    read(&run.join(files::STDOUT_LOG))
        .lines()
        .any(|l| l.trim() == format!("paused at step {step}"))
}

/// Writes an executable file.
fn write_executable(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))?;
    }
    Ok(())
}

/// Runs this xtask binary with `args`, its output going to `log`.
fn xtask(args: &[&str], log: &Path) -> Result<()> {
    let file = std::fs::File::create(log)?;
    let status = Command::new(std::env::current_exe().context("locating xtask")?)
        .args(args)
        .stdout(file.try_clone()?)
        .stderr(file)
        .status()
        .with_context(|| format!("starting cargo xtask {}", args.join(" ")))?;
    if !status.success() {
        bail!(
            "cargo xtask {} failed ({status}); see {}",
            args.join(" "),
            log.display()
        );
    }
    Ok(())
}

/// The text of a file, or "" when it cannot be read.
fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// Runs `cargo xtask slurm-check`: each step below in turn, every verdict printed as it is
/// reached and all of them summed up at the end.
pub fn run(root: &Path, args: Args) -> Result<()> {
    let clock = Clock(Instant::now());
    let timeout = Duration::from_secs(args.timeout);
    let slurm = start_cluster(root, &clock)?;
    let vts = match &args.vts {
        Some(v) => std::fs::canonicalize(v).with_context(|| format!("--vts {}", v.display()))?,
        None => {
            clock.phase("building vts: cargo build --release -p cli");
            crate::experiments::build_vts(root)?
        }
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("vts-slurm-check"));
    let out = std::path::absolute(&out)?;
    clear(&slurm, &out, timeout)?;
    let (int_at, kill_at) = (args.steps * 3 / 10, args.steps * 7 / 20);
    let tiny = write_wrappers(&out, &vts, args.steps, int_at, kill_at)?;
    let matrix = emit_matrix(&out, &vts, &clock)?;
    let mut check = Check {
        slurm: &slurm,
        clock,
        timeout,
        path: format!(
            "{}:{}",
            out.join("bin").display(),
            std::env::var("PATH").unwrap_or_default()
        ),
        out,
        tiny,
        vts,
        steps: args.steps,
        matrix,
        verdicts: Verdicts::default(),
    };
    let mut cleanup = Cleanup {
        slurm: &slurm,
        jobs: Vec::new(),
        children: Vec::new(),
    };
    check.start_reference(&mut cleanup)?;
    let job = check.submit(&mut cleanup)?;
    check.clock.phase(&format!(
        "submitted: sbatch slurm.sh with VTS={} (array job {job}, {} steps per run)",
        check.tiny.display(),
        check.steps
    ));
    let interrupted = check.interrupt(&job, int_at, kill_at)?;
    check.first_array(&job, &interrupted)?;
    check.resubmission(&mut cleanup)?;
    check.clock.phase("waiting for the reference runs");
    for child in &mut cleanup.children {
        let ok = child.wait()?;
        check
            .verdicts
            .check(ok.success(), format!("a reference run completed ({ok})"));
    }
    cleanup.children.clear();
    check.compare_with_reference();
    check.report();
    check.verdict()
}

/// Seconds since the check started, for its progress lines.
struct Clock(Instant);

impl Clock {
    fn phase(&self, what: &str) {
        eprintln!(
            "slurm-check [{:>5.1} s] {what}",
            self.0.elapsed().as_secs_f64()
        );
    }
}

/// Starts the one-node cluster of `scripts/slurm-local.sh` and returns its client side.
fn start_cluster(root: &Path, clock: &Clock) -> Result<Slurm> {
    clock.phase("starting the local cluster: scripts/slurm-local.sh start");
    let script = root.join("scripts").join("slurm-local.sh");
    let ok = Command::new("bash")
        .arg(&script)
        .arg("start")
        .status()
        .context("starting bash")?;
    if !ok.success() {
        bail!("{} start failed ({ok})", script.display());
    }
    let env = Command::new("bash").arg(&script).arg("env").output()?;
    let env = String::from_utf8_lossy(&env.stdout);
    let conf = env
        .trim()
        .strip_prefix("export SLURM_CONF=")
        .with_context(|| format!("{} env printed {env:?}", script.display()))?;
    Ok(Slurm {
        conf: PathBuf::from(conf),
    })
}

/// Cancels the jobs of an earlier check still writing into `out` (they would spoil this one),
/// waits for them to end, and empties the folder.
fn clear(slurm: &Slurm, out: &Path, timeout: Duration) -> Result<()> {
    let script_path = out.join("slurm.sh");
    let mut earlier = Vec::new();
    for line in slurm.output("squeue", &["-h", "-o", "%F %o"])?.lines() {
        if let Some((job, cmd)) = line.split_once(' ')
            && Path::new(cmd.trim()) == script_path
            && !earlier.contains(&job.to_owned())
        {
            eprintln!("slurm-check: cancelling job {job} of an earlier check");
            slurm.output("scancel", &[job])?;
            earlier.push(job.to_owned());
        }
    }
    wait_for("the earlier check's jobs to end", timeout, || {
        earlier
            .iter()
            .try_fold(true, |all, job| Ok(all && slurm.ended(job)?))
    })?;
    if out.exists() {
        std::fs::remove_dir_all(out).with_context(|| format!("cannot clear {}", out.display()))?;
    }
    std::fs::create_dir_all(out.join("bin"))?;
    Ok(())
}

/// Writes `out/bin/vts` (the [`wrapper`] at the check's budget, pausing the two runs where they
/// are interrupted) and `out/bin/srun` (which runs its command, for the reference runs outside
/// Slurm); returns the wrapper's path.
fn write_wrappers(
    out: &Path,
    vts: &Path,
    steps: u64,
    int_at: u64,
    kill_at: u64,
) -> Result<PathBuf> {
    let tiny = out.join("bin").join("vts");
    write_executable(
        &tiny,
        &wrapper(vts, steps, &[(STOPPED, int_at), (KILLED, kill_at)]),
    )?;
    write_executable(&out.join("bin").join("srun"), "#!/bin/sh\nexec \"$@\"\n")?;
    Ok(tiny)
}

/// The two runs of the emitted matrix: their folders and array task numbers.
struct Matrix {
    stopped: PathBuf,
    stopped_task: usize,
    killed: PathBuf,
    killed_task: usize,
}

/// Emits the matrix's script twice, into `out` (for Slurm) and `out/reference` (for the
/// uninterrupted runs), and finds the two runs in it.
fn emit_matrix(out: &Path, vts: &Path, clock: &Clock) -> Result<Matrix> {
    clock.phase(&format!(
        "writing the matrix: cargo xtask experiments --emit slurm --algos moseac,seac --out {}",
        out.display()
    ));
    let vts_arg = vts.display().to_string();
    for dir in [out.to_owned(), out.join("reference")] {
        xtask(
            &[
                "experiments",
                "--emit",
                "slurm",
                "--algos",
                "moseac,seac",
                "--seeds",
                "1",
                "--out",
                &dir.display().to_string(),
                "--vts",
                &vts_arg,
            ],
            &dir.with_extension("emit.log"),
        )?;
    }
    let script_path = out.join("slurm.sh");
    let dirs = run_dirs(&read(&script_path));
    let task_of = |name: &str| dirs.iter().position(|d| d.ends_with(name));
    let (Some(stopped_task), Some(killed_task)) = (task_of(STOPPED), task_of(KILLED)) else {
        bail!(
            "{} does not list {STOPPED} and {KILLED}",
            script_path.display()
        );
    };
    Ok(Matrix {
        stopped: dirs[stopped_task].clone(),
        stopped_task,
        killed: dirs[killed_task].clone(),
        killed_task,
    })
}

/// What the interruptions did: the steps at which the two runs were stopped, and the states
/// squeue showed for the stopped task.
struct Interrupted {
    int_step: u64,
    kill_step: u64,
    states: Vec<String>,
}

/// The check under way: where it works, what it submits, and its verdicts.
struct Check<'a> {
    slurm: &'a Slurm,
    clock: Clock,
    timeout: Duration,
    out: PathBuf,
    /// `PATH` with `out/bin` first, for the reference runs' `srun`.
    path: String,
    tiny: PathBuf,
    vts: PathBuf,
    steps: u64,
    matrix: Matrix,
    verdicts: Verdicts,
}

impl Check<'_> {
    /// Starts the uninterrupted reference runs: the same script outside Slurm, as plain bash
    /// processes, at the same time as the cluster's.
    fn start_reference(&self, cleanup: &mut Cleanup<'_>) -> Result<()> {
        let reference = self.out.join("reference");
        self.clock.phase(&format!(
            "training the reference runs without Slurm or interruption, in {}",
            reference.display()
        ));
        for task in [self.matrix.stopped_task, self.matrix.killed_task] {
            let log = std::fs::File::create(reference.join(format!("task-{task}.log")))?;
            let mut command = Command::new("bash");
            #[cfg(unix)]
            {
                // A group of its own, so that an early end of the check can stop it all.
                use std::os::unix::process::CommandExt as _;
                command.process_group(0);
            }
            let child = command
                .arg(reference.join("slurm.sh"))
                .env("PATH", &self.path)
                .env("VTS", &self.tiny)
                .env("SLURM_ARRAY_TASK_ID", task.to_string())
                .stdin(Stdio::null())
                .stdout(log.try_clone()?)
                .stderr(log)
                .spawn()
                .context("starting bash")?;
            cleanup.children.push(child);
        }
        Ok(())
    }

    /// Submits the script, and remembers the job for cancelling if the check ends early.
    fn submit(&self, cleanup: &mut Cleanup<'_>) -> Result<String> {
        let job = submit(self.slurm, &self.out, &self.tiny)?;
        cleanup.jobs.push(job.clone());
        Ok(job)
    }

    /// The two interruptions: SIGINT past 30% of the budget, SIGKILL past 35% (not a checkpoint
    /// step, so that rows past the last checkpoint are left behind for the resume to drop). Each
    /// run pauses at its step (`--pause-at`, set by the wrapper) and waits for the signal.
    fn interrupt(&self, job: &str, int_at: u64, kill_at: u64) -> Result<Interrupted> {
        let Matrix {
            stopped,
            stopped_task,
            killed,
            killed_task,
        } = &self.matrix;
        let (mut int_step, mut kill_step) = (None, None);
        let stopped_id = format!("{job}_{stopped_task}");
        let killed_id = format!("{job}_{killed_task}");
        // The states squeue shows for the stopped task: it must be pending again after running.
        let mut states = Vec::new();
        wait_for(
            "both runs to reach the steps at which they are interrupted",
            self.timeout,
            || {
                note_states(self.slurm, job, &stopped_id, &mut states)?;
                for run in [stopped, killed] {
                    match Status::read(run) {
                        Status::Finished => bail!(
                            "{} finished before it could be interrupted: raise --steps",
                            run.display()
                        ),
                        Status::Failed(_) => bail!(
                            "{} failed; see {}",
                            run.display(),
                            run.join(files::STDOUT_LOG).display()
                        ),
                        _ => {}
                    }
                }
                if self.slurm.ended(job)? {
                    bail!(
                        "array job {job} ended before both runs were interrupted; see {}",
                        self.out.join("runs").display()
                    );
                }
                if int_step.is_none() && paused_at(stopped, int_at) {
                    self.slurm
                        .output("scancel", &["--signal=INT", &stopped_id])?;
                    int_step = Some(int_at);
                    self.clock.phase(&format!(
                        "sent SIGINT to the steps of task {stopped_id} ({STOPPED}) at step \
                         {int_at}, as --signal=INT@... does before the time limit"
                    ));
                }
                if kill_step.is_none() && paused_at(killed, kill_at) {
                    let pids = self.slurm.kill_all(&killed_id)?;
                    kill_step = Some(kill_at);
                    self.clock.phase(&format!(
                        "killed task {killed_id} ({KILLED}) at step {kill_at} with SIGKILL to \
                         its {pids} processes (batch shell, srun, vts), as a node failure would"
                    ));
                }
                Ok(int_step.is_some() && kill_step.is_some())
            },
        )?;
        Ok(Interrupted {
            int_step: int_step.unwrap_or_default(),
            kill_step: kill_step.unwrap_or_default(),
            states,
        })
    }

    /// Waits for the first array to end: the stopped run must have requeued itself, resumed and
    /// finished; the killed one must be left running, with a checkpoint.
    fn first_array(&mut self, job: &str, interrupted: &Interrupted) -> Result<()> {
        let Matrix {
            stopped,
            stopped_task,
            killed,
            ..
        } = &self.matrix;
        let stopped_id = format!("{job}_{stopped_task}");
        let mut states = interrupted.states.clone();
        // The stopped task requeues itself: it is pending again before it runs to the end.
        wait_for("the array to end", self.timeout, || {
            note_states(self.slurm, job, &stopped_id, &mut states)?;
            self.slurm.ended(job)
        })?;
        self.clock.phase(&format!("array job {job} ended"));
        let log0 = read(
            &self
                .out
                .join("runs")
                .join(format!("slurm-{job}_{stopped_task}.out")),
        );
        let killed_rows_left = last_step(killed);
        self.verdicts.check(
            Status::read(stopped) == Status::Finished
                && stopped.join(files::EVAL).exists()
                && log0.contains(&format!("requeueing task {stopped_task}"))
                && log0.contains(", restart 1): ")
                && states
                    .iter()
                    .skip_while(|s| *s != "RUNNING")
                    .any(|s| s == "PENDING"),
            format!(
                "{STOPPED}: stopped by SIGINT at step {}, checkpointed, requeued itself ({}), \
                 resumed (restart 1), finished and evaluated in the same submission",
                interrupted.int_step,
                states.join(" -> ")
            ),
        );
        self.verdicts.check(
            Status::read(killed) == Status::Running && killed.join(files::CHECKPOINT).exists(),
            format!(
                "{KILLED}: killed at step {}, left with status '{}' (must be 'running'), a \
                 checkpoint and metrics.csv up to step {killed_rows_left}",
                interrupted.kill_step,
                Status::read(killed).label()
            ),
        );
        Ok(())
    }

    /// Submits the script again: the finished run must be skipped, the killed one resumed from
    /// its checkpoint, finished and evaluated.
    fn resubmission(&mut self, cleanup: &mut Cleanup<'_>) -> Result<()> {
        let job = self.submit(cleanup)?;
        self.clock
            .phase(&format!("submitted the script again (array job {job})"));
        wait_for("the second array to end", self.timeout, || {
            self.slurm.ended(&job)
        })?;
        self.clock.phase(&format!("array job {job} ended"));
        let Matrix {
            stopped_task,
            killed,
            killed_task,
            ..
        } = &self.matrix;
        let log = |task: &usize| {
            read(
                &self
                    .out
                    .join("runs")
                    .join(format!("slurm-{job}_{task}.out")),
            )
        };
        let (log_stopped, log_killed) = (log(stopped_task), log(killed_task));
        self.verdicts.check(
            log_stopped.contains("training finished, skipped")
                && !log_stopped.contains("resuming from its checkpoint"),
            format!("resubmitted, {STOPPED} (finished) is skipped"),
        );
        self.verdicts.check(
            log_killed.contains("resuming from its checkpoint")
                && Status::read(killed) == Status::Finished
                && killed.join(files::EVAL).exists(),
            format!(
                "resubmitted, {KILLED} resumes from its checkpoint (at step {}), finishes and is \
                 evaluated",
                resumed_from(killed).map_or("?".into(), |s| s.to_string())
            ),
        );
        Ok(())
    }

    /// Both runs' `metrics.csv` must have no step twice and equal the uninterrupted runs' but
    /// for the wall time, and their `eval.csv` must be the same.
    fn compare_with_reference(&mut self) {
        let reference = self.out.join("reference");
        for run in [&self.matrix.stopped, &self.matrix.killed] {
            let name = run.file_name().unwrap_or_default().to_string_lossy();
            let reference_run = reference.join("runs").join(&*name);
            let rows = metrics_rows(&run.join(files::METRICS)).unwrap_or_default();
            let steps = steps_of(&rows);
            let increasing = steps.windows(2).all(|w| w[0] < w[1]);
            let reference_rows =
                metrics_rows(&reference_run.join(files::METRICS)).unwrap_or_default();
            self.verdicts.check(
                increasing && steps.last() == Some(&self.steps),
                format!(
                    "{name}: metrics.csv has {} rows, steps strictly increasing (no step twice) \
                     up to {}",
                    rows.len(),
                    steps.last().copied().unwrap_or_default()
                ),
            );
            let differs = rows
                .iter()
                .zip(&reference_rows)
                .position(|(a, b)| a != b)
                .or((rows.len() != reference_rows.len())
                    .then_some(rows.len().min(reference_rows.len())));
            self.verdicts.check(
                differs.is_none() && !rows.is_empty(),
                match differs {
                    None => format!(
                        "{name}: metrics.csv equals the uninterrupted run's but for wall_time_s"
                    ),
                    Some(i) => format!(
                        "{name}: metrics.csv differs from the uninterrupted run's ({}) from row \
                         {} on",
                        reference_run.display(),
                        i + 1
                    ),
                },
            );
            let eval = read(&run.join(files::EVAL));
            self.verdicts.check(
                !eval.is_empty() && eval == read(&reference_run.join(files::EVAL)),
                format!(
                    "{name}: eval.csv ({} tasks) equals the uninterrupted run's",
                    eval.lines().count().saturating_sub(1)
                ),
            );
        }
    }

    /// `cargo xtask report` must collect the matrix and name both runs.
    fn report(&mut self) {
        self.clock.phase(&format!(
            "collecting: cargo xtask report {}",
            self.out.display()
        ));
        let report_log = self.out.join("report.log");
        let report = xtask(
            &[
                "report",
                &self.out.display().to_string(),
                "--vts",
                &self.vts.display().to_string(),
            ],
            &report_log,
        );
        let md = read(&self.out.join("report.md"));
        let names = |run: &str| {
            md.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .any(|w| w == run)
        };
        self.verdicts.check(
            report.is_ok() && names(STOPPED) && names(KILLED),
            format!(
                "cargo xtask report wrote {} naming both runs",
                self.out.join("report.md").display()
            ),
        );
        if let Err(e) = report {
            eprintln!("  {e:#}");
        }
    }

    /// The summary line, and an error listing what failed.
    fn verdict(&self) -> Result<()> {
        let v = &self.verdicts;
        eprintln!(
            "slurm-check: {} in {:.0} s ({} passed, {} failed); results in {}; the cluster stays \
             up (scripts/slurm-local.sh stop)",
            if v.failed.is_empty() { "PASS" } else { "FAIL" },
            self.clock.0.elapsed().as_secs_f64(),
            v.passed,
            v.failed.len(),
            self.out.display()
        );
        if !v.failed.is_empty() {
            bail!("slurm-check failed:\n  {}", v.failed.join("\n  "));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_rows_zero_the_wall_time() {
        let dir = std::env::temp_dir().join(format!("xtask-slurm-check-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join(files::METRICS);
        let mut w = vts_run::MetricsWriter::create(&f).unwrap();
        for (step, wall) in [(50, 0.1), (100, 0.2)] {
            w.write(&MetricsRow {
                step,
                wall_time_s: wall,
                avg_return: -3.0,
                ..MetricsRow::default()
            })
            .unwrap();
        }
        let rows = metrics_rows(&f).unwrap();
        assert!(
            rows.iter()
                .all(|r| r.wall_time_s == 0.0 && r.avg_return == -3.0)
        );
        assert_eq!(steps_of(&rows), [50, 100]);
        assert_eq!(last_step(&dir), 100);
        assert_eq!(last_step(&dir.join("missing")), 0);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn run_dirs_are_read_in_task_order() {
        let script = "X=1\nRUN_DIRS=(\n  /r/runs/moseac__seed0\n  '/r r/runs/seac__seed0'\n)\nTRAIN=(\n  a\n)\n";
        assert_eq!(
            run_dirs(script),
            [
                PathBuf::from("/r/runs/moseac__seed0"),
                PathBuf::from("/r r/runs/seac__seed0")
            ]
        );
    }

    #[cfg(unix)]
    #[test]
    fn the_wrapper_sets_the_budget_of_fresh_runs_only() {
        let dir = std::env::temp_dir().join(format!("xtask-slurm-wrap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A stand-in vts that prints its arguments.
        let echo = dir.join("echo-args");
        write_executable(&echo, "#!/bin/sh\necho \"$@\"\n").unwrap();
        let wrap = dir.join("vts");
        write_executable(&wrap, &wrapper(&echo, 1500, &[("moseac__seed0", 450)])).unwrap();
        let run_in = |args: &[&str], slurm: bool| {
            let mut c = Command::new(&wrap);
            c.args(args).env_remove("SLURM_JOB_ID");
            if slurm {
                c.env("SLURM_JOB_ID", "7");
            }
            let out = c.output().unwrap();
            assert!(out.status.success());
            String::from_utf8(out.stdout).unwrap().trim().to_owned()
        };
        let run = |args: &[&str]| run_in(args, false);
        let fresh = run(&[
            "train", "--algo", "seac", "--steps", "12000", "--set", "a=1",
        ]);
        assert!(fresh.starts_with("train --algo seac --steps 1500 --set a=1 --set train."));
        assert!(fresh.ends_with("--set sac.buffer_capacity=10000"));
        assert_eq!(run(&["train", "--resume", "/r"]), "train --resume /r");
        assert_eq!(run(&["eval", "--run", "/r"]), "eval --run /r");
        // The pause: under Slurm, for the named run's fresh training only.
        let moseac = ["train", "--run-dir", "/o/runs/moseac__seed0"];
        assert!(run_in(&moseac, true).ends_with("--pause-at 450"));
        assert!(!run_in(&moseac, false).contains("--pause-at"));
        let seac = ["train", "--run-dir", "/o/runs/seac__seed0"];
        assert!(!run_in(&seac, true).contains("--pause-at"));
        let resume = ["train", "--resume", "/o/runs/moseac__seed0"];
        assert!(!run_in(&resume, true).contains("--pause-at"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
