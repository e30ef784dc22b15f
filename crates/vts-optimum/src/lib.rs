//! The optimum of a kinematics task: how fast any controller could possibly reach the goal, so
//! that a policy's time and actions can be read against the best possible rather than only
//! against another policy. docs/optimum.md is the argument.
//!
//! - [`lower_bound`] is a time no sequence of actions can beat, in closed form from the
//!   environment's contract (docs/env.md): each axis is at best a frictionless double
//!   integrator with a speed cap, the speed in the plane at best grows by the push less the
//!   friction impulse, and contact needs no braking. [`fewest_actions_bound`] is the same for
//!   the number of actions.
//! - [`optimum`] searches plans of 1..=K actions ([`Plan`], each action a duration and a force)
//!   for the one that reaches the goal soonest, every candidate played through the real
//!   `KinematicsEnv::step` ([`rollout`]), so an obstacle crash is a failure and walls stop the
//!   agent as the contract says. [`Optimum`] holds both; [`optima`] does a list of tasks on a
//!   few threads.
//! - [`BoundsRow`] is one row of the bounds CSV that `cargo xtask bounds` writes
//!   ([`evaluation_bounds`] of the evaluation set, [`write_bounds`], [`read_bounds`]) and the
//!   report reads.
//!
//! The design decision a newcomer asks about: the search plays plans through the environment
//! instead of solving the dynamics in closed form. The environment is the contract, with its
//! friction impulse, per-axis clamps, swept contact and wall stops; a separate model of it
//! would be a second physics to keep in step, and any plan it found could fail in the real
//! step. A search gives only an upper bound on the optimum, so it is paired with a proved lower
//! bound: where the two meet, the plan is optimal.
//!
//! ```
//! use vts_env::{EnvConfig, Task};
//! use vts_optimum::{SearchConfig, optimum};
//!
//! let cfg = EnvConfig::default();
//! // Half a metre straight along x, the obstacle far away: one action suffices.
//! let task = Task { agent: [-0.25, 0.0], goal: [0.25, 0.0], obstacle: [0.0, 0.9] };
//! let search = SearchConfig { max_actions: 2, ..SearchConfig::default() };
//! let o = optimum(&task, &cfg, &search);
//! let best = o.best.expect("a plan reaches the goal");
//! assert_eq!(o.fewest_actions, Some(1));
//! assert!(o.lower_bound_s <= best.time_s && best.time_s < 0.7);
//! ```

mod bound;
mod bounds;
mod plan;
mod search;

pub use bound::{chebyshev_gap, fewest_actions_bound, lower_bound, reach_time};
pub use bounds::{
    BOUNDS_COLUMNS, BoundsRow, Error, Summary, evaluation_bounds, read_bounds, run_env,
    write_bounds, write_bounds_file,
};
pub use plan::{Ending, Plan, PlanAction, Rollout, rollout};
pub use search::{Found, Optimum, SearchConfig, optima, optimum};
