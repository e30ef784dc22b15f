//! [`EnvSpec`]: an environment's `[env]` section as the training loop sees it, what it needs to
//! know of the environment before building one, and how to build it. The paper's kinematics task
//! ([`vts_env::EnvConfig`]) is one; any [`TaskEnv`] can have its own.

use std::fmt::Debug;

use serde::{Serialize, de::DeserializeOwned};
use vts_core::{ConfigError, DurationRange, TaskEnv};
use vts_env::{EnvConfig, KinematicsEnv};

/// The task type of the environment an [`EnvSpec`] builds.
pub type TaskOf<C> = <<C as EnvSpec>::Env as TaskEnv>::Task;

/// An environment's configuration: the `[env]` section of a [`crate::RunConfig`], from which
/// the training loop builds the environments it trains and evaluates in.
///
/// The loop maps a policy's outputs, each in `[-1, 1]`, onto the durations
/// `[t_min, t_max]` and onto controls of at most [`EnvSpec::max_control`] in magnitude, and cuts
/// an episode after [`EnvSpec::max_steps`] decisions. Everything else about the environment
/// (its physics, its reward, its tasks) stays behind [`TaskEnv`].
///
/// `Serialize` and `Deserialize` on both the section and the environment are what a
/// checkpoint stores, so that a run resumes mid-episode bit for bit.
pub trait EnvSpec: Clone + Debug + PartialEq + Serialize + DeserializeOwned {
    /// The environment it builds.
    type Env: TaskEnv + Debug + Serialize + DeserializeOwned;

    /// Checks every key; the error names the key relative to `[env]`.
    fn validate(&self) -> Result<(), ConfigError>;

    /// Builds the environment, its own step limit raised to at least `episode_steps` (a CTCO
    /// option runs several of the environment's steps per decision, and the loop counts
    /// decisions against [`EnvSpec::max_steps`]).
    fn build(&self, episode_steps: u32) -> Result<Self::Env, ConfigError>;

    /// The durations the environment accepts, in seconds.
    fn durations(&self) -> DurationRange;

    /// The control of a policy output of 1, in the environment's units (newtons for the
    /// kinematics task): every control component is the output times this.
    fn max_control(&self) -> f64;

    /// The most decisions in an episode, after which the loop cuts it (`truncated`).
    fn max_steps(&self) -> u32;

    /// The length of an observation.
    fn obs_dim(&self) -> usize;

    /// The length of an action's control vector.
    fn control_dim(&self) -> usize;

    /// What observation entry `i` is divided by to make the policy's input under
    /// `train.normalize_obs`; 1 (the value as it is) unless the environment says otherwise.
    fn obs_divisor(&self, i: usize) -> f64 {
        let _ = i;
        1.0
    }

    /// Checks an explicit training task (`train.tasks[index]`), which a reset must be able to
    /// start.
    fn validate_task(&self, index: usize, task: &TaskOf<Self>) -> Result<(), crate::ConfigError>;

    /// Where to draw the environment's state in a path (an evaluation episode's
    /// [`crate::EpisodeResult::path`]), in its own units; `None` records no path.
    fn position(env: &Self::Env) -> Option<[f64; 2]> {
        let _ = env;
        None
    }
}

/// The paper's kinematics task: its `[env]` is [`EnvConfig`], the force's entries of the
/// observation (9 and 10) divided by `max_force` under `train.normalize_obs`.
impl EnvSpec for EnvConfig {
    type Env = KinematicsEnv;

    fn validate(&self) -> Result<(), ConfigError> {
        EnvConfig::validate(self)
    }

    fn build(&self, episode_steps: u32) -> Result<KinematicsEnv, ConfigError> {
        let mut cfg = self.clone();
        cfg.max_steps = cfg.max_steps.max(episode_steps);
        KinematicsEnv::new(cfg)
    }

    fn durations(&self) -> DurationRange {
        DurationRange::new(self.t_min, self.t_max)
            .expect("a validated config has 0 < t_min <= t_max")
    }

    fn max_control(&self) -> f64 {
        self.max_force
    }

    fn max_steps(&self) -> u32 {
        self.max_steps
    }

    fn obs_dim(&self) -> usize {
        11
    }

    fn control_dim(&self) -> usize {
        2
    }

    fn obs_divisor(&self, i: usize) -> f64 {
        if i >= 9 { self.max_force } else { 1.0 }
    }

    fn validate_task(&self, index: usize, task: &vts_env::Task) -> Result<(), crate::ConfigError> {
        task.validate(self)
            .map_err(|error| crate::ConfigError::Task { index, error })
    }

    fn position(env: &KinematicsEnv) -> Option<[f64; 2]> {
        Some(env.position())
    }
}
