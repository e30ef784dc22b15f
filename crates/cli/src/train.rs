//! `vts train`: a new run or a resumed one, its loop of steps, evaluations and checkpoints, and
//! its `status` file.

use std::fs;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, anyhow};
use baselines::{Algo, EnvKind, PendulumSection, Preset, TrainError, Trainer};
use clap::Args;
use clap::builder::RangedU64ValueParser;
use toml::Value;
use tracing::{info, info_span, warn};
use tracing_indicatif::span_ext::IndicatifSpanExt;
use vts_run::files::{CHECKPOINT, CONFIG, DAMAGED_CHECKPOINT, METRICS, PREVIOUS_CHECKPOINT};
use vts_run::{MetricsRow, MetricsWriter, Status};

use crate::Failure;
use crate::board::Board;
use crate::envs::CliEnv;
use crate::logging::{init_logging, timestamp};
use crate::rundir::{self, RunLock};
use crate::steplog::StepLog;

/// Arguments of `vts train`.
#[derive(Args)]
pub struct TrainArgs {
    /// The algorithm: moseac, seac, ctco, sac-20hz or sac-60hz.
    #[arg(long, value_parser = crate::parse_algo, required_unless_present = "resume")]
    algo: Option<Algo>,
    /// Where the values come from: paper (the paper as written, configs/<algo>.toml) or
    /// published (the authors' code as it ran, configs/published/<algo>.toml laid over it).
    #[arg(long, value_parser = crate::parse_preset, default_value = "paper")]
    preset: Preset,
    /// The environment: kinematics (the paper's task, configs/<algo>.toml) or pendulum
    /// (Gymnasium's Pendulum-v1, configs/pendulum/<algo>.toml, for moseac, seac and sac-20hz).
    /// A resumed run keeps its own (its config.toml's `[env] kind`).
    #[arg(long, value_parser = crate::envs::parse_kind, default_value = "kinematics", conflicts_with = "resume")]
    env_kind: EnvKind,
    /// A TOML file overriding the preset's values.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one key, as a dotted path: --set sac.actor_lr=2e-4 (repeatable, applied last).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Seed of the run, from 0 to 9223372036854775807 (the largest integer config.toml holds).
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=vts_run::protocol::MAX_SEED))]
    seed: Option<u64>,
    /// Environment steps to train for (at least 1, at most 9223372036854775807).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=vts_run::protocol::MAX_SEED))]
    steps: Option<u64>,
    /// The run directory (default runs/<env>__<algo>__<seed>__<timestamp>).
    #[arg(long)]
    run_dir: Option<PathBuf>,
    /// Threads for the gradient updates: 1 (repeats a run bit for bit), or 2 to split each batch
    /// between two threads (faster; the numbers differ in the last bits).
    #[arg(long, default_value_t = 1, value_parser = RangedU64ValueParser::<usize>::new().range(1..=2))]
    threads: usize,
    /// cpu or cuda.
    #[arg(long)]
    device: Option<String>,
    /// Environment steps between evaluations (at least 1, at most 9223372036854775807).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=vts_run::protocol::MAX_SEED))]
    eval_every: Option<u64>,
    /// Environment steps between checkpoints (at least 1, at most 9223372036854775807).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=vts_run::protocol::MAX_SEED))]
    checkpoint_every: Option<u64>,
    /// Gradient steps between the `train/` scalars of the run's TensorBoard file
    /// (events.out.tfevents.vts); 0 writes no TensorBoard file.
    #[arg(long, default_value_t = 100)]
    tensorboard_every: u64,
    /// Continue the run in this directory from its last checkpoint.
    #[arg(long, conflicts_with_all = ["algo", "preset", "config", "sets", "seed", "run_dir", "device"])]
    resume: Option<PathBuf>,
    /// For tests: after this environment step (and its checkpoint, if one is due), print
    /// `paused at step N` and wait for a signal, or for the line `continue` on standard input
    /// (then go on as if never paused), so a test can kill, interrupt or watch the run at a step
    /// of its choosing however loaded the machine is.
    #[arg(long, hide = true)]
    pause_at: Option<u64>,
    /// Write every training decision of this process to FILE as CSV (the task, the action, the
    /// task and shaped rewards, MOSEAC's alpha_m after the step): a replayable record of the
    /// reward stream. Off by default; it costs a line per step.
    #[arg(long, value_name = "FILE")]
    step_log: Option<PathBuf>,
}

