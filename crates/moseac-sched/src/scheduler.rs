//! [`MoseacScheduler`]: the adaptive reward as a `vts_core::RewardScheme`, shaping each step
//! (Definitions 1 and 2) and raising alpha_m on the trend check (Definitions 4 and 5,
//! Algorithm 1).

use serde::{Deserialize, Serialize};
use vts_core::{EpisodeStats, RewardParts, RewardScheme, UpdateTick};

use crate::{
    CheckEvery, ConfigError, EpisodeAverage, MoseacConfig, RewardForm, ShortCheck, SlopeOver,
    TerminalReward, alpha_eps_for, slope,
};

/// MOSEAC's adaptive reward: shapes each step's reward (Definitions 1 and 2) and raises alpha_m
/// by psi whenever the episode-average rewards collected since the last check trend downwards
/// (Definitions 4 and 5, Algorithm 1), with alpha_eps following Definition 3.
///
/// The whole state serialises, so a checkpoint restores the schedule exactly (a NaN or infinite
/// episode average, which JSON has no number for, as the string `"NaN"`, `"inf"` or `"-inf"`);
/// deserialising validates the config, alpha_m, alpha_eps and the counters again.
///
/// ```
/// use moseac_sched::{MoseacConfig, MoseacScheduler};
/// use vts_core::{EpisodeStats, RewardScheme, UpdateTick};
///
/// let mut s = MoseacScheduler::new(MoseacConfig { psi: 0.1, ..MoseacConfig::default() }).unwrap();
/// for average in [3.0, 2.0, 1.0] {
///     s.on_episode_end(&EpisodeStats { shaped_return: average, task_return: 0.0, steps: 1, elapsed: 0.1 });
/// }
/// // A falling trend at the first check, 50 env steps in: alpha_m rises by psi.
/// assert!(s.on_update_tick(&UpdateTick { env_steps: 50, episodes: 3, gradient_steps: 50 }));
/// assert!((s.alpha_m() - 1.1).abs() < 1e-12);
/// assert!(s.alpha_eps() < 0.1);
/// assert!(s.pending_averages().is_empty());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "State")]
pub struct MoseacScheduler {
    config: MoseacConfig,
    alpha_m: f64,
    alpha_eps: f64,
    /// Episode-average rewards since the last check that used them (Algorithm 1's β_r).
    #[serde(with = "vts_core::nonfinite::vec")]
    averages: Vec<f64>,
    /// Episodes seen by `on_episode_end` since the start.
    episodes: u64,
    /// Checks made, whatever their outcome.
    checks: u64,
    /// Checks that changed alpha_m.
    raises: u64,
    /// `UpdateTick::env_steps` at the last check.
    env_steps_at_check: u64,
    /// `episodes` at the last check.
    episodes_at_check: u64,
}

/// The serialised form, checked before it becomes a scheduler.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct State {
    config: MoseacConfig,
    // A NaN, infinite or null alpha reaches the range checks below, which name it.
    #[serde(deserialize_with = "vts_core::nonfinite::or_null::deserialize")]
    alpha_m: f64,
    #[serde(deserialize_with = "vts_core::nonfinite::or_null::deserialize")]
    alpha_eps: f64,
    #[serde(with = "vts_core::nonfinite::vec")]
    averages: Vec<f64>,
    episodes: u64,
    checks: u64,
    raises: u64,
    env_steps_at_check: u64,
    episodes_at_check: u64,
}

impl TryFrom<State> for MoseacScheduler {
    type Error = ConfigError;

