//! [`Evaluator`]: a deterministic policy's episodes on given tasks, in a run's environment and
//! under a run's reward scheme, whatever computes the policy: the learner
//! ([`crate::Trainer::evaluate`]) or a policy file (`vts eval --policy`, through `vts-policy`).
//! One loop for both, so the two write the same `eval.csv`.

use serde::{Deserialize, Serialize};
use vts_core::{EpisodeOutcome, TaskEnv};
use vts_env::EnvConfig;
use vts_run::{EvalAverages, EvalRow};

use crate::decision::{Outcome, execute_in};
use crate::envspec::TaskOf;
use crate::{EnvSpec, Reward, RunConfig, TrainError};

/// The result of one evaluation episode (deterministic policy).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The episode reached the goal ([`EpisodeOutcome::Success`]; never in an environment
    /// without a goal).
    pub success: bool,
    /// The episode hit the obstacle ([`EpisodeOutcome::Failure`]).
    pub crash: bool,
    /// Decisions taken (the paper's energy).
    pub energy: u64,
    /// Seconds that passed.
    pub time_s: f64,
    /// The sum of shaped rewards under the run's reward scheme.
    pub episode_return: f64,
    /// The sum of task rewards.
    pub task_return: f64,
    /// The agent's position after each decision ([`EnvSpec::position`]) and the decision's
    /// commanded duration; empty in an environment that gives no position.
    pub path: Vec<(f64, f64, f64)>,
}

impl EpisodeResult {
    /// The episode as the `eval.csv` row of task `task_id`.
    pub fn row(&self, task_id: u64) -> EvalRow {
        EvalRow {
            task_id,
            success: self.success,
            crash: self.crash,
            energy: self.energy as f64,
            time_s: self.time_s,
            episode_return: self.episode_return,
            task_return: self.task_return,
        }
    }
}

/// An evaluation's `eval.csv` rows, the tasks numbered in order from 0.
pub fn eval_rows(results: &[EpisodeResult]) -> Vec<EvalRow> {
    results
        .iter()
        .enumerate()
        .map(|(i, r)| r.row(i as u64))
        .collect()
}

/// An evaluation's averages over its episodes (a `metrics.csv` row's evaluation columns).
///
/// ```
/// let none = baselines::averages(&[]);
/// assert_eq!(none.success_rate, 0.0);
/// ```
pub fn averages(results: &[EpisodeResult]) -> EvalAverages {
    EvalAverages::of(&eval_rows(results))
}

/// A deterministic policy: the normalised action (each entry in `[-1, 1]`) for the
/// environment's observation, as it comes from the environment.
pub type PolicyFn<'a> = dyn FnMut(&[f64]) -> Result<Vec<f32>, TrainError> + 'a;

/// The evaluation environment of a run, and the loop that runs a policy in it.
#[derive(Debug)]
pub struct Evaluator<C: EnvSpec = EnvConfig> {
    config: RunConfig<C>,
    env: C::Env,
}

impl<C: EnvSpec> Evaluator<C> {
    /// The evaluation of runs of `config` (validated here).
    pub fn new(config: RunConfig<C>) -> Result<Self, TrainError> {
        config.validate()?;
        let env = crate::trainer::env_for(&config)?;
        Ok(Self { config, env })
    }

    /// The run configuration it evaluates under.
    pub fn config(&self) -> &RunConfig<C> {
        &self.config
    }

    /// The `n` evaluation tasks drawn from `seed` ([`TaskEnv::evaluation_tasks`]).
    pub fn tasks(&self, seed: u64, n: usize) -> Vec<TaskOf<C>> {
        self.env.evaluation_tasks(seed, n)
    }

    /// The environment it evaluates in, between episodes.
    pub fn env(&self) -> &C::Env {
        &self.env
    }

    /// Runs `policy` once on each task, the returns under `reward`.
    pub fn evaluate(
        &mut self,
        tasks: &[TaskOf<C>],
        reward: &Reward,
        policy: &mut PolicyFn<'_>,
    ) -> Result<Vec<EpisodeResult>, TrainError> {
        tasks
            .iter()
            .map(|task| self.rollout(task.clone(), reward, policy, &mut |_, _| {}))
            .collect()
    }

    /// Runs `policy` on one task, the returns under `reward`, calling `on_decision` with the
    /// environment and the outcome after every decision.
    pub fn rollout(
        &mut self,
        task: TaskOf<C>,
        reward: &Reward,
        policy: &mut PolicyFn<'_>,
        on_decision: &mut dyn FnMut(&C::Env, &Outcome),
    ) -> Result<EpisodeResult, TrainError> {
        let max_steps = u64::from(self.config.env.max_steps());
        let max_control = self.config.env.max_control();
        let mut obs = self.env.reset_to_task(&task);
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
            let out = execute_in(
                &mut self.env,
                max_control,
                &self.config.action,
                self.config.sac.first_squash,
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
            if let Some([x, y]) = C::position(&self.env) {
                r.path.push((x, y, out.duration));
            }
            let outcome = self.env.outcome(out.event);
            r.success = outcome == EpisodeOutcome::Success;
            r.crash = outcome == EpisodeOutcome::Failure;
            if out.terminated || out.truncated || r.energy >= max_steps {
                return Ok(r);
            }
            obs = out.obs;
        }
    }
}