/// Records the run's state in its `status` file; a failure to write it is logged, not fatal
/// (the run's checkpoint and metrics are what matter).
fn write_status(dir: &Path, status: &Status) {
    if let Err(e) = status.write(dir) {
        warn!("{e}");
    }
}

/// Loads the run's newest checkpoint; when it is damaged (or missing: a crash between the two
/// renames of a write), the one before it, with a note saying so for the log. The damaged file
/// is moved aside to `checkpoint.damaged.ckpt`, so the next write cannot make it the previous
/// checkpoint in place of the good one.
fn load_latest<C: CliEnv>(dir: &Path) -> Result<(Trainer<C>, Option<String>), Failure> {
    let newest = dir.join(CHECKPOINT);
    let previous = sac::previous_checkpoint(&newest);
    let why = match Trainer::resume(&newest) {
        Ok(trainer) => return Ok((trainer, None)),
        Err(TrainError::Sac(sac::SacError::Damaged { why, .. })) if previous.exists() => why,
        Err(_) if !newest.exists() => "it is missing".to_owned(),
        Err(e) => return Err(Failure::input(e)),
    };
    let trainer = Trainer::resume(&previous).map_err(|e| {
        Failure::input(anyhow!(
            "{}: {why}, and the previous checkpoint cannot be read either: {e}",
            newest.display()
        ))
    })?;
    if newest.exists() {
        let aside = dir.join(DAMAGED_CHECKPOINT);
        fs::rename(&newest, &aside)
            .with_context(|| format!("moving {} aside", newest.display()))?;
    }
    let note = format!(
        "{}: {why}; resuming from the previous checkpoint, {}, at step {}",
        newest.display(),
        previous.display(),
        trainer.env_steps()
    );
    Ok((trainer, Some(note)))
}

/// What a resume says when its checkpoint was written under another arithmetic than this
/// process's (another CPU, or another `VTS_HOST_SIMD`): the run goes on correctly, but its numbers
/// from here are not those an uninterrupted run would have given. `None` where they agree, for a
/// new run, and for a checkpoint that does not record it.
fn arithmetic_change<C: CliEnv>(trainer: &Trainer<C>) -> Option<String> {
    let saved = trainer.saved_arithmetic()?;
    let here = baselines::Arithmetic::here();
    (saved != &here).then(|| {
        format!(
            "the checkpoint was written under other arithmetic (products: {}; host loops: {}) \
             than this machine's (products: {}; host loops: {}): the run continues, but not bit \
             for bit as it would have where it was written",
            saved.products, saved.host_loops, here.products, here.host_loops
        )
    })
}

/// `vts train`.
pub fn train(args: TrainArgs) -> Result<(), Failure> {
    let kind = match &args.resume {
        Some(dir) => crate::envs::kind_of_run(dir)
            .map_err(|e| Failure::input(anyhow!("--resume {}: {e}", dir.display())))?,
        None => args.env_kind,
    };
    match kind {
        EnvKind::Kinematics => train_in::<vts_env::EnvConfig>(args),
        EnvKind::Pendulum => train_in::<PendulumSection>(args),
    }
}

