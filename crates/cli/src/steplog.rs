//! `vts train --step-log FILE`: every training decision as one CSV row, enough to replay the run's
//! environment steps and its reward stream elsewhere (the Python `MoseacReward` test replays one
//! on `vts/Kinematics-v0` and must give the same rewards and alpha_m bit for bit).
//!
//! | column | what |
//! |---|---|
//! | `step` | the environment step in training, from 1 |
//! | `episode` | episodes finished before this decision (its episode's index, from 0) |
//! | `agent_x` .. `obstacle_y` | the task of the episode (m) |
//! | `duration` | the commanded duration (s) |
//! | `force_x`, `force_y` | the force held (N, before the environment's clamp); empty for CTCO |
//! | `task_reward`, `reward` | the task reward R_t and the shaped reward the learner stored |
//! | `terminated`, `truncated` | how the decision left the episode |
//! | `alpha_m`, `alpha_eps` | MOSEAC's coefficients after the step's trend check; empty for others |
//!
//! Numbers are written as the shortest decimals that read back to the same f64. The file holds
//! the steps of one `vts train` process: created anew (a resumed run's log starts at the step
//! after its checkpoint), and flushed with every checkpoint and at the end.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use baselines::{StepReport, TaskOf, Trainer};

use crate::envs::CliEnv;

/// The column names, in order.
const HEADER: &str = "step,episode,agent_x,agent_y,goal_x,goal_y,obstacle_x,obstacle_y,\
duration,force_x,force_y,task_reward,reward,terminated,truncated,alpha_m,alpha_eps";

/// An open step log.
pub struct StepLog {
    path: PathBuf,
    out: BufWriter<File>,
}

impl StepLog {
    /// Creates (or empties) the log at `path` and writes its header.
    pub fn create(path: &Path) -> Result<Self> {
        let file = File::create(path)
            .with_context(|| format!("--step-log {}: cannot create it", path.display()))?;
        let mut log = Self {
            path: path.to_owned(),
            out: BufWriter::new(file),
        };
        writeln!(log.out, "{HEADER}").map_err(|e| log.error(e))?;
        Ok(log)
    }

    /// Writes the row of the step `report` describes; `episode` is the number of episodes that
    /// had finished before it. Reads the reward's coefficients from `trainer`, after the step.
    /// Only an environment with the log's task columns writes one (`vts train` refuses
    /// `--step-log` for the others).
    pub fn write<C: CliEnv>(
        &mut self,
        trainer: &Trainer<C>,
        episode: u64,
        report: &StepReport<TaskOf<C>>,
    ) -> Result<()> {
        let d = &report.decision;
        let t = C::step_log_task(&d.task).unwrap_or([f64::NAN; 6]);
        let (t, opt) = (&t, |x: Option<f64>| {
            x.map_or(String::new(), |x| x.to_string())
        });
        let alphas = trainer.reward().alphas();
        writeln!(
            self.out,
            "{},{episode},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            report.env_steps,
            t[0],
            t[1],
            t[2],
            t[3],
            t[4],
            t[5],
            d.duration,
            opt(d.force.map(|f| f[0])),
            opt(d.force.map(|f| f[1])),
            d.task_reward,
            d.reward,
            d.terminated,
            d.truncated,
            opt(alphas.map(|a| a.0)),
            opt(alphas.map(|a| a.1)),
        )
        .map_err(|e| self.error(e))
    }

    /// Writes out what is buffered.
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| self.error(e))
    }

    fn error(&self, e: std::io::Error) -> anyhow::Error {
        anyhow::Error::new(e).context(format!("writing the step log {}", self.path.display()))
    }
}
