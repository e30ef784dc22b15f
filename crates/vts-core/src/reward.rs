//! The reward's side of the contract: the raw parts an environment reports ([`RewardParts`]),
//! the episode and update events a scheme hears ([`EpisodeStats`], [`UpdateTick`]), and the
//! [`RewardScheme`] trait that shapes them.

use serde::{Deserialize, Serialize};

/// The raw parts of a step that a [`RewardScheme`] needs. Environments report these; they do not
/// shape rewards themselves.
///
/// ```
/// use vts_core::RewardParts;
/// let p = RewardParts { task_reward: 0.02, duration: 0.1, elapsed: 0.1, terminal: false };
/// assert!(!p.terminal);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RewardParts {
    /// The environment's task reward R_t (for the kinematics env: metres of progress towards the
    /// goal since the episode's start, D_origin - D_goal, or +500 / -500 on a terminal step).
    pub task_reward: f64,
    /// The duration the agent commanded, in seconds, after clamping to the env's range.
    pub duration: f64,
    /// The time that actually passed, in seconds (shorter than `duration` when the episode ended
    /// mid-step).
    pub elapsed: f64,
    /// Whether the step ended the episode in a terminal state (goal or crash).
    pub terminal: bool,
}

/// What a [`RewardScheme`] learns about a finished episode.
///
/// ```
/// use vts_core::EpisodeStats;
/// let e = EpisodeStats { shaped_return: 3.0, task_return: 1.0, steps: 3, elapsed: 0.9 };
/// assert_eq!(e.average_reward(), 1.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// The sum of the shaped rewards the learner saw (serialised through [`crate::nonfinite`],
    /// so that a diverged episode's NaN survives a JSON checkpoint taken mid-episode).
    #[serde(with = "crate::nonfinite")]
    pub shaped_return: f64,
    /// The sum of the task rewards.
    #[serde(with = "crate::nonfinite")]
    pub task_return: f64,
    /// The number of actions taken (the paper's energy).
    pub steps: u64,
    /// The time that passed, in seconds.
    #[serde(with = "crate::nonfinite")]
    pub elapsed: f64,
}

impl EpisodeStats {
    /// The average shaped reward per action (0 for an episode of no steps), the paper's
    /// per-episode R_a of Algorithm 1.
    pub fn average_reward(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.shaped_return / self.steps as f64
        }
    }
}

/// When a training loop reaches an update point (after its block of gradient steps).
///
/// ```
/// use vts_core::UpdateTick;
/// let t = UpdateTick { env_steps: 3000, episodes: 12, gradient_steps: 500 };
/// assert_eq!(t.env_steps, 3000);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct UpdateTick {
    /// Environment steps taken so far in training.
    pub env_steps: u64,
    /// Episodes finished so far in training.
    pub episodes: u64,
    /// Gradient steps taken so far.
    pub gradient_steps: u64,
}

/// Turns a step's [`RewardParts`] into the reward a learner trains on, and may adapt itself as
/// training goes (MOSEAC's scheduler does).
///
/// Only [`reward`](RewardScheme::reward) must be written; the hooks a fixed scheme has no use for
/// (learning from episodes and update points, gauges to log) do nothing by default.
///
/// The order a training loop calls them in, on each environment step: `reward` for the step,
/// then `on_episode_end` if the step ended an episode, then `on_update_tick` if the step is an
/// update point. So an episode that ends on an update point's step counts in that update's
/// check, as in the published MOSEAC code (`main.py`: the episode's average is collected before
/// the `t % update_every` block) and in `vts train`.
///
/// ```
/// use vts_core::{RewardParts, RewardScheme};
///
/// /// Pays the task reward minus a cost per second.
/// struct TimeCost(f64);
///
/// impl RewardScheme for TimeCost {
///     fn reward(&self, p: &RewardParts) -> f64 { p.task_reward - self.0 * p.elapsed }
///     fn gauges(&self) -> Vec<(&'static str, f64)> { vec![("time_cost", self.0)] }
/// }
///
/// let mut s = TimeCost(1.0);
/// let r = s.reward(&RewardParts { task_reward: 0.5, duration: 0.2, elapsed: 0.2, terminal: false });
/// assert!((r - 0.3).abs() < 1e-12);
/// // A fixed scheme never changes itself at an update point.
/// let tick = vts_core::UpdateTick { env_steps: 3000, episodes: 12, gradient_steps: 500 };
/// assert!(!s.on_update_tick(&tick));
/// ```
pub trait RewardScheme {
    /// The shaped reward of one step.
    fn reward(&self, parts: &RewardParts) -> f64;

    /// Called by the training loop when an episode ends (terminated or truncated). The default
    /// does nothing, for a scheme that does not learn from episodes.
    fn on_episode_end(&mut self, _episode: &EpisodeStats) {}

    /// Called by the training loop at each update point, after the gradient steps. Returns whether
    /// the scheme changed itself (so that the loop can log it). The default changes nothing and
    /// returns `false`.
    fn on_update_tick(&mut self, _tick: &UpdateTick) -> bool {
        false
    }

    /// Named values worth logging (MOSEAC: `alpha_m`, `alpha_eps`). The default is none, for a
    /// fixed scheme.
    fn gauges(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
}
