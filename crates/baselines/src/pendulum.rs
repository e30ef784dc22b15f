//! [`PendulumSection`]: Gymnasium's `Pendulum-v1` ([`vts_pendulum`]) as a run's `[env]`, with
//! `kind = "pendulum"`.

use serde::{Deserialize, Serialize};
use vts_core::{ConfigError, DurationRange};
use vts_pendulum::{PendulumConfig, PendulumEnv, PendulumState};

use crate::EnvSpec;

/// The `[env]` section of a run on Gymnasium's `Pendulum-v1`: `kind = "pendulum"`, then the keys
/// of [`PendulumConfig`] (each one defaulting to Gymnasium's value). A kinematics run's `[env]`
/// has no `kind`, so its files read as they always have.
///
/// ```
/// let text = "kind = \"pendulum\"\nmax_torque = 1.5\n";
/// let env: baselines::PendulumSection = toml::from_str(text).unwrap();
/// assert_eq!(env.0.max_torque, 1.5);
/// assert_eq!(toml::to_string(&env).unwrap().lines().next(), Some("kind = \"pendulum\""));
/// assert!(toml::from_str::<baselines::PendulumSection>("kind = \"pendulum\"\nsurface = \"ice\"\n").is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "Tagged", from = "Tagged")]
pub struct PendulumSection(pub PendulumConfig);

/// The serialised form: the section's keys behind `kind = "pendulum"`.
#[derive(Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum Tagged {
    Pendulum(PendulumConfig),
}

impl From<Tagged> for PendulumSection {
    fn from(t: Tagged) -> Self {
        let Tagged::Pendulum(config) = t;
        Self(config)
    }
}

impl From<PendulumSection> for Tagged {
    fn from(s: PendulumSection) -> Self {
        Tagged::Pendulum(s.0)
    }
}

/// The pendulum's episodes end at Gymnasium's 200 base steps of 0.05 s, which come before 200
/// decisions can (a decision holds its torque for one base step or more): that limit is also
/// the loop's cut, and a CTCO option cannot run past it.
impl EnvSpec for PendulumSection {
    type Env = PendulumEnv;

    fn validate(&self) -> Result<(), ConfigError> {
        self.0.validate()
    }

    fn build(&self, _episode_steps: u32) -> Result<PendulumEnv, ConfigError> {
        PendulumEnv::new(self.0.clone())
    }

    fn durations(&self) -> DurationRange {
        DurationRange::new(self.0.t_min, self.0.t_max)
            .expect("a validated config has 0 < t_min <= t_max")
    }

    /// The torque of output 1, in N m (Gymnasium's `max_torque`).
    fn max_control(&self) -> f64 {
        self.0.max_torque
    }

    fn max_steps(&self) -> u32 {
        self.0.max_episode_steps
    }

    fn obs_dim(&self) -> usize {
        3
    }

    fn control_dim(&self) -> usize {
        1
    }

    fn validate_task(&self, index: usize, task: &PendulumState) -> Result<(), crate::ConfigError> {
        let max_speed = self.0.max_speed;
        if task.theta.is_finite() && task.thetadot.is_finite() && task.thetadot.abs() <= max_speed {
            Ok(())
        } else {
            Err(crate::ConfigError::InvalidTask {
                index,
                message: format!(
                    "theta must be finite and thetadot in [-{max_speed}, {max_speed}] rad/s, \
                     got {task:?}"
                ),
            })
        }
    }

    /// The pendulum's tip, (sin theta, cos theta) m for a 1 m rod: up is (0, 1).
    fn position(env: &PendulumEnv) -> Option<[f64; 2]> {
        let s = env.state();
        let l = env.config().l;
        Some([l * s.theta.sin(), l * s.theta.cos()])
    }
}
