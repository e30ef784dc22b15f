//! Runs one episode of the kinematics environment with a hand-written policy: push towards the
//! goal, in steps of 0.2 s. The same code is shown in the crate's README.
//!
//! `cargo run -p vts-env --example episode`

use vts_core::{Action, VtsEnv};
use vts_env::{EnvConfig, KinematicsEnv};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut env = KinematicsEnv::new(EnvConfig::default())?;
    let (mut obs, task) = env.reset(42);
    println!("task: {task:?}");
    loop {
        // obs = [x, y, obstacle x, y, goal x, y, vx, vy, last duration, last fx, fy]
        let (dx, dy) = (obs[4] - obs[0], obs[5] - obs[1]);
        let norm = dx.hypot(dy).max(1e-9);
        let action = Action::new(0.2, vec![100.0 * dx / norm, 100.0 * dy / norm]);
        let step = env.step(&action)?;
        if step.done() {
            println!(
                "{} after {} actions and {:.2} s (terminated: {}, truncated: {})",
                step.event.as_str(),
                env.steps(),
                env.elapsed(),
                step.terminated,
                step.truncated,
            );
            return Ok(());
        }
        obs = step.obs;
    }
}