/// `vts train` of a run of environment `C`.
fn train_in<C: CliEnv>(args: TrainArgs) -> Result<(), Failure> {
    if args.step_log.is_some() && C::KIND != EnvKind::Kinematics {
        return Err(Failure::input(anyhow!(
            "--step-log: its columns are the kinematics task's; a {} run has no step log",
            C::KIND.name()
        )));
    }
    // First, so that a path that cannot be written leaves no run directory behind.
    let step_log = args
        .step_log
        .as_deref()
        .map(StepLog::create)
        .transpose()
        .map_err(Failure::input)?;
    let (mut trainer, dir, wall_offset, lock, fallback) = if let Some(dir) = &args.resume {
        let ckpt = dir.join(CHECKPOINT);
        if !ckpt.exists() && !sac::previous_checkpoint(&ckpt).exists() {
            return Err(Failure::input(anyhow!(
                "--resume {}: no {CHECKPOINT} there (a run writes one every checkpoint_every steps)",
                dir.display()
            )));
        }
        let lock = rundir::lock(dir)?;
        let (mut trainer, fallback) = load_latest::<C>(dir)?;
        let mut cfg = trainer.config().clone();
        if let Some(steps) = args.steps {
            cfg.total_steps = steps;
        }
        if let Some(n) = args.eval_every {
            cfg.train.eval_every = n;
        }
        if let Some(n) = args.checkpoint_every {
            cfg.train.checkpoint_every = n;
        }
        trainer
            .set_schedule(
                cfg.total_steps,
                cfg.train.eval_every,
                cfg.train.checkpoint_every,
            )
            .map_err(Failure::input)?;
        // Refused before anything in the folder changes: an event file that cannot be continued.
        crate::board::check_resumable(dir, args.tensorboard_every).map_err(Failure::run)?;
        // The directory's config.toml says what the run now is (`--steps` may have extended it).
        vts_run::write_atomically(&dir.join(CONFIG), &trainer.config().to_toml())?;
        let wall = vts_run::truncate_metrics(&dir.join(METRICS), trainer.env_steps())?;
        (trainer, dir.clone(), wall, lock, fallback)
    } else {
        let algo = args.algo.expect("clap requires --algo without --resume");
        let mut extra: Vec<(&str, Value)> = Vec::new();
        let int = |v: u64| Value::Integer(v as i64);
        if let Some(seed) = args.seed {
            extra.push(("seed", int(seed)));
        }
        if let Some(steps) = args.steps {
            extra.push(("total_steps", int(steps)));
        }
        if let Some(n) = args.eval_every {
            extra.push(("train.eval_every", int(n)));
        }
        if let Some(n) = args.checkpoint_every {
            extra.push(("train.checkpoint_every", int(n)));
        }
        if let Some(d) = &args.device {
            d.parse::<sac::Device>()
                .map_err(|e| Failure::input(anyhow!("--device: {e}")))?;
            extra.push(("sac.device", Value::String(d.clone())));
        }
        let cfg = C::resolve(
            algo,
            args.preset,
            args.config.as_deref(),
            &args.sets,
            &extra,
        )
        .map_err(Failure::input)?;
        let trainer = Trainer::new(cfg).map_err(Failure::input)?;
        let dir = args.run_dir.clone().unwrap_or_else(|| {
            crate::runs_dir().join(format!(
                "{}__{algo}__{}__{}",
                C::KIND.name(),
                trainer.config().seed,
                timestamp()
            ))
        });
        fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        // Locked before the check, so two runs started on one new directory cannot both pass it.
        let lock = rundir::lock(&dir)?;
        let ckpt = dir.join(CHECKPOINT);
        if ckpt.exists() || sac::previous_checkpoint(&ckpt).exists() {
            return Err(Failure::input(anyhow!(
                "{} already holds a run; continue it with `vts train --resume {}` or choose another --run-dir",
                dir.display(),
                dir.display()
            )));
        }
        vts_run::write_atomically(&dir.join(CONFIG), &trainer.config().to_toml())?;
        MetricsWriter::create(&dir.join(METRICS))?;
        (trainer, dir, 0.0, lock, None)
    };
    // After config.toml is written, and on a resume too: the thread count is this process's
    // choice for its machine, not part of the run, so neither config.toml nor the checkpoint
    // keeps it (see `sac::SacConfig::threads`) and a resume takes `--threads` afresh.
    trainer.set_threads(args.threads).map_err(Failure::input)?;

    let bar = std::io::stderr().is_terminal();
    init_logging(&dir, bar).map_err(Failure::run)?;
    if let Some(note) = fallback {
        warn!("{note}");
    }
    if let Some(note) = arithmetic_change(&trainer) {
        warn!("{note}");
    }
    let board = match Board::open(
        &dir,
        &trainer,
        args.resume.is_some(),
        args.tensorboard_every,
    ) {
        Ok(board) => board,
        Err(e) => {
            // Said in `status` too, so that the report and `xtask experiments` see the cause
            // rather than a run still "running".
            write_status(&dir, &Status::Failed(format!("{e:#}")));
            return Err(Failure::run(e));
        }
    };
    write_status(&dir, &Status::Running);
    let run_args = RunArgs {
        wall_offset,
        bar,
        pause_at: args.pause_at,
        step_log,
    };
    // Held until the status below is written.
    let mut lock = lock;
    match run(&mut trainer, &dir, run_args, board, &mut lock) {
        Ok(Finish::Done) => {
            write_status(&dir, &Status::Finished);
            info!(dir = %dir.display(), "finished");
            Ok(())
        }
        Ok(Finish::Interrupted) => {
            write_status(&dir, &Status::Stopped);
            warn!(
                "stopped at step {} after writing a checkpoint",
                trainer.env_steps()
            );
            Ok(())
        }
        Err(e) => {
            // A run whose lock another process took is that process's to say anything about.
            if e.downcast_ref::<rundir::LockLost>().is_none() {
                write_status(&dir, &Status::Failed(format!("{e:#}")));
            }
            Err(Failure::run(e))
        }
    }
}

