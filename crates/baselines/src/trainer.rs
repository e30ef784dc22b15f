//! [`Trainer`]: the training loop of every algorithm (Algorithm 1 of the paper), its checkpoints
//! and its evaluation.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use sac::{ReplayBuffer, Sac, UpdateStats};
use serde::{Deserialize, Serialize};
use vts_core::{EpisodeStats, Event, RewardScheme, Transition, UpdateTick, VtsEnv};
use vts_env::{KinematicsEnv, Task};

use crate::decision::{Outcome, execute};
use crate::{ActionConfig, Reward, RunConfig, Warmup};

/// What can stop training.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration cannot run.
    #[error(transparent)]
    Config(#[from] crate::ConfigError),
    /// The learner failed (a non-finite loss, a checkpoint that cannot be read or written).
    #[error(transparent)]
    Sac(#[from] sac::SacError),
    /// The environment refused an action (a NaN from the policy).
    #[error("the environment refused an action at step {step}: {source}")]
    Env {
        /// The environment step.
        step: u64,
        /// Why.
        source: vts_core::StepError,
    },
    /// A checkpoint's training state does not fit this build.
    #[error("checkpoint state: {0}")]
    State(String),
}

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

/// The loop's own state, saved with every checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct LoopState {
    env: KinematicsEnv,
    obs: Vec<f64>,
    #[serde(with = "sac::pcg_as_string")]
    rng: Pcg64,
    env_steps: u64,
    episodes: u64,
    episode: EpisodeStats,
    last_update: Option<UpdateStats>,
}

/// One training run: Algorithm 1 of the paper for every algorithm. Act, step, store; every
/// `update_every` environment steps (once `learning_starts` have passed) take `gradient_steps`
/// gradient steps, then let the reward scheme check its trend.
#[derive(Debug)]
pub struct Trainer {
    config: RunConfig,
    agent: Sac,
    buffer: ReplayBuffer,
    reward: Reward,
    state: LoopState,
    eval_env: KinematicsEnv,
}

/// What one [`Trainer::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Environment steps taken so far, this one included.
    pub env_steps: u64,
    /// Whether an episode ended with this step.
    pub episode_done: bool,
    /// The episode that ended with this step, if one did.
    pub episode: Option<EpisodeStats>,
    /// Whether gradient steps ran after this step.
    pub updated: bool,
    /// Whether the reward scheme changed itself at this step.
    pub reward_changed: bool,
}

/// One random action of the warm-up, in the policy's normalised units (each in [-1, 1]), drawn
/// as [`LoopConfig::warmup`](crate::LoopConfig::warmup) says.
pub(crate) fn warmup_action(cfg: &RunConfig, rng: &mut Pcg64) -> Vec<f32> {
    let dim = cfg.action_dim();
    match cfg.train.warmup {
        Warmup::Uniform => (0..dim).map(|_| rng.random_range(-1.0f32..=1.0)).collect(),
        Warmup::Published => {
            // The published environment's action space is Box(-6, 6): forces in newtons, and
            // |a| / 100 seconds for the duration, floored at t_min.
            let has_duration = !matches!(cfg.action, ActionConfig::Fixed { .. });
            let range = vts_core::DurationRange::new(cfg.env.t_min, cfg.env.t_max)
                .expect("a validated config has 0 < t_min <= t_max");
            (0..dim)
                .map(|i| {
                    let a = rng.random_range(-6.0f64..=6.0);
                    let u = if has_duration && i == 0 {
                        range.to_unit((a.abs() / 100.0).max(cfg.env.t_min))
                    } else {
                        // Within [-1, 1] even where max_force is below the code's 6 N.
                        (a / cfg.env.max_force).clamp(-1.0, 1.0)
                    };
                    u as f32
                })
                .collect()
        }
    }
}

fn env_for(config: &RunConfig) -> Result<KinematicsEnv, crate::ConfigError> {
    let mut env_cfg = config.env.clone();
    if let ActionConfig::Ctco { dt, .. } = config.action {
        // The loop counts options against max_steps; the env must let an episode's base steps
        // run past it.
        let per_option = (config.env.t_max / dt).ceil() as u32 + 1;
        env_cfg.max_steps = config.env.max_steps.saturating_mul(per_option);
    }
    KinematicsEnv::new(env_cfg).map_err(crate::ConfigError::section("env"))
}

