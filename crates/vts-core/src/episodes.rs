//! What a training loop's evaluation needs from an environment beyond [`VtsEnv`]: the
//! [`TaskEnv`] trait (how evaluation episodes are drawn from a seed, what an episode's end means,
//! which metrics it reports), with [`EpisodeOutcome`] and [`Metric`].

use std::fmt::Debug;

use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::{Event, VtsEnv};

/// How an evaluation counts the end of an episode.
///
/// ```
/// use vts_core::{EpisodeOutcome, Event};
/// assert_eq!(EpisodeOutcome::of_event(Event::Goal), EpisodeOutcome::Success);
/// assert_eq!(EpisodeOutcome::of_event(Event::Obstacle), EpisodeOutcome::Failure);
/// assert_eq!(EpisodeOutcome::of_event(Event::Wall), EpisodeOutcome::Neither);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EpisodeOutcome {
    /// The episode reached its goal.
    Success,
    /// The episode failed (a crash).
    Failure,
    /// Neither: the episode is going on, or was cut, or the environment has no goal.
    Neither,
}

impl EpisodeOutcome {
    /// The outcome an [`Event`] stands for: [`Event::is_success`] a success,
    /// [`Event::is_failure`] a failure, any other event neither.
    pub fn of_event(event: Event) -> Self {
        if event.is_success() {
            Self::Success
        } else if event.is_failure() {
            Self::Failure
        } else {
            Self::Neither
        }
    }
}

/// A number an evaluation reports per episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Metric {
    /// Whether the episode reached its goal ([`EpisodeOutcome::Success`]).
    Success,
    /// Whether the episode crashed ([`EpisodeOutcome::Failure`]).
    Crash,
    /// The sum of the episode's rewards.
    Return,
    /// The decisions taken (the paper's energy).
    Energy,
    /// The seconds that passed.
    Time,
}

/// The metrics of an environment without a goal or a hazard: return, decisions and time.
pub const GOALLESS_METRICS: &[Metric] = &[Metric::Return, Metric::Energy, Metric::Time];

/// An environment whose episodes start from a task: an explicit start a fixed evaluation set
/// can name, draw from a seed and replay.
///
/// A training loop needs this beside [`VtsEnv`] to evaluate a policy on the same episodes
/// every time, whatever the environment. The defaults suit an environment whose events carry
/// success and failure ([`EpisodeOutcome::of_event`]) and which reports return, decisions and
/// time ([`GOALLESS_METRICS`]); an environment with a goal lists [`Metric::Success`] and
/// [`Metric::Crash`] too.
///
/// ```
/// use vts_core::{Action, DurationRange, Event, Metric, RewardParts, Step, StepError, TaskEnv, VtsEnv};
///
/// /// A point on a line, started at a chosen place.
/// struct Line { x: f64 }
///
/// impl VtsEnv for Line {
///     type Info = f64;
///     fn reset(&mut self, seed: u64) -> (Vec<f64>, f64) {
///         let x = (seed % 10) as f64 / 10.0;
///         (self.reset_to_task(&x), x)
///     }
///     fn step(&mut self, a: &Action) -> Result<Step, StepError> {
///         self.x += a.control[0] * a.duration;
///         let parts = RewardParts { task_reward: -self.x.abs(), duration: a.duration, elapsed: a.duration, terminal: false };
///         Ok(Step { obs: vec![self.x], parts, terminated: false, truncated: false, event: Event::None })
///     }
///     fn obs_dim(&self) -> usize { 1 }
///     fn control_dim(&self) -> usize { 1 }
///     fn duration_range(&self) -> DurationRange { DurationRange::new(0.1, 1.0).unwrap() }
/// }
///
/// impl TaskEnv for Line {
///     type Task = f64;
///     fn task(&self) -> f64 { self.x }
///     fn reset_to_task(&mut self, task: &f64) -> Vec<f64> { self.x = *task; vec![self.x] }
///     fn evaluation_tasks(&self, seed: u64, n: usize) -> Vec<f64> {
///         (0..n as u64).map(|i| ((seed + i) % 10) as f64 / 10.0).collect()
///     }
/// }
///
/// let env = Line { x: 0.0 };
/// assert_eq!(env.evaluation_tasks(3, 2), vec![0.3, 0.4]);
/// assert!(!env.metrics().contains(&Metric::Success));
/// ```
pub trait TaskEnv: VtsEnv {
    /// One episode's start (for the kinematics task: the agent, the goal and the obstacle).
    type Task: Clone + Debug + PartialEq + Serialize + DeserializeOwned;

    /// The task of the episode under way.
    fn task(&self) -> Self::Task;

    /// Starts an episode on `task` and returns its first observation.
    fn reset_to_task(&mut self, task: &Self::Task) -> Vec<f64>;

    /// The `n` tasks of the evaluation set drawn from `seed`: the same seed gives the same
    /// tasks, and the first `k` of `n` are the tasks of `k`.
    fn evaluation_tasks(&self, seed: u64, n: usize) -> Vec<Self::Task>;

    /// What a step that ended with `event` means for its episode.
    fn outcome(&self, event: Event) -> EpisodeOutcome {
        EpisodeOutcome::of_event(event)
    }

    /// The metrics its evaluations report: return, decisions and time unless it says more.
    fn metrics(&self) -> &'static [Metric] {
        GOALLESS_METRICS
    }
}
