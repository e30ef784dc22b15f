//! [`Trainer`]: the training loop of every algorithm (Algorithm 1 of the paper), its checkpoints
//! and its evaluation.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use sac::{ReplayBuffer, Sac, UpdateStats};
use serde::{Deserialize, Serialize};
use vts_core::{EpisodeStats, RewardScheme, TaskEnv, Transition, UpdateTick};
use vts_env::{EnvConfig, Task};
use vts_policy::{ActionMapping, Dense, PolicyFile, PolicyInfo};

use crate::decision::{Outcome, execute_in};
use crate::envspec::TaskOf;
use crate::{ActionConfig, EnvSpec, EpisodeResult, Evaluator, Reward, RunConfig, Warmup};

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
        /// The environment step in training; in an evaluation, the decision of its episode.
        step: u64,
        /// Why.
        source: vts_core::StepError,
    },
    /// A checkpoint's training state does not fit this build.
    #[error("checkpoint state: {0}")]
    State(String),
    /// A policy file cannot be read, or refused an observation.
    #[error(transparent)]
    Policy(#[from] vts_policy::PolicyError),
    /// A policy file that does not fit the run configuration it carries.
    #[error("the policy file does not fit its own run configuration: {0}")]
    PolicyConfig(String),
}

/// The loop's own state, saved with every checkpoint: for the kinematics task the fields it had
/// before the loop took any environment, so that its checkpoints read either way.
#[derive(Debug, Serialize, Deserialize)]
#[serde(bound = "E: Serialize + serde::de::DeserializeOwned")]
struct LoopState<E> {
    env: E,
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
///
/// `C` is the environment's configuration ([`EnvSpec`]), the paper's kinematics task unless
/// said; the loop is compiled for each environment (docs/architecture.md, "Any environment").
#[derive(Debug)]
pub struct Trainer<C: EnvSpec = EnvConfig> {
    config: RunConfig<C>,
    agent: Sac,
    buffer: ReplayBuffer,
    reward: Reward,
    state: LoopState<C::Env>,
    eval: Evaluator<C>,
    /// The arithmetic the loaded checkpoint was written under, if it was loaded from one that
    /// records it.
    saved_arithmetic: Option<Arithmetic>,
}

/// What a run's numbers depend on besides its checkpoint and its configuration: the arithmetic
/// this build chooses on this machine. A run on one thread resumes bit for bit where it is the
/// same (and, as far as anyone can promise, on the same kind of CPU; on two threads or more no
/// run repeats bit for bit, see `sac::SacConfig::threads`); where it differs, the resumed run is
/// still a correct run, but not the bits an uninterrupted one would have given. A checkpoint
/// records the arithmetic of the process that wrote it, so a run moved once and resumed again
/// where it was moved to compares with the second machine's.
///
/// ```
/// let here = baselines::Arithmetic::here();
/// assert!(!here.products.is_empty());
/// assert!(here.host_loops == "avx2" || here.host_loops == "baseline");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Arithmetic {
    /// Which library computes each matrix product ([`sac::products_rule`]).
    pub products: String,
    /// The build of the per-row host loops: `avx2` or `baseline` ([`sac::uses_avx2`], which
    /// `VTS_HOST_SIMD` can turn off).
    pub host_loops: String,
}

impl Arithmetic {
    /// This process's arithmetic.
    pub fn here() -> Self {
        Self {
            products: sac::products_rule().to_owned(),
            host_loops: if sac::uses_avx2() { "avx2" } else { "baseline" }.to_owned(),
        }
    }
}

/// What one [`Trainer::step`] did, in an environment whose tasks are `T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport<T = Task> {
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
    /// What the decision was and what it gave, for a step log (`vts train --step-log`).
    pub decision: Decision<T>,
}

