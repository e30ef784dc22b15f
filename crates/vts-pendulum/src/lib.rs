//! Gymnasium's `Pendulum-v1` (Gymnasium 1.4, `gymnasium/envs/classic_control/pendulum.py` and
//! the `TimeLimit` of 200 steps its registration in `gymnasium/envs/__init__.py` adds), ported
//! exactly, with variable time steps: an action holds a torque for whole base steps of 0.05 s.
//!
//! - [`PendulumEnv`] implements [`vts_core::VtsEnv`]: `reset(seed)` draws a [`PendulumState`],
//!   [`PendulumEnv::reset_to`] sets one (as a comparison with Gymnasium needs), and `step` takes
//!   an [`Action`](vts_core::Action) `(duration, [torque])`, runs Gymnasium's step
//!   `k = round(duration / dt)` times (within `[t_min / dt, t_max / dt]`) with the torque held,
//!   stopping at the time limit, and sums their rewards, as the Python wrapper
//!   `vts_env.wrappers.VariableTimeStep` does; the step's duration is the one held, `k dt`.
//!   [`PendulumEnv::hold`] says also how many base steps ran and Gymnasium's reward over them,
//!   and [`PendulumEnv::gymnasium_return`] the episode's return as Gymnasium counts it.
//! - [`PendulumEnv`] implements [`vts_core::TaskEnv`] too, so `baselines` trains and evaluates on
//!   it: an episode's task is its start state, an evaluation set states drawn from a seed.
//! - [`PendulumConfig`] holds Gymnasium's constants (defaults `g` 10, `m` 1, `l` 1, `dt` 0.05 s,
//!   `max_speed` 8 rad/s, `max_torque` 2 N m, 200 base steps), the duration range and
//!   [`TaskReward`], the reward the learners see: Gymnasium's (a cost, <= 0, the default) or the
//!   same shifted by the largest cost per base step (>= 0); docs/algorithms.md says why.
//!
//! The design decision a newcomer asks about: the arithmetic is numpy's, type for type, so that
//! one step from a state gives Gymnasium's observation and reward (crates/vts-env-py/tests/
//! test_pendulum.py checks each step from the same state over 8,000 steps: the reward bit for
//! bit, the observation to one float32 ulp). Gymnasium's state is float64, but its action space
//! is float32, and under numpy 2 a float32 scalar times a Python float stays float32: the torque
//! is rounded to float32, clipped in float32, and `0.001 * u**2` and `3.0 / (m l^2) * u` are
//! float32 products widened only when added to a float64. Squares are numpy's `x ** 2`, the C
//! library's `pow(x, 2)`, which is not always `x * x`; sines and cosines are the C library's,
//! which numpy's are on some CPUs but not on others (numpy may use its own vectorised ones with
//! AVX-512, which can differ in the last bit). The observation is float32, as
//! Gymnasium's. A NaN or infinite action is refused (Gymnasium would carry the NaN into the
//! state), and the episode only ever truncates, never terminates.
//!
//! ```
//! use vts_core::{Action, VtsEnv};
//! use vts_pendulum::{PendulumConfig, PendulumEnv, TaskReward};
//!
//! let shifted = PendulumConfig { reward: TaskReward::Shifted, ..PendulumConfig::default() };
//! let mut env = PendulumEnv::new(shifted).unwrap();
//! // Hanging down, at rest.
//! env.reset_to(std::f64::consts::PI, 0.0).unwrap();
//! // Hold 2 N m for 0.5 s: ten base steps.
//! let held = env.hold(&Action::new(0.5, vec![2.0])).unwrap();
//! assert_eq!(held.base_steps, 10);
//! assert!(held.gymnasium_reward < 0.0 && held.step.parts.task_reward > 0.0);
//! // Twenty such holds reach the 200-step limit: truncated, not terminated.
//! for _ in 1..20 {
//!     env.step(&Action::new(0.5, vec![2.0])).unwrap();
//! }
//! assert_eq!(env.base_steps(), 200);
//! assert!(env.is_done());
//! ```

mod config;
mod env;
mod tasks;

pub use config::{PendulumConfig, TaskReward};
pub use env::{Held, PendulumEnv, PendulumState, StateError};
