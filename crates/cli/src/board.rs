//! The run's TensorBoard event file: what `vts train` logs there, under which tags, and when.
//!
//! Tags follow Stable-Baselines3's where it has one:
//!
//! | tag | when | value |
//! |---|---|---|
//! | `rollout/ep_rew`, `rollout/ep_task_rew` | as each training episode ends | its shaped and task return |
//! | `rollout/ep_len`, `rollout/ep_time_s` | as each training episode ends | its actions (the paper's energy) and seconds |
//! | `train/critic_loss`, `train/actor_loss` | every `--tensorboard-every` gradient steps | the last update's losses |
//! | `train/ent_coef`, `train/log_prob` | the same | SAC's temperature, the policy's mean log-probability |
//! | `train/alpha_m`, `train/alpha_eps` | the same (MOSEAC) | the adaptive reward's two coefficients |
//! | `train/n_updates` | the same | gradient steps so far |
//! | `eval/mean_reward`, `eval/mean_task_reward`, `eval/mean_ep_length`, `eval/mean_time_s`, `eval/success_rate`, `eval/crash_rate` | every evaluation | metrics.csv's evaluation columns |
//!
//! Every step is the environment step, so curves from runs of different update rates line up. The
//! file is flushed with every checkpoint; a resumed run drops what was logged after its
//! checkpoint and logs it again, so no step appears twice.

use std::path::Path;

use anyhow::{Context, Result};
use baselines::{EnvSpec, StepReport, TaskOf, Trainer};
use vts_run::MetricsRow;
use vts_tensorboard::EventWriter;

/// The event file of a run being trained, or nothing when TensorBoard logging is off.
pub struct Board {
    out: Option<EventWriter>,
    every: u64,
    logged_updates: u64,
}

/// Fails, changing nothing, when a resume of the run in `dir` that logs to TensorBoard
/// (`every` > 0) could not continue its event file: called before the resume changes anything
/// else in the folder.
pub fn check_resumable(dir: &Path, every: u64) -> Result<()> {
    let path = dir.join(vts_run::files::EVENTS);
    if every > 0 {
        EventWriter::check_resumable(&path).with_context(|| cannot_continue(&path))?;
    }
    Ok(())
}

fn cannot_continue(path: &Path) -> String {
    format!(
        "the run's TensorBoard file cannot be continued: move {} aside to resume without the \
         curves it holds",
        path.display()
    )
}

/// The trainer's step as an event file's step.
fn trainer_step<C: EnvSpec>(trainer: &Trainer<C>) -> i64 {
    i64::try_from(trainer.env_steps()).unwrap_or(i64::MAX)
}

impl Board {
    /// Opens the event file in `dir` for `trainer`: a fresh file for a new run, or the existing
    /// one cut at the trainer's step for a resumed one. `every` is the number of gradient steps
    /// between `train/` scalars; 0 writes no file (and still cuts a resumed run's at the step).
    pub fn open<C: EnvSpec>(
        dir: &Path,
        trainer: &Trainer<C>,
        resumed: bool,
        every: u64,
    ) -> Result<Self> {
        let path = dir.join(vts_run::files::EVENTS);
        let out = match (every, resumed) {
            // Off for this life: the file of an earlier one is still cut at the checkpoint, so
            // that a later life that logs again does not leave the dropped steps' records in it.
            (0, true) => {
                if path.exists()
                    && let Err(e) = EventWriter::resume(&path, trainer_step(trainer))
                {
                    tracing::warn!("{e}; TensorBoard logging is off, so the file is left as it is");
                }
                None
            }
            (0, false) => None,
            (_, false) => Some(EventWriter::create(&path)?),
            (_, true) => Some(
                EventWriter::resume(&path, trainer_step(trainer))
                    .with_context(|| cannot_continue(&path))?,
            ),
        };
        Ok(Self {
            out,
            every,
            logged_updates: trainer.agent().updates(),
        })
    }

    /// Logs what one training step produced: the episode it ended, and the learner's state when
    /// another `every` gradient steps have passed.
    pub fn step<C: EnvSpec>(
        &mut self,
        trainer: &Trainer<C>,
        report: &StepReport<TaskOf<C>>,
    ) -> Result<()> {
        let Some(out) = &mut self.out else {
            return Ok(());
        };
        let step = report.env_steps;
        if let Some(ep) = &report.episode {
            out.scalars(
                step,
                &[
                    ("rollout/ep_rew", ep.shaped_return),
                    ("rollout/ep_task_rew", ep.task_return),
                    ("rollout/ep_len", ep.steps as f64),
                    ("rollout/ep_time_s", ep.elapsed),
                ],
            )?;
        }
        let updates = trainer.agent().updates();
        if report.updated && updates / self.every > self.logged_updates / self.every {
            self.logged_updates = updates;
            if let Some(u) = trainer.last_update() {
                let mut values = vec![
                    ("train/critic_loss", u.critic_loss),
                    ("train/actor_loss", u.actor_loss),
                    ("train/ent_coef", u.alpha),
                    ("train/log_prob", u.log_prob),
                    ("train/n_updates", updates as f64),
                ];
                if let Some((m, e)) = trainer.reward().alphas() {
                    values.extend([("train/alpha_m", m), ("train/alpha_eps", e)]);
                }
                out.scalars(step, &values)?;
            }
        }
        Ok(())
    }

    /// Logs an evaluation, the row just written to metrics.csv.
    pub fn eval(&mut self, row: &MetricsRow) -> Result<()> {
        let Some(out) = &mut self.out else {
            return Ok(());
        };
        out.scalars(
            row.step,
            &[
                ("eval/mean_reward", row.avg_return),
                ("eval/mean_task_reward", row.avg_task_return),
                ("eval/mean_ep_length", row.avg_energy),
                ("eval/mean_time_s", row.avg_time_s),
                ("eval/success_rate", row.success_rate),
                ("eval/crash_rate", row.crash_rate),
            ],
        )?;
        Ok(())
    }

    /// Makes everything logged so far durable; called with every checkpoint.
    pub fn flush(&mut self) -> Result<()> {
        if let Some(out) = &mut self.out {
            out.flush()?;
        }
        Ok(())
    }
}
