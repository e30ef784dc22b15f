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

/// The built-in environments a run's configuration names with `[env] kind`: the paper's
/// kinematics task (no `kind`, or `kind = "kinematics"`) or Gymnasium's Pendulum-v1
/// (`kind = "pendulum"`, [`crate::PendulumSection`]). A program that reads a configuration of
/// either asks this first, then parses a `RunConfig` of that environment.
///
/// ```
/// use baselines::EnvKind;
/// assert_eq!(EnvKind::of_toml("[env]\nmass = 2.0\n").unwrap(), EnvKind::Kinematics);
/// assert_eq!(EnvKind::of_toml("[env]\nkind = \"pendulum\"\n").unwrap(), EnvKind::Pendulum);
/// let err = EnvKind::of_toml("[env]\nkind = \"cartpole\"\n").unwrap_err().to_string();
/// assert!(err.starts_with("env.kind: \"cartpole\""), "{err}");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnvKind {
    /// The paper's kinematics task, [`EnvConfig`].
    Kinematics,
    /// Gymnasium's Pendulum-v1, [`crate::PendulumSection`].
    Pendulum,
}

impl EnvKind {
    /// The names `[env] kind` takes.
    pub const NAMES: [&'static str; 2] = ["kinematics", "pendulum"];

    /// The environment `name` names, or an error naming `env.kind`, the value and the valid
    /// ones.
    pub fn from_name(name: &str) -> Result<Self, crate::ConfigError> {
        match name {
            "kinematics" => Ok(Self::Kinematics),
            "pendulum" => Ok(Self::Pendulum),
            other => Err(crate::ConfigError::Parse {
                key: "env.kind".to_owned(),
                message: format!(
                    "{other:?} is no environment; valid kinds are {}",
                    Self::NAMES.map(|n| format!("{n:?}")).join(", ")
                ),
            }),
        }
    }

    /// The environment a configuration's text names (its `[env] kind`, absent for the
    /// kinematics task).
    pub fn of_toml(text: &str) -> Result<Self, crate::ConfigError> {
        let table: toml::Table = toml::from_str(text).map_err(crate::ConfigError::Toml)?;
        match table.get("env").and_then(|env| env.get("kind")) {
            None => Ok(Self::Kinematics),
            Some(toml::Value::String(name)) => Self::from_name(name),
            Some(other) => Err(crate::ConfigError::Parse {
                key: "env.kind".to_owned(),
                message: format!(
                    "expected a string, one of {}, got {other}",
                    Self::NAMES.map(|n| format!("{n:?}")).join(", ")
                ),
            }),
        }
    }

    /// The name `[env] kind` gives it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Kinematics => "kinematics",
            Self::Pendulum => "pendulum",
        }
    }
}