impl Trainer {
    /// A fresh run of `config`.
    pub fn new(config: RunConfig) -> Result<Self, TrainError> {
        config.validate()?;
        let obs_dim = config.env_obs_dim();
        let agent = Sac::new(obs_dim, config.action_dim(), &config.sac, config.seed)?;
        let buffer = ReplayBuffer::new(obs_dim, config.action_dim(), config.sac.buffer_capacity);
        let reward = Reward::new(config.reward).map_err(crate::ConfigError::section("reward"))?;
        let mut env = env_for(&config)?;
        // The loop's generator is seeded apart from the learner's (which uses `seed` itself).
        let mut rng = Pcg64::seed_from_u64(config.seed ^ 0x9E37_79B9_7F4A_7C15);
        let obs = reset(&mut env, &mut rng, &config.train.tasks);
        let eval_env = env_for(&config)?;
        let state = LoopState {
            env,
            obs,
            rng,
            env_steps: 0,
            episodes: 0,
            episode: EpisodeStats {
                shaped_return: 0.0,
                task_return: 0.0,
                steps: 0,
                elapsed: 0.0,
            },
            last_update: None,
        };
        Ok(Self {
            config,
            agent,
            buffer,
            reward,
            state,
            eval_env,
        })
    }

    /// Resumes a run from a checkpoint written by [`Trainer::save`].
    pub fn load(path: &Path) -> Result<Self, TrainError> {
        let ckpt = sac::load_checkpoint(path)?;
        let bad = |e: serde_json::Error| {
            // The environment's state gained D_origin when R_t became progress since the
            // episode's start; an older checkpoint trained on another reward.
            let hint = if e.to_string().contains("origin_distance") {
                " (the checkpoint predates R_t measured from the episode's start, so it trained \
                 on another reward; start the run afresh)"
            } else {
                ""
            };
            TrainError::State(format!("{}: {e}{hint}", path.display()))
        };
        let config: RunConfig =
            serde_json::from_value(ckpt.extra["config"].clone()).map_err(bad)?;
        config.validate()?;
        let state: LoopState = serde_json::from_value(ckpt.extra["state"].clone()).map_err(bad)?;
        let reward: Reward = serde_json::from_value(ckpt.extra["reward"].clone()).map_err(bad)?;
        let eval_env = env_for(&config)?;
        Ok(Self {
            config,
            agent: ckpt.agent,
            buffer: ckpt.buffer,
            reward,
            state,
            eval_env,
        })
    }

    /// Writes everything needed to resume bit for bit, atomically.
    pub fn save(&self, path: &Path) -> Result<(), TrainError> {
        let json = |v: serde_json::Result<serde_json::Value>| {
            v.map_err(|e| TrainError::State(e.to_string()))
        };
        let extra = serde_json::json!({
            "config": json(serde_json::to_value(&self.config))?,
            "state": json(serde_json::to_value(&self.state))?,
            "reward": json(serde_json::to_value(&self.reward))?,
        });
        sac::save_checkpoint(path, &self.agent, &self.buffer, &extra)?;
        Ok(())
    }

    /// The run's configuration.
    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// Environment steps (decisions) taken.
    pub fn env_steps(&self) -> u64 {
        self.state.env_steps
    }

    /// Episodes finished.
    pub fn episodes(&self) -> u64 {
        self.state.episodes
    }

    /// The reward scheme and its state.
    pub fn reward(&self) -> &Reward {
        &self.reward
    }

    /// The learner.
    pub fn agent(&self) -> &Sac {
        &self.agent
    }

    /// The losses of the last gradient step, if any ran.
    pub fn last_update(&self) -> Option<UpdateStats> {
        self.state.last_update
    }

    /// Changes how long the run goes and how often it evaluates and checkpoints (for a resumed
    /// run given new budgets); everything that shapes learning stays as it was.
    pub fn set_schedule(&mut self, total_steps: u64, eval_every: u64, checkpoint_every: u64) {
        self.config.total_steps = total_steps;
        self.config.train.eval_every = eval_every;
        self.config.train.checkpoint_every = checkpoint_every;
    }