/// One training decision as a replay needs it: the task of its episode, the action in the
/// environment's units, and the rewards and flags it produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision<T = Task> {
    /// The task of the episode the decision belongs to.
    pub task: T,
    /// The commanded duration, in seconds.
    pub duration: f64,
    /// The force held (N per axis, before the environment's clamp); `None` for a CTCO option
    /// and where the control is not two components.
    pub force: Option<[f64; 2]>,
    /// The task reward R_t (summed over a CTCO option's base steps).
    pub task_reward: f64,
    /// The shaped reward the learner stored.
    pub reward: f64,
    /// The episode reached a terminal state.
    pub terminated: bool,
    /// The episode was cut (the environment's step limit, or `max_steps` decisions).
    pub truncated: bool,
}

/// One random action of the warm-up, in the policy's normalised units (each in [-1, 1]), drawn
/// as [`LoopConfig::warmup`](crate::LoopConfig::warmup) says.
pub(crate) fn warmup_action<C: EnvSpec>(cfg: &RunConfig<C>, rng: &mut Pcg64) -> Vec<f32> {
    let dim = cfg.action_dim();
    let relu6 = cfg.sac.first_squash == sac::FirstSquash::Relu6;
    match cfg.train.warmup {
        // Under a relu6 head the duration's output ranges over [0, 6].
        Warmup::Uniform => (0..dim)
            .map(|i| {
                if relu6 && i == 0 {
                    rng.random_range(0.0f32..=6.0)
                } else {
                    rng.random_range(-1.0f32..=1.0)
                }
            })
            .collect(),
        Warmup::Published => {
            // The published environment's action space is Box(-6, 6): forces in newtons, and
            // |a| / 100 seconds for the duration, floored at t_min.
            let has_duration = !matches!(cfg.action, ActionConfig::Fixed { .. });
            let range = cfg.env.durations();
            let max_control = cfg.env.max_control();
            (0..dim)
                .map(|i| {
                    let a = rng.random_range(-6.0f64..=6.0);
                    let u = if has_duration && i == 0 {
                        let d = (a.abs() / 100.0).max(range.min());
                        if relu6 {
                            // Adapter.py, Action_t_relu6_adapter_reverse.
                            let width = range.max() - range.min();
                            if width > 0.0 {
                                ((d.min(range.max()) - range.min()) * 6.0) / width
                            } else {
                                0.0
                            }
                        } else {
                            range.to_unit(d)
                        }
                    } else {
                        // Within [-1, 1] even where max_force is below the code's 6 N.
                        (a / max_control).clamp(-1.0, 1.0)
                    };
                    u as f32
                })
                .collect()
        }
    }
}

pub(crate) fn env_for<C: EnvSpec>(config: &RunConfig<C>) -> Result<C::Env, crate::ConfigError> {
    let mut steps = config.env.max_steps();
    if let ActionConfig::Ctco { dt, .. } = config.action {
        // The loop counts options against max_steps; the env must let an episode's base steps
        // run past it.
        let per_option = (config.env.durations().max() / dt).ceil() as u32 + 1;
        steps = steps.saturating_mul(per_option);
    }
    config
        .env
        .build(steps)
        .map_err(crate::ConfigError::section("env"))
}

impl Trainer {
    /// [`Trainer::resume`] of a run of the paper's kinematics task: checkpoints written before
    /// the loop took any environment read as its runs.
    pub fn load(path: &Path) -> Result<Self, TrainError> {
        Self::resume(path)
    }
}