enum Finish {
    Done,
    Interrupted,
}

/// Writes the run's checkpoint, after making metrics.csv and the TensorBoard file durable up to
/// it (a checkpoint on the disk whose rows were not would resume past rows lost for good); a
/// failed write keeps the last good one, and says so.
fn save<C: CliEnv>(
    trainer: &Trainer<C>,
    dir: &Path,
    board: &mut Board,
    metrics: &mut MetricsWriter,
) -> Result<()> {
    let kept = || not_written(trainer.env_steps(), dir);
    metrics.sync().with_context(kept)?;
    board.flush().with_context(kept)?;
    trainer.save(&dir.join(CHECKPOINT)).with_context(kept)
}

/// What a failed checkpoint write leaves: the last good checkpoint, to resume from, or none.
fn not_written(step: u64, dir: &Path) -> String {
    if dir.join(CHECKPOINT).exists() || dir.join(PREVIOUS_CHECKPOINT).exists() {
        format!(
            "the checkpoint at step {step} was not written; the last good one is kept, and \
             `vts train --resume {}` continues from it once the cause is fixed",
            dir.display()
        )
    } else {
        format!(
            "the checkpoint at step {step} was not written, and the run has no earlier one: \
             it cannot resume; once the cause is fixed, start it again (in a new --run-dir, or \
             after removing {})",
            dir.display()
        )
    }
}

/// What `run` needs besides the trainer, its directory and its TensorBoard file.
struct RunArgs {
    /// Seconds of wall time the run had before this process (from metrics.csv).
    wall_offset: f64,
    /// Whether to draw a progress bar.
    bar: bool,
    pause_at: Option<u64>,
    step_log: Option<StepLog>,
}