    /// Sets the threads of the learner's updates ([`sac::SacConfig::threads`]), in its
    /// configuration and in this run's. No file keeps the count, so a resumed run is on one
    /// thread until this sets it again; an error names the key when `threads` is out of range.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), TrainError> {
        self.agent.set_threads(threads)?;
        self.config.sac.threads = threads;
        Ok(())
    }

    /// Whether the configured number of steps has been reached.
    pub fn finished(&self) -> bool {
        self.state.env_steps >= self.config.total_steps
    }

    fn policy_input(&self, obs: &[f64]) -> Vec<f32> {
        let f_max = self.config.env.max_force;
        obs.iter()
            .enumerate()
            .map(|(i, &x)| {
                // Observation entries 9 and 10 are the last force, in newtons.
                if self.config.train.normalize_obs && i >= 9 {
                    (x / f_max) as f32
                } else {
                    x as f32
                }
            })
            .collect()
    }

    /// One decision: act, step, store, and update when due.
    pub fn step(&mut self) -> Result<StepReport, TrainError> {
        let cfg = &self.config;
        let train = &cfg.train;
        let obs = self.policy_input(&self.state.obs);
        let u: Vec<f32> = if self.state.env_steps < train.random_steps {
            warmup_action(cfg, &mut self.state.rng)
        } else {
            self.agent.act(&obs, false)
        };
        let step_no = self.state.env_steps + 1;
        let out: Outcome = execute(
            &mut self.state.env,
            &cfg.action,
            &u,
            &self.reward,
            cfg.sac.gamma,
        )
        .map_err(|source| TrainError::Env {
            step: step_no,
            source,
        })?;
        let ep = &mut self.state.episode;
        ep.steps += 1;
        ep.shaped_return += out.reward;
        ep.task_return += out.task_reward;
        ep.elapsed += out.elapsed;
        // Options count against max_steps (CTCO); for the others this is the env's own limit.
        let truncated =
            !out.terminated && (out.truncated || ep.steps >= u64::from(cfg.env.max_steps));
        let next = self.policy_input(&out.obs);
        let stored_terminal = train.truncation.stored_terminal(out.terminated, truncated);
        self.buffer.push(&Transition {
            obs: &obs,
            action: &u,
            reward: out.reward as f32,
            next_obs: &next,
            terminated: stored_terminal,
            truncated,
            discount: out.discount as f32,
        });
        self.state.env_steps = step_no;
        let episode_done = out.terminated || truncated;
        let mut ended = None;
        if episode_done {
            let finished = std::mem::replace(
                &mut self.state.episode,
                EpisodeStats {
                    shaped_return: 0.0,
                    task_return: 0.0,
                    steps: 0,
                    elapsed: 0.0,
                },
            );
            self.reward.on_episode_end(&finished);
            ended = Some(finished);
            self.state.episodes += 1;
            self.state.obs = reset(&mut self.state.env, &mut self.state.rng, &cfg.train.tasks);
        } else {
            self.state.obs = out.obs;
        }

        let mut updated = false;
        let mut reward_changed = false;
        if step_no >= train.learning_starts && step_no.is_multiple_of(train.update_every) {
            for _ in 0..train.gradient_steps {
                let batch = self.buffer.sample(
                    cfg.sac.batch_size,
                    &mut self.state.rng,
                    self.agent.device(),
                );
                self.state.last_update = Some(self.agent.update(&batch)?);
            }
            updated = train.gradient_steps > 0;
            reward_changed = self.reward.on_update_tick(&UpdateTick {
                env_steps: step_no,
                episodes: self.state.episodes,
                gradient_steps: self.agent.updates(),
            });
        }
        Ok(StepReport {
            env_steps: step_no,
            episode_done,
            episode: ended,
            updated,
            reward_changed,
        })
    }

    /// Runs the deterministic policy (`tanh(mean)`) once on each task, leaving training untouched.
    pub fn evaluate(&mut self, tasks: &[Task]) -> Result<Vec<EpisodeResult>, TrainError> {
        tasks
            .iter()
            .map(|task| self.rollout(*task, &mut |_, _| {}))
            .collect()
    }

    /// Runs the deterministic policy on one task, calling `on_decision` with the environment and
    /// the outcome after every decision.
    pub fn rollout(
        &mut self,
        task: Task,
        on_decision: &mut dyn FnMut(&KinematicsEnv, &Outcome),
    ) -> Result<EpisodeResult, TrainError> {
        let max_steps = u64::from(self.config.env.max_steps);
        let mut obs = self.eval_env.reset_to(task);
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
            let u = self.agent.act(&self.policy_input(&obs), true);
            let out = execute(
                &mut self.eval_env,
                &self.config.action,
                &u,
                &self.reward,
                self.config.sac.gamma,
            )
            .map_err(|source| TrainError::Env {
                step: self.state.env_steps,
                source,
            })?;
            on_decision(&self.eval_env, &out);
            r.energy += 1;
            r.time_s += out.elapsed;
            r.episode_return += out.reward;
            r.task_return += out.task_reward;
            let [x, y] = self.eval_env.position();
            r.path.push((x, y, out.duration));
            r.success = out.event == Event::Goal;
            r.crash = out.event == Event::Obstacle;
            if out.terminated || out.truncated || r.energy >= max_steps {
                return Ok(r);
            }
            obs = out.obs;
        }
    }

    /// The tasks periodic evaluations run on: the first `eval_episodes` of the evaluation set
    /// drawn from `train.eval_seed`.
    pub fn eval_tasks(&self) -> Vec<Task> {
        vts_env::evaluation_tasks(
            self.config.train.eval_seed,
            self.config.train.eval_episodes,
            &self.config.env,
        )
    }
}

