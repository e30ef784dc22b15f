//! [`PendulumEnv`] as a [`TaskEnv`]: an episode starts from a [`PendulumState`], evaluation sets
//! are states drawn from a seed, and the pendulum reports return, decisions and time (it has no
//! goal and no hazard).

use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use vts_core::TaskEnv;

use crate::env::{PendulumEnv, PendulumState};

/// The pendulum's episodes start from a state: [`VtsEnv::reset`](vts_core::VtsEnv::reset) draws
/// one, [`TaskEnv::reset_to_task`] sets one, and the evaluation set of `seed` is `n` states drawn
/// in turn from one `Pcg64` seeded with `seed`, each as `reset` draws its one.
///
/// ```
/// use vts_core::TaskEnv;
/// use vts_pendulum::{PendulumConfig, PendulumEnv};
/// let env = PendulumEnv::new(PendulumConfig::default()).unwrap();
/// let tasks = env.evaluation_tasks(7, 3);
/// assert_eq!(tasks[..2], env.evaluation_tasks(7, 2)[..]);
/// assert!(tasks.iter().all(|s| s.theta.abs() <= std::f64::consts::PI && s.thetadot.abs() <= 1.0));
/// ```
impl TaskEnv for PendulumEnv {
    type Task = PendulumState;

    /// The state now: the pendulum keeps no record of where its episode started, and its state
    /// is what a replay of the decision needs.
    fn task(&self) -> PendulumState {
        self.state()
    }

    /// [`PendulumEnv::reset_to`] of the state.
    ///
    /// # Panics
    ///
    /// If `thetadot` is beyond `max_speed` or either value is not finite, with
    /// [`PendulumEnv::reset_to`]'s error.
    fn reset_to_task(&mut self, task: &PendulumState) -> Vec<f64> {
        self.reset_to(task.theta, task.thetadot)
            .unwrap_or_else(|e| panic!("reset_to_task: {e}"))
    }

    fn evaluation_tasks(&self, seed: u64, n: usize) -> Vec<PendulumState> {
        let mut rng = Pcg64::seed_from_u64(seed);
        // The distribution of `reset`: theta uniform in [-pi, pi), then thetadot in [-1, 1).
        (0..n)
            .map(|_| {
                let theta = rng.random_range(-PI..PI);
                let thetadot = rng.random_range(-1.0..1.0);
                PendulumState { theta, thetadot }
            })
            .collect()
    }
}
