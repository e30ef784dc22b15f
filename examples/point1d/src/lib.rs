//! A variable time step environment written outside moseac-rs's crates, and MOSEAC trained on
//! it through the public API: the walk-through of docs/own-environment.md.
//!
//! - [`Point1d`]: a point on the line `[-1, 1]` m that moves at a commanded speed for a commanded
//!   duration towards a goal. It implements [`vts_core::VtsEnv`] (reset, step) and
//!   [`vts_core::TaskEnv`] (episodes started from a [`Start`], the evaluation set drawn from a
//!   seed, success at the goal).
//! - [`Point1dConfig`]: its `[env]` section, which implements [`baselines::EnvSpec`]: what the
//!   training loop needs to know before it builds one.
//! - [`train`]: MOSEAC's paper configuration moved onto this environment
//!   ([`baselines::RunConfig::with_env`]) and trained for a few hundred steps.
//!
//! The design decision a newcomer asks about: the environment returns the raw parts of a step
//! ([`vts_core::RewardParts`]: the task reward, the duration, the time that passed), never a
//! shaped reward. MOSEAC's adaptive reward is the training loop's business, so the same
//! environment trains under SEAC's reward or fixed-rate SAC by changing the configuration only.
//!
//! ```no_run
//! let summary = point1d::train(400, 0).unwrap();
//! println!("{} gradient steps, success {}", summary.updates, summary.success_rate);
//! ```

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use vts_core::{
    Action, ConfigError, DurationRange, Event, Metric, RewardParts, Step, StepError, TaskEnv,
    VtsEnv,
};

/// The task reward for reaching the goal.
const GOAL_REWARD: f64 = 10.0;
/// The task reward per metre of progress towards the goal.
const PROGRESS_REWARD: f64 = 10.0;

/// The environment's `[env]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Point1dConfig {
    /// The shortest duration, in seconds (MOSEAC's paper configuration asks 0.01).
    pub t_min: f64,
    /// The longest duration, in seconds.
    pub t_max: f64,
    /// The fastest speed, in m/s: a policy output of 1.
    pub max_speed: f64,
    /// How close to the goal counts as reaching it, in metres.
    pub goal_radius: f64,
    /// Decisions before an episode is cut.
    pub max_steps: u32,
}

impl Default for Point1dConfig {
    fn default() -> Self {
        Self {
            t_min: 0.01,
            t_max: 0.5,
            max_speed: 1.0,
            goal_radius: 0.05,
            max_steps: 100,
        }
    }
}

/// An episode's start: where the point is and where its goal is, in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Start {
    /// The point's position.
    pub x: f64,
    /// The goal's position.
    pub goal: f64,
}

/// A point on the line `[-1, 1]` m, moved at a speed held for a duration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point1d {
    config: Point1dConfig,
    start: Start,
    x: f64,
    steps: u32,
    done: bool,
}

impl Point1d {
    /// The environment of `config`, on the task of `reset(0)`.
    pub fn new(config: Point1dConfig) -> Self {
        let mut env = Self {
            config,
            start: Start { x: 0.0, goal: 0.0 },
            x: 0.0,
            steps: 0,
            done: false,
        };
        env.reset(0);
        env
    }

    /// The point's position, in metres.
    pub fn position(&self) -> f64 {
        self.x
    }

    fn observation(&self) -> Vec<f64> {
        vec![self.x, self.start.goal - self.x]
    }

    /// A start drawn from `rng`: both points uniform on the line, the goal re-drawn while it is
    /// within two goal radii of the point.
    fn draw(&self, rng: &mut Pcg64) -> Start {
        let x = rng.random_range(-1.0..=1.0);
        loop {
            let goal = rng.random_range(-1.0..=1.0);
            if f64::abs(goal - x) > 2.0 * self.config.goal_radius {
                return Start { x, goal };
            }
        }
    }
}

impl VtsEnv for Point1d {
    type Info = Start;

    fn reset(&mut self, seed: u64) -> (Vec<f64>, Start) {
        let start = self.draw(&mut Pcg64::seed_from_u64(seed));
        (self.reset_to_task(&start), start)
    }

    fn step(&mut self, action: &Action) -> Result<Step, StepError> {
        if self.done {
            return Err(StepError::EpisodeOver);
        }
        if action.control.len() != 1 {
            return Err(StepError::WrongDimension {
                expected: 1,
                got: action.control.len(),
            });
        }
        if !action.is_finite() {
            return Err(StepError::NonFinite {
                duration: action.duration,
                control: action.control.clone(),
            });
        }
        let t = self.duration_range().clamp(action.duration);
        let v = action.control[0].clamp(-self.config.max_speed, self.config.max_speed);
        let goal = self.start.goal;
        let before = (self.x - goal).abs();
        let moved = (self.x + v * t).clamp(-1.0, 1.0);
        // Reached when the point passes the goal or ends within its radius.
        let reached = (self.x - goal).signum() != (moved - goal).signum()
            || (moved - goal).abs() <= self.config.goal_radius;
        self.x = if reached { goal } else { moved };
        self.steps += 1;
        let after = (self.x - goal).abs();
        let task_reward =
            PROGRESS_REWARD * (before - after) + if reached { GOAL_REWARD } else { 0.0 };
        let truncated = !reached && self.steps >= self.config.max_steps;
        self.done = reached || truncated;
        Ok(Step {
            obs: self.observation(),
            parts: RewardParts {
                task_reward,
                duration: t,
                elapsed: t,
                terminal: reached,
            },
            terminated: reached,
            truncated,
            event: if reached { Event::Goal } else { Event::None },
        })
    }

