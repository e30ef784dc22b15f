//! [`Evaluator`]: a deterministic policy's episodes on given tasks, in a run's environment and
//! under a run's reward scheme, whatever computes the policy: the learner
//! ([`crate::Trainer::evaluate`]) or a policy file (`vts eval --policy`, through `vts-policy`).
//! One loop for both, so the two write the same `eval.csv`.

use serde::{Deserialize, Serialize};
use vts_core::Event;
use vts_env::{KinematicsEnv, Task};

use crate::decision::{Outcome, execute};
use crate::{Reward, RunConfig, TrainError};

/// The result of one evaluation episode (deterministic policy).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The episode reached the goal.
    pub success: bool,
    /// The episode hit the obstacle.
    pub crash: bool,
    /// Decisions taken (the paper's energy).
    pub energy: u64,
    /// Seconds that passed.
    pub time_s: f64,
    /// The sum of shaped rewards under the run's reward scheme.
    pub episode_return: f64,
    /// The sum of task rewards.
    pub task_return: f64,
    /// The agent's position after each decision and the decision's commanded duration.
    pub path: Vec<(f64, f64, f64)>,
}

/// The averages of an evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct EvalSummary {
    /// Mean shaped return.
    pub avg_return: f64,
    /// Mean task return.
    pub avg_task_return: f64,
    /// Mean decisions per episode.
    pub avg_energy: f64,
    /// Mean seconds per episode.
    pub avg_time_s: f64,
    /// Fraction of episodes that reached the goal.
    pub success_rate: f64,
    /// Fraction of episodes that hit the obstacle.
    pub crash_rate: f64,
}

impl EvalSummary {
    /// Averages a set of episode results.
    pub fn of(results: &[EpisodeResult]) -> Self {
        let n = results.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EpisodeResult) -> f64| results.iter().map(f).sum::<f64>() / n;
        Self {
            avg_return: mean(&|r| r.episode_return),
            avg_task_return: mean(&|r| r.task_return),
            avg_energy: mean(&|r| r.energy as f64),
            avg_time_s: mean(&|r| r.time_s),
            success_rate: mean(&|r| r.success as u8 as f64),
            crash_rate: mean(&|r| r.crash as u8 as f64),
        }
    }
}

/// A deterministic policy: the normalised action (each entry in `[-1, 1]`) for the
/// environment's observation, as it comes from the environment.
pub type PolicyFn<'a> = dyn FnMut(&[f64]) -> Result<Vec<f32>, TrainError> + 'a;

/// The evaluation environment of a run, and the loop that runs a policy in it.
#[derive(Debug)]
pub struct Evaluator {
    config: RunConfig,
    env: KinematicsEnv,
}

impl Evaluator {
    /// The evaluation of runs of `config` (validated here).
    pub fn new(config: RunConfig) -> Result<Self, TrainError> {
        config.validate()?;
        let env = crate::trainer::env_for(&config)?;
        Ok(Self { config, env })
    }

    /// The run configuration it evaluates under.
    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// Runs `policy` once on each task, the returns under `reward`.
    pub fn evaluate(
        &mut self,
        tasks: &[Task],
        reward: &Reward,
        policy: &mut PolicyFn<'_>,
    ) -> Result<Vec<EpisodeResult>, TrainError> {
        tasks
            .iter()
            .map(|task| self.rollout(*task, reward, policy, &mut |_, _| {}))
            .collect()
    }

    /// Runs `policy` on one task, the returns under `reward`, calling `on_decision` with the
    /// environment and the outcome after every decision.
    pub fn rollout(
        &mut self,
        task: Task,
        reward: &Reward,
        policy: &mut PolicyFn<'_>,
        on_decision: &mut dyn FnMut(&KinematicsEnv, &Outcome),
    ) -> Result<EpisodeResult, TrainError> {
        let max_steps = u64::from(self.config.env.max_steps);
        let mut obs = self.env.reset_to(task);
        let mut r = EpisodeResult {
            success: false,
            crash: false,
            energy: 0,
            time_s: 0.0,
            episode_return: 0.0,
            task_return: 0.0,
            path: Vec::new(),
        };
        loop {
            let u = policy(&obs)?;
            let out = execute(
                &mut self.env,
                &self.config.action,
                &u,
                reward,
                self.config.sac.gamma,
            )
            .map_err(|source| TrainError::Env {
                step: r.energy + 1,
                source,
            })?;
            on_decision(&self.env, &out);
            r.energy += 1;
            r.time_s += out.elapsed;
            r.episode_return += out.reward;
            r.task_return += out.task_reward;
            let [x, y] = self.env.position();
            r.path.push((x, y, out.duration));
            r.success = out.event == Event::Goal;
            r.crash = out.event == Event::Obstacle;
            if out.terminated || out.truncated || r.energy >= max_steps {
                return Ok(r);
            }
            obs = out.obs;
        }
    }
}