impl<C: EnvSpec> Trainer<C> {
    /// A fresh run of `config`.
    pub fn new(config: RunConfig<C>) -> Result<Self, TrainError> {
        config.validate()?;
        let obs_dim = config.env_obs_dim();
        let agent = Sac::new(obs_dim, config.action_dim(), &config.sac, config.seed)?;
        let buffer = ReplayBuffer::new(obs_dim, config.action_dim(), config.sac.buffer_capacity);
        let reward = Reward::new(config.reward).map_err(crate::ConfigError::section("reward"))?;
        let mut env = env_for(&config)?;
        // The loop's generator is seeded apart from the learner's (which uses `seed` itself).
        let mut rng = Pcg64::seed_from_u64(config.seed ^ 0x9E37_79B9_7F4A_7C15);
        let obs = reset(&mut env, &mut rng, &config.train.tasks);
        let eval = Evaluator::new(config.clone())?;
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
            eval,
            saved_arithmetic: None,
        })
    }

    /// Resumes a run from a checkpoint written by [`Trainer::save`] (for the kinematics task,
    /// [`Trainer::load`] says so without naming the type).
    pub fn resume(path: &Path) -> Result<Self, TrainError> {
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
        let config: RunConfig<C> =
            serde_json::from_value(ckpt.extra["config"].clone()).map_err(bad)?;
        config.validate()?;
        let state: LoopState<C::Env> =
            serde_json::from_value(ckpt.extra["state"].clone()).map_err(bad)?;
        let reward: Reward = serde_json::from_value(ckpt.extra["reward"].clone()).map_err(bad)?;
        reward
            .fits(&config.reward)
            .map_err(|e| TrainError::State(format!("{}: {e}", path.display())))?;
        let eval = Evaluator::new(config.clone())?;
        // Absent from the checkpoints written before it was recorded; a record that does not
        // read (edited by hand) is only information lost, not a reason to refuse the run.
        let saved_arithmetic = ckpt
            .extra
            .get("arithmetic")
            .and_then(|v| serde_json::from_value(v.clone()).ok());
        Ok(Self {
            config,
            agent: ckpt.agent,
            buffer: ckpt.buffer,
            reward,
            state,
            eval,
            saved_arithmetic,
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
            "arithmetic": json(serde_json::to_value(Arithmetic::here()))?,
        });
        sac::save_checkpoint(path, &self.agent, &self.buffer, &extra)?;
        Ok(())
    }

    /// The arithmetic of the checkpoint this trainer was loaded from ([`Trainer::load`]), where
    /// it records one that reads (checkpoints written before it was recorded do not); `None` for
    /// a new run.
    /// A resume compares it with [`Arithmetic::here`] to say whether it can be bit exact.
    pub fn saved_arithmetic(&self) -> Option<&Arithmetic> {
        self.saved_arithmetic.as_ref()
    }

    /// The run's configuration.
    pub fn config(&self) -> &RunConfig<C> {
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
    ///
    /// # Errors
    ///
    /// The [`crate::ConfigError`] of [`RunConfig::validate`] for a value out of range
    /// (`total_steps`, `train.eval_every` or `train.checkpoint_every` of 0), which leaves the
    /// schedule as it was: a checkpoint saved with it could not be loaded again.
    pub fn set_schedule(
        &mut self,
        total_steps: u64,
        eval_every: u64,
        checkpoint_every: u64,
    ) -> Result<(), crate::ConfigError> {
        let mut config = self.config.clone();
        config.total_steps = total_steps;
        config.train.eval_every = eval_every;
        config.train.checkpoint_every = checkpoint_every;
        config.validate()?;
        self.config = config;
        Ok(())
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

    /// The normalised action (each entry in `[-1, 1]`, the duration's in `[0, 6]` under the relu6
    /// head) the evaluation takes on the
    /// environment's observation `obs`: the policy's input made as in training, then
    /// `tanh(mean)` (the first entry `relu6(mean)` under `sac.first_squash = "relu6"`). An
    /// exported policy file ([`Trainer::export_policy`]) gives the same.
    pub fn act_deterministic(&mut self, obs: &[f64]) -> Vec<f32> {
        self.agent.act(&policy_input(&self.config, obs), true)
    }

    /// The deterministic policy as a policy file's values (`vts export`): the actor's hidden
    /// layers and mean head, the observation's scaling, the action mapping, and where it comes
    /// from (this run's configuration and step, the reward scheme's state, `commit`).
    pub fn export_policy(&self, commit: Option<String>) -> Result<PolicyFile, TrainError> {
        let mapping = mapping_of(&self.config)?;
        let dense = |l: sac::ActorLayer| Dense {
            inputs: l.inputs,
            outputs: l.outputs,
            weight: l.weight,
            bias: l.bias,
        };
        let mut layers: Vec<Dense> = self
            .agent
            .deterministic_actor()
            .into_iter()
            .map(dense)
            .collect();
        let mean = layers.pop().expect("an actor has an output layer");
        let reward_state = serde_json::to_string(&self.reward)
            .map_err(|e| TrainError::State(format!("the reward scheme's state: {e}")))?;
        let file = PolicyFile {
            hidden: layers,
            mean,
            obs_divisor: (0..self.config.env_obs_dim())
                .map(|i| obs_divisor(&self.config, i))
                .collect(),
            mapping,
            info: PolicyInfo {
                algorithm: self.config.algo.to_string(),
                env_step: self.state.env_steps,
                config_toml: self.config.to_toml(),
                commit,
                reward_state: Some(reward_state),
            },
        };
        file.validate()?;
        Ok(file)
    }

    /// One decision: act, step, store, and update when due.
    pub fn step(&mut self) -> Result<StepReport<TaskOf<C>>, TrainError> {
        let cfg = &self.config;
        let train = &cfg.train;
        let obs = policy_input(cfg, &self.state.obs);
        let u: Vec<f32> = if self.state.env_steps < train.random_steps {
            warmup_action(cfg, &mut self.state.rng)
        } else {
            self.agent.act(&obs, false)
        };
        let step_no = self.state.env_steps + 1;
        let task = self.state.env.task();
        let out: Outcome = execute_in(
            &mut self.state.env,
            cfg.env.max_control(),
            &cfg.action,
            cfg.sac.first_squash,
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
            !out.terminated && (out.truncated || ep.steps >= u64::from(cfg.env.max_steps()));
        let next = policy_input(cfg, &out.obs);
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
        let decision = Decision {
            task,
            duration: out.duration,
            force: out.force,
            task_reward: out.task_reward,
            reward: out.reward,
            terminated: out.terminated,
            truncated,
        };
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
            decision,
        })
    }

    /// Runs the deterministic policy (`tanh(mean)`, or `relu6` of the duration's under
    /// `sac.first_squash = "relu6"`) once on each task, leaving training untouched.
    pub fn evaluate(&mut self, tasks: &[TaskOf<C>]) -> Result<Vec<EpisodeResult>, TrainError> {
        let mut act = deterministic(&mut self.agent, &self.config);
        self.eval.evaluate(tasks, &self.reward, &mut act)
    }

    /// Runs the deterministic policy once on each task in `eval`'s environment instead of the
    /// run's own (`vts eval --env`): the policy and its input scaling stay the run's, the
    /// episodes and their returns are `eval`'s. Training is left untouched.
    pub fn evaluate_in(
        &mut self,
        eval: &mut Evaluator<C>,
        tasks: &[TaskOf<C>],
    ) -> Result<Vec<EpisodeResult>, TrainError> {
        let mut act = deterministic(&mut self.agent, &self.config);
        eval.evaluate(tasks, &self.reward, &mut act)
    }

    /// Runs the deterministic policy on one task, calling `on_decision` with the environment and
    /// the outcome after every decision.
    pub fn rollout(
        &mut self,
        task: TaskOf<C>,
        on_decision: &mut dyn FnMut(&C::Env, &Outcome),
    ) -> Result<EpisodeResult, TrainError> {
        let mut act = deterministic(&mut self.agent, &self.config);
        self.eval.rollout(task, &self.reward, &mut act, on_decision)
    }

    /// [`Trainer::rollout`] in `eval`'s environment instead of the run's (`vts rollout --env`),
    /// as [`Trainer::evaluate_in`] is [`Trainer::evaluate`] there.
    pub fn rollout_in(
        &mut self,
        eval: &mut Evaluator<C>,
        task: TaskOf<C>,
        on_decision: &mut dyn FnMut(&C::Env, &Outcome),
    ) -> Result<EpisodeResult, TrainError> {
        let mut act = deterministic(&mut self.agent, &self.config);
        eval.rollout(task, &self.reward, &mut act, on_decision)
    }

    /// The `n` evaluation tasks drawn from `seed` ([`TaskEnv::evaluation_tasks`]; for the
    /// kinematics task [`vts_env::evaluation_tasks`]).
    pub fn tasks(&self, seed: u64, n: usize) -> Vec<TaskOf<C>> {
        self.eval.tasks(seed, n)
    }

    /// The tasks periodic evaluations run on: the first `eval_episodes` of the evaluation set
    /// drawn from `train.eval_seed`.
    pub fn eval_tasks(&self) -> Vec<TaskOf<C>> {
        self.eval
            .tasks(self.config.train.eval_seed, self.config.train.eval_episodes)
    }
}

