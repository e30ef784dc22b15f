//! The Newtonian kinematics environment of the MOSEAC paper (Appendix B): a point mass of 20 kg
//! on a friction surface in a 2 m x 2 m world, pushed by a force the agent holds for a duration it
//! chooses, towards a goal and past an obstacle. The contract is docs/env.md.
//!
//! - [`KinematicsEnv`] implements [`vts_core::VtsEnv`]: `reset(seed)` draws a [`Task`], `step`
//!   takes an [`Action`](vts_core::Action) `(duration, [fx, fy])` and returns a
//!   [`Step`](vts_core::Step) with the task reward and the [`Event`](vts_core::Event) that ended
//!   it (goal, obstacle, wall or none).
//! - [`EnvConfig`] holds the physics and limits (serde, `deny_unknown_fields`), with the friction
//!   coefficient from a [`Surface`] (`ice` by default, as in the published experiments) and the
//!   contact test from [`Collision`].
//! - [`Task`] is one episode's layout; [`evaluation_tasks`] is the fixed evaluation set, the same
//!   tasks for every algorithm.
//!
//! The design decision a newcomer asks about: contacts are **swept** along the step's path, not
//! tested at its end point as the published code does. With durations up to 1 s and speeds up to
//! 2 m/s a step can cover more than a metre, so an end-point test lets an agent learn to jump over
//! the 5 cm obstacle or past the goal with long steps, which rewards exactly the long steps a
//! variable time step method is meant to weigh against risk. Within a step the acceleration is
//! constant, so the path is a parabola and the first contact is the first root of a quartic,
//! found exactly (to 1e-13 s) rather than by sampling. [`Collision::Endpoint`] keeps the
//! published behaviour for comparison.
//!
//! ```
//! use vts_core::{Action, Event, VtsEnv};
//! use vts_env::{EnvConfig, KinematicsEnv, Task};
//!
//! let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
//! // The obstacle sits between the agent and the goal.
//! env.reset_to(Task { agent: [-0.6, 0.0], goal: [0.6, 0.0], obstacle: [0.0, 0.0] });
//! // One long push along x: the end point (x = 0.2) clears the obstacle, the path does not.
//! let step = env.step(&Action::new(0.8, vec![100.0, 0.0])).unwrap();
//! assert_eq!(step.event, Event::Obstacle);
//! assert!(step.terminated);
//! assert_eq!(step.parts.task_reward, -500.0);
//! assert!(step.parts.elapsed < 0.8, "the episode ended mid-step");
//! ```

mod config;
mod env;
mod path;
mod task;

pub use config::{Collision, ConfigError, EnvConfig, ParseError, Surface, limits};
pub use env::KinematicsEnv;
pub use task::{Task, TaskError, evaluation_tasks};