/// Starts a training episode: one of the explicit tasks if there are any, else a random one.
fn reset(env: &mut KinematicsEnv, rng: &mut Pcg64, tasks: &[Task]) -> Vec<f64> {
    if tasks.is_empty() {
        env.reset(rng.random()).0
    } else {
        env.reset_to(tasks[rng.random_range(0..tasks.len())])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Draws `n` warm-up actions of `algo` under `preset`.
    fn draws(algo: crate::Algo, preset: crate::Preset, n: usize) -> Vec<Vec<f32>> {
        let cfg = preset.config(algo).unwrap();
        let mut rng = Pcg64::seed_from_u64(7);
        (0..n).map(|_| warmup_action(&cfg, &mut rng)).collect()
    }

    #[test]
    fn published_warmup_draws_from_the_codes_box_of_six() {
        let range = vts_core::DurationRange::new(0.01, 1.0).unwrap();
        let actions = draws(crate::Algo::Moseac, crate::Preset::Published, 6000);
        let durations: Vec<f64> = actions
            .iter()
            .map(|a| range.from_unit(a[0] as f64))
            .collect();
        // Durations max(0.01, |U(-6, 6)| / 100): in [0.01, 0.06] s, a sixth of them at 0.01 exactly.
        assert!(
            durations
                .iter()
                .all(|&d| (0.01 - 1e-6..=0.06 + 1e-6).contains(&d)),
            "{:?}",
            durations.iter().copied().fold(f64::NAN, f64::max)
        );
        let at_min = durations.iter().filter(|&&d| d < 0.01 + 1e-6).count() as f64 / 6000.0;
        assert!(
            (at_min - 1.0 / 6.0).abs() < 0.03,
            "share at t_min: {at_min}"
        );
        // Forces U(-6, 6) N, i.e. within 0.06 of the normalised range, both signs.
        for axis in 1..3 {
            let f: Vec<f32> = actions.iter().map(|a| a[axis]).collect();
            assert!(f.iter().all(|x| x.abs() <= 0.06 + 1e-7));
            assert!(f.iter().any(|&x| x > 0.05) && f.iter().any(|&x| x < -0.05));
        }
        // Fixed-rate agents have no duration output: every output is a force.
        for a in draws(crate::Algo::Sac20Hz, crate::Preset::Published, 500) {
            assert_eq!(a.len(), 2);
            assert!(a.iter().all(|x| x.abs() <= 0.06 + 1e-7));
        }
    }

    #[test]
    fn uniform_warmup_covers_the_whole_action_range() {
        let actions = draws(crate::Algo::Moseac, crate::Preset::Paper, 2000);
        for axis in 0..3 {
            let v: Vec<f32> = actions.iter().map(|a| a[axis]).collect();
            assert!(v.iter().all(|x| x.abs() <= 1.0));
            assert!(
                v.iter().any(|&x| x > 0.9) && v.iter().any(|&x| x < -0.9),
                "axis {axis}"
            );
        }
    }
}