/// The deterministic policy (`tanh(mean)`, the duration's `relu6(mean)` under the relu6 head) of
/// `agent` on the evaluation loop's observations,
/// scaled as the run `config` scales them.
fn deterministic<'a, C: EnvSpec>(
    agent: &'a mut Sac,
    config: &'a RunConfig<C>,
) -> impl FnMut(&[f64]) -> Result<Vec<f32>, TrainError> + 'a {
    move |obs| Ok(agent.act(&policy_input(config, obs), true))
}

/// What observation entry `i` is divided by to make the policy's input: the environment's
/// [`EnvSpec::obs_divisor`] under `train.normalize_obs` (for the kinematics task the maximum force
/// for entries 9 and 10, the last force in newtons), else 1 (which leaves the value as it is,
/// bit for bit).
fn obs_divisor<C: EnvSpec>(config: &RunConfig<C>, i: usize) -> f64 {
    if config.train.normalize_obs {
        config.env.obs_divisor(i)
    } else {
        1.0
    }
}

/// The policy's input for the environment's observation `obs`: each entry divided by its
/// [`obs_divisor`] in `f64`, then rounded to `f32` once.
fn policy_input<C: EnvSpec>(config: &RunConfig<C>, obs: &[f64]) -> Vec<f32> {
    obs.iter()
        .enumerate()
        .map(|(i, &x)| (x / obs_divisor(config, i)) as f32)
        .collect()
}