fn run<C: CliEnv>(
    trainer: &mut Trainer<C>,
    dir: &Path,
    args: RunArgs,
    mut board: Board,
    // Checked before every step ([`RunLock::keep`]).
    lock: &mut RunLock,
) -> Result<Finish> {
    let RunArgs {
        wall_offset,
        bar,
        pause_at,
        mut step_log,
    } = args;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second Ctrl-C while the checkpoint is written is ignored: the first one is honoured.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let cfg = trainer.config().clone();
    let start = Instant::now();
    let mut metrics = MetricsWriter::append(&dir.join(METRICS))?;
    let span = info_span!("train", algo = %cfg.algo);
    if bar {
        span.pb_set_style(
            &indicatif::ProgressStyle::with_template(
                "{span_name} [{bar:30}] {pos}/{len} steps {per_sec} eta {eta} {msg}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        span.pb_set_length(cfg.total_steps);
        span.pb_set_position(trainer.env_steps());
    }
    let _guard = span.enter();
    info!(algo = %cfg.algo, seed = cfg.seed, steps = cfg.total_steps, from = trainer.env_steps(), dir = %dir.display(), "training");
    // What a bit-for-bit resume depends on besides the checkpoint: the arithmetic this machine
    // and this build choose (the same on a resume here, not always on another machine).
    let here = baselines::Arithmetic::here();
    info!(
        products = here.products,
        host_loops = here.host_loops,
        "arithmetic"
    );
    let tasks = trainer.eval_tasks();
    let mut last_eval = None;
    while !trainer.finished() {
        match lock.keep() {
            Ok(false) => {}
            Ok(true) => warn!(
                "the run's lock file was removed while this training ran; it is made and held again"
            ),
            Err(lost) => {
                // Their buffers would be flushed into files another process may write now.
                std::mem::forget(board);
                std::mem::forget(metrics);
                std::mem::forget(step_log);
                return Err(lost.into());
            }
        }
        if stop.load(Ordering::SeqCst) {
            save(trainer, dir, &mut board, &mut metrics)?;
            if let Some(log) = &mut step_log {
                log.flush()?;
            }
            return Ok(Finish::Interrupted);
        }
        let episode = trainer.episodes();
        let report = trainer.step()?;
        board.step(trainer, &report)?;
        if let Some(log) = &mut step_log {
            log.write(trainer, episode, &report)?;
        }
        let step = report.env_steps;
        if report.reward_changed
            && let Some((m, e)) = trainer.reward().alphas()
        {
            tracing::debug!(step, alpha_m = m, alpha_eps = e, "reward scheme changed");
        }
        let eval_due = step % cfg.train.eval_every == 0 || trainer.finished();
        if eval_due {
            let s = baselines::averages(&trainer.evaluate(&tasks)?);
            let (m, e) = trainer
                .reward()
                .alphas()
                .map_or((None, None), |(m, e)| (Some(m), Some(e)));
            let u = trainer.last_update();
            let row = MetricsRow {
                step,
                wall_time_s: wall_offset + start.elapsed().as_secs_f64(),
                alpha_m: m,
                alpha_eps: e,
                temperature: trainer.agent().alpha(),
                critic_loss: u.map(|u| u.critic_loss),
                actor_loss: u.map(|u| u.actor_loss),
                ..MetricsRow::default()
            }
            .with_averages(s);
            metrics.write(&row)?;
            board.eval(&row)?;
            last_eval = Some(s);
            let alpha = m.map_or_else(String::new, |m| format!(" alpha_m {m:.4}"));
            let msg = format!(
                "return {:.1} energy {:.1} time {:.2}s success {:.0}%{alpha}",
                s.avg_return,
                s.avg_energy,
                s.avg_time_s,
                100.0 * s.success_rate
            );
            if bar {
                span.pb_set_message(&msg);
            } else {
                info!(step, "{msg}");
            }
        }
        if step % cfg.train.checkpoint_every == 0 || trainer.finished() {
            save(trainer, dir, &mut board, &mut metrics)?;
            if let Some(log) = &mut step_log {
                log.flush()?;
            }
        }
        if bar {
            span.pb_set_position(step);
        }
        if pause_at == Some(step) {
            eprintln!("paused at step {step}");
            let go_on = Arc::new(AtomicBool::new(false));
            {
                let go_on = go_on.clone();
                // Left blocked on its read if no line comes: the process ends without it.
                std::thread::spawn(move || {
                    for line in std::io::stdin().lines() {
                        if line.is_ok_and(|l| l.trim() == "continue") {
                            go_on.store(true, Ordering::SeqCst);
                            return;
                        }
                    }
                });
            }
            while !stop.load(Ordering::SeqCst) && !go_on.load(Ordering::SeqCst) {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
        }
    }
    if let Some(s) = last_eval {
        info!(?s, "final evaluation");
    }
    // Plain stderr, whatever the log filter: the end-to-end tests read it to know that a second
    // update thread ran, since the numbers cannot tell on every CPU.
    eprintln!(
        "update jobs run on the second thread: {}",
        trainer.agent().worker_jobs()
    );
    Ok(Finish::Done)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_checkpoint_says_whether_there_is_one_to_resume_from() {
        let dir = std::env::temp_dir().join(format!("vts-not-written-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let first = not_written(1000, &dir);
        assert!(
            first.contains("no earlier one: it cannot resume"),
            "{first}"
        );
        std::fs::write(dir.join(PREVIOUS_CHECKPOINT), b"ckpt").unwrap();
        let later = not_written(2000, &dir);
        assert!(later.contains("the last good one is kept"), "{later}");
        assert!(later.contains("--resume"), "{later}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
