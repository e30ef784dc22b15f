//! Tasks: where the agent starts, where the goal and the obstacle are.

use rand::{Rng, RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::config::EnvConfig;

/// One episode's layout: the agent's start, the goal and the obstacle, in metres.
///
/// ```
/// use vts_env::{EnvConfig, Task};
/// let task = Task { agent: [-0.5, 0.0], goal: [0.5, 0.0], obstacle: [0.0, 0.5] };
/// assert!(task.validate(&EnvConfig::default()).is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// The agent's start position (x, y), in metres.
    pub agent: [f64; 2],
    /// The goal's position (x, y), in metres.
    pub goal: [f64; 2],
    /// The obstacle's centre (x, y), in metres.
    pub obstacle: [f64; 2],
}

/// Why an explicit [`Task`] was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "task {what} must be finite and inside the world [-{half_extent}, {half_extent}]^2, got {got:?}"
)]
pub struct TaskError {
    /// Which point is at fault: `agent`, `goal` or `obstacle`.
    pub what: &'static str,
    /// The point given, in metres.
    pub got: [f64; 2],
    /// The world's half-extent, in metres.
    pub half_extent: f64,
}

impl Task {
    /// Draws a task uniformly in the world, by the contract's reset rule: the goal is re-drawn
    /// while it is within `contact_radius` of the agent, the obstacle while it is within
    /// `contact_radius` of the agent or of the goal.
    ///
    /// Draws are in the order agent, goal (repeated), obstacle (repeated), each point x then y,
    /// so a seeded generator gives the same task on every platform.
    ///
    /// # Panics
    ///
    /// If `config` does not pass [`EnvConfig::validate`] (whose bounds on the world and the
    /// contact radius are what make the re-draws end), with its message.
    pub fn random(rng: &mut impl Rng, config: &EnvConfig) -> Task {
        if let Err(err) = config.validate() {
            panic!("Task::random: {err}");
        }
        Self::draw(rng, config)
    }

    /// [`Task::random`] for a `config` already validated (an environment's own, at every
    /// reset; an evaluation set's, once for all its tasks).
    pub(crate) fn draw(rng: &mut impl Rng, config: &EnvConfig) -> Task {
        let e = config.world_half_extent;
        let r = config.contact_radius;
        let mut point = || [rng.random_range(-e..=e), rng.random_range(-e..=e)];
        let agent = point();
        let mut goal = point();
        while distance(goal, agent) <= r {
            goal = point();
        }
        let mut obstacle = point();
        while distance(obstacle, agent) <= r || distance(obstacle, goal) <= r {
            obstacle = point();
        }
        Task {
            agent,
            goal,
            obstacle,
        }
    }

    /// Checks that every point is finite and inside the world of `config`.
    ///
    /// A valid task may start the agent within `contact_radius` of the goal or the obstacle; its
    /// first step then ends the episode at once (elapsed time 0) under `collision = "swept"`,
    /// and at that step's end point, if it is still in contact, under `"endpoint"`.
    pub fn validate(&self, config: &EnvConfig) -> Result<(), TaskError> {
        let e = config.world_half_extent;
        for (what, p) in [
            ("agent", self.agent),
            ("goal", self.goal),
            ("obstacle", self.obstacle),
        ] {
            if !p.iter().all(|c| c.is_finite() && c.abs() <= e) {
                return Err(TaskError {
                    what,
                    got: p,
                    half_extent: e,
                });
            }
        }
        Ok(())
    }
}

/// The fixed evaluation set: `n` tasks drawn with [`Task::random`] from one `Pcg64` generator
/// seeded with `seed`.
///
/// # Panics
///
/// As [`Task::random`], if `config` does not pass [`EnvConfig::validate`].
///
/// Every algorithm is evaluated on the same tasks by passing the same seed; the result is the same
/// on every call and platform, and the first `k` tasks of a longer set equal a set of `k`.
///
/// ```
/// use vts_env::{EnvConfig, evaluation_tasks};
/// let cfg = EnvConfig::default();
/// let a = evaluation_tasks(7, 20, &cfg);
/// assert_eq!(a, evaluation_tasks(7, 20, &cfg));
/// assert_eq!(a[..5], evaluation_tasks(7, 5, &cfg)[..]);
/// assert_ne!(a, evaluation_tasks(8, 20, &cfg));
/// ```
pub fn evaluation_tasks(seed: u64, n: usize, config: &EnvConfig) -> Vec<Task> {
    if let Err(err) = config.validate() {
        panic!("evaluation_tasks: {err}");
    }
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..n).map(|_| Task::draw(&mut rng, config)).collect()
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_tasks_keep_their_points_apart_and_inside() {
        let cfg = EnvConfig::default();
        for task in evaluation_tasks(1, 2000, &cfg) {
            task.validate(&cfg).unwrap();
            assert!(distance(task.goal, task.agent) > cfg.contact_radius);
            assert!(distance(task.obstacle, task.agent) > cfg.contact_radius);
            assert!(distance(task.obstacle, task.goal) > cfg.contact_radius);
        }
    }

    #[test]
    fn validation_names_the_bad_point() {
        let cfg = EnvConfig::default();
        let ok = Task {
            agent: [0.0, 0.0],
            goal: [1.0, -1.0],
            obstacle: [0.5, 0.5],
        };
        ok.validate(&cfg).unwrap();
        let err = Task {
            goal: [1.5, 0.0],
            ..ok
        }
        .validate(&cfg)
        .unwrap_err();
        assert_eq!(err.what, "goal");
        let err = Task {
            obstacle: [f64::NAN, 0.0],
            ..ok
        }
        .validate(&cfg)
        .unwrap_err();
        assert_eq!(err.what, "obstacle");
        assert!(
            err.to_string().contains("inside the world [-1, 1]^2"),
            "{err}"
        );
    }

    #[test]
    fn tasks_round_trip_through_toml() {
        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct Set {
            tasks: Vec<Task>,
        }
        let set = Set {
            tasks: evaluation_tasks(3, 4, &EnvConfig::default()),
        };
        let back: Set = toml::from_str(&toml::to_string(&set).unwrap()).unwrap();
        assert_eq!(back, set);
    }
}