    fn obs_dim(&self) -> usize {
        2
    }

    fn control_dim(&self) -> usize {
        1
    }

    fn duration_range(&self) -> DurationRange {
        DurationRange::new(self.config.t_min, self.config.t_max)
            .expect("a validated config has 0 < t_min <= t_max")
    }
}

impl TaskEnv for Point1d {
    type Task = Start;

    fn task(&self) -> Start {
        self.start
    }

    fn reset_to_task(&mut self, start: &Start) -> Vec<f64> {
        self.start = *start;
        self.x = start.x;
        self.steps = 0;
        self.done = false;
        self.observation()
    }

    fn evaluation_tasks(&self, seed: u64, n: usize) -> Vec<Start> {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..n).map(|_| self.draw(&mut rng)).collect()
    }

    fn metrics(&self) -> &'static [Metric] {
        &[
            Metric::Success,
            Metric::Return,
            Metric::Energy,
            Metric::Time,
        ]
    }
}

impl baselines::EnvSpec for Point1dConfig {
    type Env = Point1d;

    fn validate(&self) -> Result<(), ConfigError> {
        if !(self.t_min.is_finite() && self.t_min > 0.0) {
            return Err(ConfigError::new(
                "t_min",
                "a finite number > 0 (seconds)",
                self.t_min,
            ));
        }
        if !(self.t_max.is_finite() && self.t_max >= self.t_min) {
            return Err(ConfigError::new(
                "t_max",
                "a finite number >= t_min (seconds)",
                self.t_max,
            ));
        }
        if !(self.max_speed.is_finite() && self.max_speed > 0.0) {
            return Err(ConfigError::new(
                "max_speed",
                "a finite number > 0 (m/s)",
                self.max_speed,
            ));
        }
        if !(self.goal_radius > 0.0 && self.goal_radius < 0.5) {
            return Err(ConfigError::new(
                "goal_radius",
                "in (0, 0.5) metres",
                self.goal_radius,
            ));
        }
        if self.max_steps == 0 {
            return Err(ConfigError::new("max_steps", "an integer >= 1", 0));
        }
        Ok(())
    }

    fn build(&self, episode_steps: u32) -> Result<Point1d, ConfigError> {
        baselines::EnvSpec::validate(self)?;
        let mut config = self.clone();
        config.max_steps = config.max_steps.max(episode_steps);
        Ok(Point1d::new(config))
    }

    fn durations(&self) -> DurationRange {
        DurationRange::new(self.t_min, self.t_max)
            .expect("a validated config has 0 < t_min <= t_max")
    }

    fn max_control(&self) -> f64 {
        self.max_speed
    }

    fn max_steps(&self) -> u32 {
        self.max_steps
    }

    fn obs_dim(&self) -> usize {
        2
    }

    fn control_dim(&self) -> usize {
        1
    }

    fn validate_task(&self, index: usize, start: &Start) -> Result<(), baselines::ConfigError> {
        if [start.x, start.goal]
            .iter()
            .all(|p| p.is_finite() && p.abs() <= 1.0)
        {
            Ok(())
        } else {
            Err(baselines::ConfigError::InvalidTask {
                index,
                message: format!("both points must be in [-1, 1] m, got {start:?}"),
            })
        }
    }

    fn position(env: &Point1d) -> Option<[f64; 2]> {
        Some([env.position(), 0.0])
    }
}

/// What [`train`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Environment steps (decisions) taken.
    pub env_steps: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Gradient steps taken.
    pub updates: u64,
    /// MOSEAC's alpha_m at the end.
    pub alpha_m: f64,
    /// The evaluation's share of episodes that reached the goal.
    pub success_rate: f64,
    /// The evaluation's mean decisions per episode.
    pub avg_energy: f64,
    /// The evaluation's mean seconds per episode.
    pub avg_time_s: f64,
    /// The evaluation's mean shaped return.
    pub avg_return: f64,
}

/// Trains MOSEAC (the paper's configuration, `configs/moseac.toml`) on [`Point1d`] for `steps`
/// decisions from `seed`, the first 100 of them random and the updates from then on, and
/// evaluates the deterministic policy on 5 tasks.
pub fn train(steps: u64, seed: u64) -> anyhow::Result<Summary> {
    let mut config =
        baselines::paper_config(baselines::Algo::Moseac).with_env(Point1dConfig::default())?;
    config.seed = seed;
    config.total_steps = steps;
    config.train.random_steps = 100;
    config.train.learning_starts = 100;
    config.train.eval_episodes = 5;
    let mut trainer = baselines::Trainer::new(config)?;
    while !trainer.finished() {
        trainer.step()?;
    }
    let results = trainer.evaluate(&trainer.eval_tasks())?;
    let s = baselines::averages(&results);
    Ok(Summary {
        env_steps: trainer.env_steps(),
        episodes: trainer.episodes(),
        updates: trainer.agent().updates(),
        alpha_m: trainer.reward().alphas().map_or(f64::NAN, |(m, _)| m),
        success_rate: s.success_rate,
        avg_energy: s.avg_energy,
        avg_time_s: s.avg_time_s,
        avg_return: s.avg_return,
    })
}
