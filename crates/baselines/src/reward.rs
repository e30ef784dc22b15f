//! The reward of each algorithm: its configuration ([`RewardConfig`], the `[reward]` section,
//! with SEAC's [`SeacConfig`]) and the scheme a run trains under ([`Reward`], with its state).

use crate::EnvSpec;
use moseac_sched::{MoseacConfig, MoseacScheduler};
use serde::{Deserialize, Serialize};
use vts_core::{EpisodeStats, RewardParts, RewardScheme, UpdateTick};

/// The reward the learner trains on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum RewardConfig {
    /// MOSEAC's adaptive reward (Definitions 1-5).
    Moseac(MoseacConfig),
    /// SEAC's linear reward.
    Seac(SeacConfig),
    /// The environment's task reward alone.
    Task {},
}

impl RewardConfig {
    /// Checks the reward and how it fits the environment `env` (MOSEAC's t_min must be the
    /// env's); the error names the key relative to `[reward]`.
    pub fn validate(&self, env: &impl EnvSpec) -> Result<(), vts_core::ConfigError> {
        match self {
            RewardConfig::Moseac(m) => {
                m.validate()?;
                let t_min = env.durations().min();
                if m.t_min != t_min {
                    return Err(vts_core::ConfigError::new(
                        "t_min",
                        &format!(
                            "equal to env.t_min ({t_min}) seconds (leave it out: it follows env.t_min)"
                        ),
                        m.t_min,
                    ));
                }
                Ok(())
            }
            RewardConfig::Seac(s) => s.validate(),
            RewardConfig::Task {} => Ok(()),
        }
    }

    /// This reward with MOSEAC's `t_min` set to `t_min`, the environment's shortest duration,
    /// which it must equal; any other reward as it is.
    #[must_use]
    pub fn following(self, t_min: f64) -> Self {
        match self {
            RewardConfig::Moseac(m) => RewardConfig::Moseac(MoseacConfig { t_min, ..m }),
            other => other,
        }
    }
}

/// SEAC's linear reward (Wang and Beltrame, 2024): `w_task * R_t - w_energy - w_time * T` on
/// every step, T the commanded duration in seconds.
///
/// SEAC is sensitive to these weights; the defaults (MOSEAC's initial alpha_eps for the energy
/// weight, the published SEAC code's time gain) are not tuned for this environment.
///
/// ```
/// use baselines::SeacConfig;
/// use vts_core::{RewardParts, RewardScheme};
/// let r = SeacConfig::default();
/// let p = RewardParts { task_reward: 0.3, duration: 0.5, elapsed: 0.5, terminal: false };
/// assert!((r.reward(&p) - (0.3 - 0.1 - 0.5)).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeacConfig {
    /// Weight of the task reward (dimensionless).
    pub w_task: f64,
    /// Penalty per action (the energy cost), in reward units.
    pub w_energy: f64,
    /// Penalty per second of commanded duration, in reward units per second.
    pub w_time: f64,
}

impl Default for SeacConfig {
    fn default() -> Self {
        Self {
            w_task: 1.0,
            w_energy: 0.1,
            w_time: 1.0,
        }
    }
}

impl SeacConfig {
    /// Checks the weights as a reward: the task reward weighted up, the two costs taken away.
    /// A non-positive `w_task` leaves nothing to learn or inverts the task, and a negative cost
    /// pays the agent for more or longer actions, the opposite of what SEAC's penalties are for
    /// (Wang and Beltrame, 2024). The error names the key relative to `[reward]`.
    pub fn validate(&self) -> Result<(), vts_core::ConfigError> {
        use vts_core::ConfigError as E;
        if !(self.w_task.is_finite() && self.w_task > 0.0) {
            return Err(E::new("w_task", "a finite number > 0", self.w_task));
        }
        for (key, v) in [("w_energy", self.w_energy), ("w_time", self.w_time)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(E::new(key, "a finite number >= 0", v));
            }
        }
        Ok(())
    }
}

impl RewardScheme for SeacConfig {
    fn reward(&self, p: &RewardParts) -> f64 {
        self.w_task * p.task_reward - self.w_energy - self.w_time * p.duration
    }
}

/// The reward scheme of a run: one of the three the algorithms use, with its state.
///
/// Reading one (from a checkpoint or a policy file) checks it as a configuration is checked:
/// MOSEAC's scheduler checks its own state, and SEAC's weights are [`SeacConfig::validate`]d,
/// the key named as `seac.w_task`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", try_from = "Stored")]
pub enum Reward {
    /// MOSEAC's adaptive reward.
    Moseac(MoseacScheduler),
    /// SEAC's linear reward.
    Seac(SeacConfig),
    /// The task reward.
    Task,
}