    fn try_from(s: State) -> Result<Self, ConfigError> {
        s.config.validate()?;
        let cap = s.config.alpha_m_max.unwrap_or(f64::MAX);
        if !(s.alpha_m >= s.config.alpha_m_init && s.alpha_m <= cap) {
            return Err(ConfigError::new(
                "alpha_m",
                &format!(
                    "between alpha_m_init ({}) and alpha_m_max ({cap})",
                    s.config.alpha_m_init
                ),
                s.alpha_m,
            ));
        }
        if let SlopeOver::Padded(slots) = s.config.slope
            && s.averages.len() as u64 > slots
        {
            return Err(ConfigError::new(
                "averages",
                &format!("at most slope.padded = {slots} pending averages"),
                s.averages.len(),
            ));
        }
        // Definition 3 of the stored alpha_m, to a relative 1e-9: another platform's `exp` may
        // round its last bit differently, nothing legitimate differs more.
        let expected = alpha_eps_for(s.alpha_m);
        // Written so that a NaN alpha_eps is refused too.
        let close = (s.alpha_eps - expected).abs() <= 1e-9 * expected;
        if !close {
            return Err(ConfigError::new(
                "alpha_eps",
                &format!(
                    "Definition 3 of alpha_m = {} (0.2 / (1 + exp(alpha_m - 1)) = {expected})",
                    s.alpha_m
                ),
                s.alpha_eps,
            ));
        }
        if s.raises > s.checks {
            return Err(ConfigError::new(
                "raises",
                &format!("at most checks = {}", s.checks),
                s.raises,
            ));
        }
        if s.episodes_at_check > s.episodes {
            return Err(ConfigError::new(
                "episodes_at_check",
                &format!("at most episodes = {}", s.episodes),
                s.episodes_at_check,
            ));
        }
        Ok(Self {
            config: s.config,
            alpha_m: s.alpha_m,
            // Kept as stored rather than recomputed, so a restore is exact even if another
            // platform's `exp` rounds differently.
            alpha_eps: s.alpha_eps,
            averages: s.averages,
            episodes: s.episodes,
            checks: s.checks,
            raises: s.raises,
            env_steps_at_check: s.env_steps_at_check,
            episodes_at_check: s.episodes_at_check,
        })
    }
}

impl MoseacScheduler {
    /// Validates `config` and starts the schedule at alpha_m = `alpha_m_init`, with alpha_eps
    /// from Definition 3, no averages collected and the last check at step and episode 0.
    ///
    /// # Errors
    ///
    /// The [`ConfigError`] of [`MoseacConfig::validate`] for a key out of its range.
    pub fn new(config: MoseacConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            alpha_m: config.alpha_m_init,
            alpha_eps: alpha_eps_for(config.alpha_m_init),
            averages: Vec::new(),
            episodes: 0,
            checks: 0,
            raises: 0,
            env_steps_at_check: 0,
            episodes_at_check: 0,
        })
    }

    /// The configuration the scheduler runs with.
    pub fn config(&self) -> &MoseacConfig {
        &self.config
    }

    /// The current gain alpha_m of Definition 1.
    pub fn alpha_m(&self) -> f64 {
        self.alpha_m
    }

    /// The current per-step penalty alpha_eps, Definition 3 of [`Self::alpha_m`].
    pub fn alpha_eps(&self) -> f64 {
        self.alpha_eps
    }

    /// The episode-average rewards collected since the last check that used them, oldest first.
    pub fn pending_averages(&self) -> &[f64] {
        &self.averages
    }

    /// How many checks have run, whatever their outcome.
    pub fn checks(&self) -> u64 {
        self.checks
    }

    /// How many checks raised alpha_m.
    pub fn raises(&self) -> u64 {
        self.raises
    }

    /// Whether `tick` is due for a check under [`MoseacConfig::check_every`].
    fn due(&self, tick: &UpdateTick) -> bool {
        match self.config.check_every {
            CheckEvery::EnvSteps(n) => tick.env_steps.saturating_sub(self.env_steps_at_check) >= n,
            CheckEvery::Episodes(n) => self.episodes.saturating_sub(self.episodes_at_check) >= n,
        }
    }

    /// One trend check (Definition 5 and the inner `if` of Algorithm 1). Returns whether alpha_m
    /// changed.
    fn check(&mut self, tick: &UpdateTick) -> bool {
        self.checks += 1;
        self.env_steps_at_check = tick.env_steps;
        self.episodes_at_check = self.episodes;
        let n = self.averages.len();
        // A diverged episode (a NaN or infinite average) raises nothing, wherever it sits: the
        // centred slope gives the middle of an odd count no weight, and an infinity can make
        // the slope -inf, where Definition 4's closed form (and the published code's scipy)
        // gives NaN.
        let finite = self.averages.iter().all(|a| a.is_finite());
        let k_r = match self.config.slope {
            // Definition 4; `None` with fewer than two averages.
            SlopeOver::Collected => slope(&self.averages),
            // The published code: the slots after the collected averages are zeros.
            SlopeOver::Padded(slots) => {
                let mut padded = std::mem::take(&mut self.averages);
                padded.resize(slots as usize, 0.0);
                slope(&padded)
            }
        };
        // With fewer than two averages nothing changes; they are kept for the next check (see
        // docs/moseac-sched.md) or discarded as Algorithm 1 does, by `short_check`.
        let Some(k_r) = k_r else {
            let discard = self.config.short_check == ShortCheck::Discard;
            if discard {
                self.averages.clear();
            }
            tracing::debug!(
                target: "moseac_sched",
                n,
                env_steps = tick.env_steps,
                discarded = discard,
                "trend check skipped: fewer than two episode averages"
            );
            return false;
        };
        // Algorithm 1: β_r = 0 after every check that regressed, whatever the outcome.
        self.averages.clear();
        // Definition 5: raise only on a falling trend (a diverged episode's average does not).
        if !finite || k_r.is_nan() || k_r >= 0.0 {
            tracing::debug!(target: "moseac_sched", n, slope = k_r, alpha_m = self.alpha_m, "trend check: no fall");
            return false;
        }
        let old_m = self.alpha_m;
        let old_eps = self.alpha_eps;
        // Definition 5, clamped to alpha_m_max: a raise that would cross the cap lands on it
        // exactly, one below it is Definition 5's. f64::MAX keeps alpha_m finite without a cap.
        let new_m = (old_m + self.config.psi).min(self.config.alpha_m_max.unwrap_or(f64::MAX));
        if new_m <= old_m {
            tracing::debug!(target: "moseac_sched", n, slope = k_r, alpha_m = old_m, "trend check: falling, but alpha_m is at its cap or psi is 0");
            return false;
        }
        self.alpha_m = new_m;
        // Definition 3 of the gain as clamped, so that alpha_eps stops with it at the cap.
        self.alpha_eps = alpha_eps_for(new_m);
        self.raises += 1;
        tracing::info!(
            target: "moseac_sched",
            n,
            slope = k_r,
            env_steps = tick.env_steps,
            old_alpha_m = old_m,
            alpha_m = new_m,
            old_alpha_eps = old_eps,
            alpha_eps = self.alpha_eps,
            "falling reward trend: alpha_m raised"
        );
        true
    }
}

