//! The environment's side of the contract: the [`VtsEnv`] trait, what a step returns ([`Step`],
//! [`Event`]) and why a step can be refused ([`StepError`]).

use serde::{Deserialize, Serialize};

use crate::{Action, DurationRange, RewardParts};

/// What happened during a step, for environments with goals and hazards.
///
/// ```
/// use vts_core::Event;
/// assert!(Event::Goal.is_success());
/// assert!(Event::Obstacle.is_failure());
/// assert_eq!(Event::Wall.as_str(), "wall");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Event {
    /// Nothing of note.
    #[default]
    None,
    /// The goal was reached: the episode terminates with success.
    Goal,
    /// The agent hit an obstacle: the episode terminates with failure.
    Obstacle,
    /// The agent touched the boundary of the world and stopped there; the episode goes on.
    Wall,
}

impl Event {
    /// Whether this event ends the episode successfully.
    pub fn is_success(self) -> bool {
        self == Event::Goal
    }

    /// Whether this event ends the episode in failure (a crash).
    pub fn is_failure(self) -> bool {
        self == Event::Obstacle
    }

    /// The lowercase name used in logs, CSV and JSON (`none`, `goal`, `obstacle`, `wall`).
    pub fn as_str(self) -> &'static str {
        match self {
            Event::None => "none",
            Event::Goal => "goal",
            Event::Obstacle => "obstacle",
            Event::Wall => "wall",
        }
    }
}

/// The result of one [`VtsEnv::step`].
///
/// ```
/// use vts_core::{Event, RewardParts, Step};
/// let s = Step {
///     obs: vec![0.0; 3],
///     parts: RewardParts { task_reward: 500.0, duration: 0.2, elapsed: 0.1, terminal: true },
///     terminated: true,
///     truncated: false,
///     event: Event::Goal,
/// };
/// assert!(s.done());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub obs: Vec<f64>,
    /// The raw reward parts of the step; a [`crate::RewardScheme`] turns them into a reward.
    pub parts: RewardParts,
    /// The episode ended in a terminal state (goal, crash): do not bootstrap.
    pub terminated: bool,
    /// The episode was cut by a time limit: the state is not terminal, bootstrap from it.
    pub truncated: bool,
    /// What happened during the step.
    pub event: Event,
}

impl Step {
    /// Whether the episode is over, terminated or truncated: the caller should reset.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// Why a step was refused. The environment's state is unchanged after an error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The action held a NaN or infinite value.
    #[error(
        "action has a non-finite value (duration {duration}, control {control:?}); the state is unchanged"
    )]
    NonFinite {
        /// The duration given, in seconds.
        duration: f64,
        /// The control given.
        control: Vec<f64>,
    },
    /// The control vector had the wrong length.
    #[error("action control has {got} components, the environment expects {expected}")]
    WrongDimension {
        /// How many components the environment expects.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// `step` was called after the episode ended, before `reset`.
    #[error("step called on a finished episode; call reset first")]
    EpisodeOver,
}

/// A variable time step environment, in the spirit of Gymnasium's `Env`.
///
/// ```
/// use vts_core::{Action, DurationRange, Event, RewardParts, Step, StepError, VtsEnv};
///
/// /// A one-dimensional point that moves at the commanded speed.
/// struct Line { x: f64 }
///
/// impl VtsEnv for Line {
///     type Info = ();
///     fn reset(&mut self, _seed: u64) -> (Vec<f64>, ()) { self.x = 0.0; (vec![self.x], ()) }
///     fn step(&mut self, a: &Action) -> Result<Step, StepError> {
///         if !a.is_finite() {
///             return Err(StepError::NonFinite { duration: a.duration, control: a.control.clone() });
///         }
///         let t = self.duration_range().clamp(a.duration);
///         self.x += a.control[0] * t;
///         let parts = RewardParts { task_reward: -self.x.abs(), duration: t, elapsed: t, terminal: false };
///         Ok(Step { obs: vec![self.x], parts, terminated: false, truncated: false, event: Event::None })
///     }
///     fn obs_dim(&self) -> usize { 1 }
///     fn control_dim(&self) -> usize { 1 }
///     fn duration_range(&self) -> DurationRange { DurationRange::new(0.01, 1.0).unwrap() }
/// }
///
/// let mut env = Line { x: 3.0 };
/// let (obs, ()) = env.reset(7);
/// assert_eq!(obs, vec![0.0]);
/// let step = env.step(&Action::new(0.5, vec![2.0])).unwrap();
/// assert_eq!(step.obs, vec![1.0]);
/// ```
pub trait VtsEnv {
    /// Extra information returned by [`VtsEnv::reset`] (for the kinematics env: the task drawn).
    type Info;

    /// Starts a new episode drawn from `seed` and returns its first observation.
    fn reset(&mut self, seed: u64) -> (Vec<f64>, Self::Info);

    /// Applies `action` for its duration. A NaN or infinite action is an error and leaves the
    /// state unchanged; finite values outside their range are clamped.
    fn step(&mut self, action: &Action) -> Result<Step, StepError>;

    /// The length of an observation.
    fn obs_dim(&self) -> usize;

    /// The length of the control vector of an [`Action`].
    fn control_dim(&self) -> usize;

    /// The durations this environment accepts.
    fn duration_range(&self) -> DurationRange;
}