/// A [`Reward`] as stored, checked before it becomes one.
#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum Stored {
    Moseac(MoseacScheduler),
    Seac(StoredSeac),
    Task,
}

/// SEAC's weights as stored: a NaN, infinite or null weight reaches [`SeacConfig::validate`],
/// which names it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredSeac {
    #[serde(deserialize_with = "vts_core::nonfinite::or_null::deserialize")]
    w_task: f64,
    #[serde(deserialize_with = "vts_core::nonfinite::or_null::deserialize")]
    w_energy: f64,
    #[serde(deserialize_with = "vts_core::nonfinite::or_null::deserialize")]
    w_time: f64,
}

impl TryFrom<Stored> for Reward {
    type Error = String;

    fn try_from(stored: Stored) -> Result<Self, String> {
        Ok(match stored {
            Stored::Moseac(m) => Reward::Moseac(m),
            Stored::Seac(s) => {
                let seac = SeacConfig {
                    w_task: s.w_task,
                    w_energy: s.w_energy,
                    w_time: s.w_time,
                };
                seac.validate().map_err(|e| e.in_section("seac"))?;
                Reward::Seac(seac)
            }
            Stored::Task => Reward::Task,
        })
    }
}

impl Reward {
    /// Checks that this scheme is the one `config` makes: the same kind, and for MOSEAC and
    /// SEAC the same configuration, so that a checkpoint or policy file whose stored state was
    /// changed, or belongs to another run, is refused rather than evaluated under a reward its
    /// configuration does not describe.
    pub fn fits(&self, config: &RewardConfig) -> Result<(), String> {
        let stored = match (self, config) {
            (Reward::Moseac(m), RewardConfig::Moseac(c)) if m.config() == c => return Ok(()),
            (Reward::Seac(s), RewardConfig::Seac(c)) if s == c => return Ok(()),
            (Reward::Task, RewardConfig::Task {}) => return Ok(()),
            (Reward::Moseac(m), _) => format!("MOSEAC's under {:?}", m.config()),
            (Reward::Seac(s), _) => format!("SEAC's under {s:?}"),
            (Reward::Task, _) => "the task reward's".to_owned(),
        };
        Err(format!(
            "the reward state is {stored}, the configuration's reward {config:?}"
        ))
    }

    /// A fresh scheme of `config` (MOSEAC's scheduler at its initial alphas); the error names
    /// the key relative to `[reward]`.
    pub fn new(config: RewardConfig) -> Result<Self, vts_core::ConfigError> {
        Ok(match config {
            RewardConfig::Moseac(m) => Reward::Moseac(MoseacScheduler::new(m)?),
            RewardConfig::Seac(s) => Reward::Seac(s),
            RewardConfig::Task {} => Reward::Task,
        })
    }

    fn scheme(&self) -> Option<&dyn RewardScheme> {
        match self {
            Reward::Moseac(m) => Some(m),
            Reward::Seac(s) => Some(s),
            Reward::Task => None,
        }
    }

    fn scheme_mut(&mut self) -> Option<&mut dyn RewardScheme> {
        match self {
            Reward::Moseac(m) => Some(m),
            Reward::Seac(s) => Some(s),
            Reward::Task => None,
        }
    }

    /// alpha_m and alpha_eps when this is MOSEAC's reward.
    pub fn alphas(&self) -> Option<(f64, f64)> {
        match self {
            Reward::Moseac(m) => Some((m.alpha_m(), m.alpha_eps())),
            _ => None,
        }
    }
}

impl RewardScheme for Reward {
    fn reward(&self, p: &RewardParts) -> f64 {
        self.scheme().map_or(p.task_reward, |s| s.reward(p))
    }
    fn on_episode_end(&mut self, episode: &EpisodeStats) {
        if let Some(s) = self.scheme_mut() {
            s.on_episode_end(episode);
        }
    }
    fn on_update_tick(&mut self, tick: &UpdateTick) -> bool {
        self.scheme_mut().is_some_and(|s| s.on_update_tick(tick))
    }
    fn gauges(&self) -> Vec<(&'static str, f64)> {
        self.scheme().map_or_else(Vec::new, |s| s.gauges())
    }
}
