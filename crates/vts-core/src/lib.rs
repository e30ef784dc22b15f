//! The vocabulary of variable time step reinforcement learning (VTS-RL), shared by every crate of
//! moseac-rs: an agent picks a control *and how long to hold it*.
//!
//! - [`Action`]: a duration in seconds plus a control vector; [`DurationRange`] is the range an
//!   environment accepts, and maps a policy's `[-1, 1]` output onto it.
//! - [`VtsEnv`]: a Gymnasium-style environment whose `step` takes an [`Action`] and returns a
//!   [`Step`], with `terminated` and `truncated` kept apart.
//! - [`TaskEnv`]: what a training loop's evaluation needs beside [`VtsEnv`]: episodes that start
//!   from a task, the evaluation set drawn from a seed, what an episode's end means
//!   ([`EpisodeOutcome`]) and which [`Metric`]s the environment reports.
//! - [`RewardParts`] and [`RewardScheme`]: the environment reports the raw parts of a step (task
//!   reward, commanded duration, elapsed time, terminal flag); a reward scheme (MOSEAC's adaptive
//!   reward, SEAC's linear one, the plain task reward) turns them into the reward a learner sees.
//! - [`Transition`]: one replay entry, borrowed, so that storing it copies into a buffer and
//!   allocates nothing.
//! - [`nonfinite`]: serde helpers that keep NaN and infinite floats through JSON.
//!
//! The one design decision a newcomer asks about: the environment knows nothing of reward schemes.
//! Reward shaping is the algorithm's business, so the same environment serves MOSEAC, SEAC, CTCO and
//! fixed-rate SAC, and a scheme such as MOSEAC's can wrap anyone's environment.
//!
//! This crate has no tensor library and depends only on `serde` and `thiserror`.
//!
//! ```
//! use vts_core::{Action, DurationRange};
//!
//! let range = DurationRange::new(0.01, 1.0).unwrap();
//! // A policy's squashed output in [-1, 1] maps onto the duration range.
//! let action = Action::new(range.from_unit(-1.0), vec![25.0, -3.0]);
//! assert_eq!(action.duration, 0.01);
//! assert!(action.is_finite());
//! ```

mod action;
mod config;
mod env;
mod episodes;
pub mod nonfinite;
mod reward;
mod transition;

pub use action::{Action, DurationRange, RangeError};
pub use config::{ConfigError, number, shorten_numbers};
pub use env::{Event, Step, StepError, VtsEnv};
pub use episodes::{EpisodeOutcome, GOALLESS_METRICS, Metric, TaskEnv};
pub use reward::{EpisodeStats, RewardParts, RewardScheme, UpdateTick};
pub use transition::Transition;