/// How `config`'s policy outputs become seconds and newtons: what [`execute`] does, as a policy
/// file states it.
pub fn action_mapping(config: &RunConfig) -> ActionMapping {
    two_forces(config)
}

/// [`action_mapping`] in an environment of any number of controls: the kinematics task's
/// mappings for two, [`ActionMapping::VariableControls`] and [`ActionMapping::FixedControls`]
/// for any other number; an error for the published duration head (`relu6`) or a CTCO option
/// there, which policy files map for two forces only.
pub fn mapping_of<C: EnvSpec>(config: &RunConfig<C>) -> Result<ActionMapping, TrainError> {
    let controls = config.env.control_dim();
    if controls == 2 {
        return Ok(two_forces(config));
    }
    let range = config.env.durations();
    let (t_min, t_max, max_control) = (range.min(), range.max(), config.env.max_control());
    match (config.action, config.sac.first_squash) {
        (ActionConfig::Variable {}, sac::FirstSquash::Tanh) => {
            Ok(ActionMapping::VariableControls {
                t_min,
                t_max,
                max_control,
                controls,
            })
        }
        (ActionConfig::Fixed { duration }, _) => Ok(ActionMapping::FixedControls {
            duration,
            max_control,
            controls,
        }),
        _ => Err(TrainError::PolicyConfig(format!(
            "a policy file maps a relu6 duration head or a CTCO option for two force components \
             only, this environment has {controls}"
        ))),
    }
}