impl RewardScheme for MoseacScheduler {
    /// Definition 1 with Definition 2's R_tau on a non-terminal step,
    /// `alpha_m * R_t * (t_min / t) - alpha_eps` with t the commanded duration (or the published
    /// code's `alpha_m * (R_t * (t_min / t) - alpha_eps)`, [`RewardForm`]); on a terminal step
    /// the task reward unscaled by default, as the published code does, so that the +500 / -500
    /// of a goal or crash keep their size whatever alpha_m has grown to, or shaped like any
    /// other ([`TerminalReward`]). A duration below t_min (or NaN) counts as t_min, so R_tau
    /// never exceeds 1.
    fn reward(&self, parts: &RewardParts) -> f64 {
        if parts.terminal && self.config.terminal == TerminalReward::Unscaled {
            return parts.task_reward;
        }
        // Definition 2; `f64::max` also maps a NaN duration to t_min.
        let t = parts.duration.max(self.config.t_min);
        let r_tau = self.config.t_min / t;
        match self.config.form {
            // Definition 1.
            RewardForm::Definition1 => self.alpha_m * parts.task_reward * r_tau - self.alpha_eps,
            RewardForm::GainOnPenalty => {
                self.alpha_m * (parts.task_reward * r_tau - self.alpha_eps)
            }
        }
    }

    /// Collects the episode's average shaped reward (Algorithm 1's β_r entry): per action, or
    /// over a fixed number of slots ([`MoseacConfig::episode_average`]).
    fn on_episode_end(&mut self, episode: &EpisodeStats) {
        let average = match self.config.episode_average {
            EpisodeAverage::PerAction => episode.average_reward(),
            EpisodeAverage::PerSlots(slots) => episode.shaped_return / slots as f64,
        };
        if let SlopeOver::Padded(slots) = self.config.slope
            && self.averages.len() as u64 >= slots
        {
            // A full buffer keeps the most recent averages.
            self.averages.remove(0);
        }
        self.averages.push(average);
        self.episodes += 1;
    }

    /// Runs a trend check if one is due under [`MoseacConfig::check_every`]; returns whether
    /// alpha_m changed.
    fn on_update_tick(&mut self, tick: &UpdateTick) -> bool {
        self.due(tick) && self.check(tick)
    }

    /// `alpha_m` and `alpha_eps`, for the training log.
    fn gauges(&self) -> Vec<(&'static str, f64)> {
        vec![("alpha_m", self.alpha_m), ("alpha_eps", self.alpha_eps)]
    }
}
