//! Train SAC on your own variable time step environment: the duration is the first action
//! dimension, mapped from [-1, 1] onto the env's duration range.
//!
//! Run with `cargo run --release -p sac --example own_env`.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use sac::{ReplayBuffer, Sac, SacConfig};
use vts_core::{Action, DurationRange, Event, RewardParts, Step, StepError, Transition, VtsEnv};

/// A point on a line that must reach x = 1; it moves at the commanded speed for the commanded time.
struct Line {
    x: f64,
    steps: u32,
}

impl VtsEnv for Line {
    type Info = ();
    fn reset(&mut self, _seed: u64) -> (Vec<f64>, ()) {
        (self.x, self.steps) = (0.0, 0);
        (vec![self.x], ())
    }
    fn step(&mut self, a: &Action) -> Result<Step, StepError> {
        let t = self.duration_range().clamp(a.duration);
        let before = (1.0 - self.x).abs();
        self.x += a.control[0].clamp(-1.0, 1.0) * t;
        self.steps += 1;
        let done = (1.0 - self.x).abs() < 0.05;
        let task_reward = if done {
            10.0
        } else {
            before - (1.0 - self.x).abs()
        };
        let parts = RewardParts {
            task_reward,
            duration: t,
            elapsed: t,
            terminal: done,
        };
        let event = if done { Event::Goal } else { Event::None };
        Ok(Step {
            obs: vec![self.x],
            parts,
            terminated: done,
            truncated: self.steps >= 50,
            event,
        })
    }
    fn obs_dim(&self) -> usize {
        1
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn duration_range(&self) -> DurationRange {
        DurationRange::new(0.05, 0.5).unwrap()
    }
}

fn main() {
    let mut env = Line { x: 0.0, steps: 0 };
    let cfg = SacConfig {
        hidden: vec![64, 64],
        batch_size: 64,
        actor_lr: 1e-3,
        critic_lr: 1e-3,
        ..SacConfig::default()
    };
    let action_dim = 1 + env.control_dim(); // duration first, then the control
    let mut agent = Sac::new(env.obs_dim(), action_dim, &cfg, 0).unwrap();
    let mut buffer = ReplayBuffer::new(env.obs_dim(), action_dim, 10_000);
    let mut rng = Pcg64::seed_from_u64(0);
    let to_f32 = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    let (mut obs, ()) = env.reset(0);
    let (mut episodes, mut steps_in_episode) = (0, 0);
    for step in 0..3000 {
        let u = agent.act(&to_f32(&obs), false); // each in [-1, 1]
        let action = Action::new(
            env.duration_range().from_unit(u[0] as f64),
            vec![u[1] as f64],
        );
        let s = env.step(&action).unwrap();
        buffer.push(&Transition {
            obs: &to_f32(&obs),
            action: &u,
            reward: s.parts.task_reward as f32,
            next_obs: &to_f32(&s.obs),
            terminated: s.terminated,
            truncated: s.truncated,
            discount: cfg.gamma as f32,
        });
        steps_in_episode += 1;
        obs = if s.done() {
            episodes += 1;
            if episodes % 20 == 0 {
                println!("step {step}: episode {episodes} took {steps_in_episode} actions");
            }
            steps_in_episode = 0;
            env.reset(step).0
        } else {
            s.obs
        };
        if buffer.len() >= 500 {
            agent
                .update(&buffer.sample(cfg.batch_size, &mut rng, tch::Device::Cpu))
                .unwrap();
        }
    }
}