/// The mapping of an environment of two controls (the kinematics task's forces).
fn two_forces<C: EnvSpec>(config: &RunConfig<C>) -> ActionMapping {
    let range = config.env.durations();
    let (t_min, t_max, max_force) = (range.min(), range.max(), config.env.max_control());
    match config.action {
        ActionConfig::Variable {} => match config.sac.first_squash {
            sac::FirstSquash::Tanh => ActionMapping::Variable {
                t_min,
                t_max,
                max_force,
            },
            sac::FirstSquash::Relu6 => ActionMapping::VariableRelu6 {
                t_min,
                t_max,
                max_force,
            },
        },
        ActionConfig::Fixed { duration } => ActionMapping::Fixed {
            duration,
            max_force,
        },
        ActionConfig::Ctco { n_basis, dt, .. } => ActionMapping::Ctco {
            t_min,
            t_max,
            max_force,
            n_basis,
            dt,
        },
    }
}

/// The run configuration and the reward scheme's state a policy file carries, checked against
/// the policy's own shape, for [`Evaluator`] (`vts eval --policy`).
pub fn policy_run(file: &PolicyFile) -> Result<(RunConfig, Reward), TrainError> {
    policy_run_of(file)
}

/// [`policy_run`] for a run of any environment `C`.
pub fn policy_run_of<C: EnvSpec>(file: &PolicyFile) -> Result<(RunConfig<C>, Reward), TrainError> {
    let config = RunConfig::<C>::parse(&file.info.config_toml)?;
    // The file names the algorithm twice, in its metadata and in its configuration: a name that
    // is not the configuration's ("nonsense", empty) is a file that was changed.
    if file.info.algorithm != config.algo.name() {
        return Err(TrainError::PolicyConfig(format!(
            "its algorithm is {:?}, its configuration's {:?}",
            file.info.algorithm,
            config.algo.name()
        )));
    }
    let reward = match &file.info.reward_state {
        Some(json) => serde_json::from_str(json)
            .map_err(|e| TrainError::PolicyConfig(format!("its reward state: {e}")))?,
        None => Reward::new(config.reward).map_err(crate::ConfigError::section("reward"))?,
    };
    reward
        .fits(&config.reward)
        .map_err(TrainError::PolicyConfig)?;
    let mapping = mapping_of(&config)?;
    if file.mapping != mapping {
        return Err(TrainError::PolicyConfig(format!(
            "its action mapping is {:?}, its configuration's {mapping:?}",
            file.mapping
        )));
    }
    let divisor: Vec<f64> = (0..config.env_obs_dim())
        .map(|i| obs_divisor(&config, i))
        .collect();
    if file.obs_divisor != divisor {
        return Err(TrainError::PolicyConfig(format!(
            "its observation divisor is {:?}, its configuration's {divisor:?}",
            file.obs_divisor
        )));
    }
    Ok((config, reward))
}

/// Starts a training episode: one of the explicit tasks if there are any, else a random one.
fn reset<E: TaskEnv>(env: &mut E, rng: &mut Pcg64, tasks: &[E::Task]) -> Vec<f64> {
    if tasks.is_empty() {
        env.reset(rng.random()).0
    } else {
        env.reset_to_task(&tasks[rng.random_range(0..tasks.len())])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PresetConfig;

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
        // The published preset's duration head is relu6: its output ranges over [0, 6].
        assert!(actions.iter().all(|a| (0.0..=6.0).contains(&a[0])));
        let durations: Vec<f64> = actions
            .iter()
            .map(|a| crate::relu6_duration(range, a[0]))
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
    fn uniform_warmup_under_relu6_covers_zero_to_six_for_the_duration() {
        let mut cfg = crate::paper_config(crate::Algo::Moseac);
        cfg.sac.first_squash = sac::FirstSquash::Relu6;
        let mut rng = Pcg64::seed_from_u64(7);
        let first: Vec<f32> = (0..2000)
            .map(|_| warmup_action(&cfg, &mut rng)[0])
            .collect();
        assert!(first.iter().all(|x| (0.0..=6.0).contains(x)));
        assert!(first.iter().any(|&x| x < 0.1) && first.iter().any(|&x| x > 5.9));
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
