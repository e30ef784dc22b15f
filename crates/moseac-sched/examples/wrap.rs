//! Wraps a toy variable time step environment's reward with MOSEAC's adaptive reward, running a
//! random-duration policy through the same calls a trainer makes.

use moseac_sched::{MoseacConfig, MoseacScheduler};
use vts_core::{
    Action, DurationRange, EpisodeStats, Event, RewardParts, RewardScheme, Step, StepError,
    UpdateTick, VtsEnv,
};

/// A point on a line that must reach x = 1; the task reward is the progress made in a step.
struct Line {
    x: f64,
    steps: u64,
}

impl VtsEnv for Line {
    type Info = ();

    fn reset(&mut self, _seed: u64) -> (Vec<f64>, ()) {
        (self.x, self.steps) = (0.0, 0);
        (vec![self.x], ())
    }

    fn step(&mut self, a: &Action) -> Result<Step, StepError> {
        let t = self.duration_range().clamp(a.duration);
        let before = self.x;
        self.x += a.control[0] * t;
        self.steps += 1;
        let goal = self.x >= 1.0;
        let task_reward = if goal { 500.0 } else { self.x - before };
        let parts = RewardParts {
            task_reward,
            duration: t,
            elapsed: t,
            terminal: goal,
        };
        let truncated = !goal && self.steps >= 50;
        let event = if goal { Event::Goal } else { Event::None };
        Ok(Step {
            obs: vec![self.x],
            parts,
            terminated: goal,
            truncated,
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
        DurationRange::new(0.01, 1.0).expect("a valid range")
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut env = Line { x: 0.0, steps: 0 };
    // t_min must be the environment's shortest duration, so that R_tau lies in (0, 1].
    let config = MoseacConfig {
        t_min: env.duration_range().min(),
        psi: 0.1,
        ..MoseacConfig::default()
    };
    let mut sched = MoseacScheduler::new(config)?;
    let (mut env_steps, mut episodes) = (0_u64, 0_u64);
    for episode in 0..20_u64 {
        env.reset(episode);
        let mut stats = EpisodeStats {
            shaped_return: 0.0,
            task_return: 0.0,
            steps: 0,
            elapsed: 0.0,
        };
        loop {
            // A stand-in policy: slower and longer-held actions as the episodes go on.
            let duration = 0.01 + 0.05 * episode as f64;
            let step = env.step(&Action::new(duration, vec![0.5 / (1.0 + episode as f64)]))?;
            let reward = sched.reward(&step.parts); // what the learner would store and train on
            stats.shaped_return += reward;
            stats.task_return += step.parts.task_reward;
            stats.steps += 1;
            stats.elapsed += step.parts.elapsed;
            env_steps += 1;
            // An episode that ends on this step is collected before this step's update point
            // (the order `vts_core::RewardScheme` documents).
            let done = step.done();
            if done {
                sched.on_episode_end(&stats);
                episodes += 1;
            }
            // The trainer's update point: every 50 env steps.
            if env_steps.is_multiple_of(50) {
                let tick = UpdateTick {
                    env_steps,
                    episodes,
                    gradient_steps: env_steps,
                };
                if sched.on_update_tick(&tick) {
                    println!("env step {env_steps}: {:?}", sched.gauges());
                }
            }
            if done {
                break;
            }
        }
    }
    println!(
        "final alpha_m {:.3}, alpha_eps {:.4}, {} raises in {} checks",
        sched.alpha_m(),
        sched.alpha_eps(),
        sched.raises(),
        sched.checks()
    );
    Ok(())
}
