//! The Newtonian kinematics environment: one step as docs/env.md ("One step") defines it.

use glam::DVec2;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use vts_core::{
    Action, DurationRange, Event, Metric, RewardParts, Step, StepError, TaskEnv, VtsEnv,
};

use crate::config::{Collision, ConfigError, EnvConfig};
use crate::path::{Path, clamp_each};
use crate::task::{Task, TaskError};

/// The length of an observation.
const OBS_DIM: usize = 11;
/// The length of an action's control vector: force x, y.
const CONTROL_DIM: usize = 2;
/// Events closer in time than this, in seconds, count as simultaneous (spec, step 6).
const SAME_TIME: f64 = 1e-9;
/// The task reward for reaching the goal (paper, Appendix B, reward settings table).
const GOAL_REWARD: f64 = 500.0;
/// The task reward for hitting the obstacle (paper, Appendix B, reward settings table).
const CRASH_REWARD: f64 = -500.0;

/// A point mass on a friction surface, driven by a force held for a chosen duration.
///
/// Build it with [`KinematicsEnv::new`], start an episode with [`VtsEnv::reset`] (a task drawn
/// from a seed) or [`KinematicsEnv::reset_to`] (an explicit task), and drive it with
/// [`VtsEnv::step`]. The environment comes out of `new` with the task of `reset(0)`, ready to step.
///
/// ```
/// use vts_core::{Action, VtsEnv};
/// use vts_env::{EnvConfig, KinematicsEnv, Task};
///
/// let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
/// env.reset_to(Task { agent: [0.0, 0.0], goal: [0.5, 0.5], obstacle: [-0.5, 0.5] });
/// // Push diagonally towards the goal for 0.3 s.
/// let step = env.step(&Action::new(0.3, vec![100.0, 100.0])).unwrap();
/// assert!(step.parts.task_reward > 0.0, "the agent got closer to the goal");
/// assert_eq!(env.steps(), 1);
/// ```
/// It serialises (with serde) so that a training checkpoint can resume mid-episode; a
/// deserialised one is checked as [`KinematicsEnv::new`] and [`Task::validate`] check theirs,
/// and its derived values (the duration range, the friction) must be those of its
/// configuration.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Stored")]
pub struct KinematicsEnv {
    config: EnvConfig,
    range: DurationRange,
    /// mu * g, the friction deceleration in m/s^2 (spec, step 3).
    friction: f64,
    task: Task,
    #[serde(with = "xy")]
    goal: DVec2,
    #[serde(with = "xy")]
    obstacle: DVec2,
    #[serde(with = "xy")]
    pos: DVec2,
    #[serde(with = "xy")]
    vel: DVec2,
    last_duration: f64,
    #[serde(with = "xy")]
    last_force: DVec2,
    /// D_origin: the distance from the episode's start position to the goal, in metres, fixed at
    /// reset for the whole episode (spec, step 7; the published code's `original_dis`).
    origin_distance: f64,
    steps: u32,
    elapsed: f64,
    done: bool,
}

/// What a validated `config` fixes for good: the duration range and the friction deceleration
/// mu * g (spec, step 3), for [`KinematicsEnv::new`] and for the check of a deserialised one,
/// which must find exactly these.
fn derived(config: &EnvConfig) -> (DurationRange, f64) {
    let range = DurationRange::new(config.t_min, config.t_max)
        .expect("validate checked 0 < t_min <= t_max, both finite");
    (range, config.mu() * config.gravity)
}

/// The serialised form of a [`KinematicsEnv`], checked before it becomes one.
#[derive(serde::Deserialize)]
struct Stored {
    config: EnvConfig,
    range: DurationRange,
    friction: f64,
    task: Task,
    #[serde(with = "xy")]
    goal: DVec2,
    #[serde(with = "xy")]
    obstacle: DVec2,
    #[serde(with = "xy")]
    pos: DVec2,
    #[serde(with = "xy")]
    vel: DVec2,
    last_duration: f64,
    #[serde(with = "xy")]
    last_force: DVec2,
    origin_distance: f64,
    steps: u32,
    elapsed: f64,
    done: bool,
}

impl TryFrom<Stored> for KinematicsEnv {
    type Error = String;

    fn try_from(s: Stored) -> Result<Self, String> {
        s.config.validate().map_err(|e| e.to_string())?;
        s.task.validate(&s.config).map_err(|e| e.to_string())?;
        let (range, friction) = derived(&s.config);
        if s.range != range {
            return Err(format!(
                "the state's duration range [{}, {}] s is not its config's t_min and t_max [{}, {}]",
                s.range.min(),
                s.range.max(),
                range.min(),
                range.max()
            ));
        }
        if s.friction.to_bits() != friction.to_bits() {
            return Err(format!(
                "the state's friction {} m/s^2 is not mu * g of its config's surface and gravity, {friction}",
                s.friction
            ));
        }
        let e = s.config.world_half_extent;
        let inside = |p: DVec2| p.is_finite() && p.x.abs() <= e && p.y.abs() <= e;
        if !inside(s.pos) {
            return Err(format!(
                "the agent's position {:?} is not finite and inside the world [-{e}, {e}]^2",
                s.pos.to_array()
            ));
        }
        if s.goal.to_array() != s.task.goal || s.obstacle.to_array() != s.task.obstacle {
            return Err("the goal and obstacle are not the task's".to_owned());
        }
        let finite = s.vel.is_finite()
            && s.last_force.is_finite()
            && s.last_duration.is_finite()
            && s.origin_distance.is_finite()
            && s.elapsed.is_finite();
        if !finite {
            return Err(
                "the velocity, last action, origin distance and elapsed time must be finite"
                    .to_owned(),
            );
        }
        Ok(Self {
            config: s.config,
            range,
            friction,
            task: s.task,
            goal: s.goal,
            obstacle: s.obstacle,
            pos: s.pos,
            vel: s.vel,
            last_duration: s.last_duration,
            last_force: s.last_force,
            origin_distance: s.origin_distance,
            steps: s.steps,
            elapsed: s.elapsed,
            done: s.done,
        })
    }
}

impl KinematicsEnv {
    /// Builds the environment after checking `config` ([`EnvConfig::validate`]).
    pub fn new(config: EnvConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        let (range, friction) = derived(&config);
        let task = Task {
            agent: [0.0; 2],
            goal: [0.0; 2],
            obstacle: [0.0; 2],
        };
        let mut env = Self {
            config,
            range,
            friction,
            task,
            goal: DVec2::ZERO,
            obstacle: DVec2::ZERO,
            pos: DVec2::ZERO,
            vel: DVec2::ZERO,
            last_duration: 0.0,
            last_force: DVec2::ZERO,
            origin_distance: 0.0,
            steps: 0,
            elapsed: 0.0,
            done: false,
        };
        env.reset(0);
        Ok(env)
    }

    /// Starts an episode on an explicit task (a fixed evaluation set, a test) and returns the
    /// first observation: the agent at rest, last duration and force zero.
    ///
    /// # Panics
    ///
    /// If the task is not finite and inside the world; [`KinematicsEnv::try_reset_to`] returns
    /// the error instead, for a task from outside the program.
    pub fn reset_to(&mut self, task: Task) -> Vec<f64> {
        self.try_reset_to(task)
            .unwrap_or_else(|err| panic!("reset_to: {err}"))
    }

    /// [`KinematicsEnv::reset_to`], or the [`TaskError`] naming the point of `task` that is not
    /// finite and inside the world (the environment is then left as it was).
    ///
    /// ```
    /// use vts_env::{EnvConfig, KinematicsEnv, Task};
    /// let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
    /// let outside = Task { agent: [0.0, 0.0], goal: [1.5, 0.0], obstacle: [0.0, 0.5] };
    /// let err = env.try_reset_to(outside).unwrap_err();
    /// assert_eq!(err.what, "goal");
    /// ```
    pub fn try_reset_to(&mut self, task: Task) -> Result<Vec<f64>, TaskError> {
        task.validate(&self.config)?;
        self.task = task;
        self.goal = DVec2::from_array(task.goal);
        self.obstacle = DVec2::from_array(task.obstacle);
        self.pos = DVec2::from_array(task.agent);
        self.vel = DVec2::ZERO;
        self.last_duration = 0.0;
        self.last_force = DVec2::ZERO;
        self.origin_distance = (self.pos - self.goal).length();
        self.steps = 0;
        self.elapsed = 0.0;
        self.done = false;
        Ok(self.observation())
    }

    /// The configuration the environment was built with.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The current episode's task.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// The agent's position (x, y), in metres.
    pub fn position(&self) -> [f64; 2] {
        self.pos.to_array()
    }

    /// The agent's velocity (vx, vy), in m/s.
    pub fn velocity(&self) -> [f64; 2] {
        self.vel.to_array()
    }

    /// The number of actions taken in this episode (the paper's energy cost).
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The time that has passed in this episode, in seconds: the sum of the steps' elapsed times.
    pub fn elapsed(&self) -> f64 {
        self.elapsed
    }

    /// Whether the episode is over (terminated or truncated): the next `step` is refused until a
    /// reset.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The observation: agent x, y; obstacle x, y; goal x, y; agent vx, vy; duration of the last
    /// action; last force x, y as clamped.
    fn observation(&self) -> Vec<f64> {
        vec![
            self.pos.x,
            self.pos.y,
            self.obstacle.x,
            self.obstacle.y,
            self.goal.x,
            self.goal.y,
            self.vel.x,
            self.vel.y,
            self.last_duration,
            self.last_force.x,
            self.last_force.y,
        ]
    }

    /// Finds the first event on `path` within `[0, t]` and the agent's state after the step
    /// (spec, step 6). Returns the event, the position, the velocity and the elapsed time.
    fn resolve(&self, path: &Path, v1: DVec2, t: f64) -> (Event, DVec2, DVec2, f64) {
        let e = self.config.world_half_extent;
        let r = self.config.contact_radius;
        let exit = path.first_exit(e, t);
        match self.config.collision {
            Collision::Swept => {
                // After a wall stop the agent stands still at the crossing point, which is where
                // the path is at the crossing time; so the obstacle and the goal need searching
                // only up to then (plus the tie tolerance, at equal times they beat the wall).
                let t_end = exit.map_or(t, |x| (x.t + SAME_TIME).min(t));
                let hit_obstacle = path.first_contact(self.obstacle, r, t_end);
                let goal_end = hit_obstacle.map_or(t_end, |h| (h + SAME_TIME).min(t_end));
                let hit_goal = path.first_contact(self.goal, r, goal_end);
                // At equal times (to 1e-9 s) the obstacle wins over the goal.
                let terminal = match (hit_obstacle, hit_goal) {
                    (Some(o), Some(g)) if g + SAME_TIME < o => Some((Event::Goal, g)),
                    (Some(o), _) => Some((Event::Obstacle, o)),
                    (None, Some(g)) => Some((Event::Goal, g)),
                    (None, None) => None,
                };
                if let Some((event, te)) = terminal {
                    let pos = clamp_each(path.at(te), -e, e);
                    let max_speed = self.config.max_speed;
                    let vel = clamp_each(path.velocity(te), -max_speed, max_speed);
                    return (event, pos, vel, te);
                }
                match exit {
                    Some(x) => (
                        Event::Wall,
                        clamp_each(x.snap(path.at(x.t)), -e, e),
                        DVec2::ZERO,
                        t,
                    ),
                    None => (
                        Event::None,
                        clamp_each(end_point(path, v1, t), -e, e),
                        v1,
                        t,
                    ),
                }
            }
            Collision::Endpoint => {
                // The published code: only the point where the step ends is checked.
                let (wall, pos, vel) = match exit {
                    Some(x) => (true, clamp_each(x.snap(path.at(x.t)), -e, e), DVec2::ZERO),
                    None => (false, clamp_each(end_point(path, v1, t), -e, e), v1),
                };
                let event = if (pos - self.obstacle).length() <= r {
                    Event::Obstacle
                } else if (pos - self.goal).length() <= r {
                    Event::Goal
                } else if wall {
                    Event::Wall
                } else {
                    Event::None
                };
                (event, pos, vel, t)
            }
        }
    }
}

/// The end of a step without events, `x(T) = x0 + (v0 + v1) T / 2` (spec, step 5; the paper's
/// D_aim, Appendix B, Newton kinematics formulas).
fn end_point(path: &Path, v1: DVec2, t: f64) -> DVec2 {
    path.x0 + (path.v0 + v1) * (0.5 * t)
}

/// A vector's serialised form, `{ x, y }`, as checkpoints written before the environment used
/// `glam` hold it (glam's own serde form is the sequence `[x, y]`), so that they still load.
mod xy {
    use glam::DVec2;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// The struct the environment's vectors were serialised as, by its old name.
    #[derive(Serialize, Deserialize)]
    #[serde(rename = "V2")]
    struct Xy {
        x: f64,
        y: f64,
    }

    pub(super) fn serialize<S: Serializer>(v: &DVec2, s: S) -> Result<S::Ok, S::Error> {
        Xy { x: v.x, y: v.y }.serialize(s)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<DVec2, D::Error> {
        let Xy { x, y } = Xy::deserialize(d)?;
        Ok(DVec2::new(x, y))
    }
}

/// The paper's evaluation: tasks drawn from a seed by [`crate::evaluation_tasks`], success at
/// the goal, a crash at the obstacle.
impl TaskEnv for KinematicsEnv {
    type Task = Task;

    fn task(&self) -> Task {
        self.task
    }

    /// [`KinematicsEnv::reset_to`].
    ///
    /// # Panics
    ///
    /// If the task is not finite and inside the world, as [`KinematicsEnv::reset_to`].
    fn reset_to_task(&mut self, task: &Task) -> Vec<f64> {
        self.reset_to(*task)
    }

    fn evaluation_tasks(&self, seed: u64, n: usize) -> Vec<Task> {
        crate::evaluation_tasks(seed, n, &self.config)
    }

    fn metrics(&self) -> &'static [Metric] {
        &[
            Metric::Success,
            Metric::Crash,
            Metric::Return,
            Metric::Energy,
            Metric::Time,
        ]
    }
}

impl VtsEnv for KinematicsEnv {
    type Info = Task;

    /// Draws a task from `seed` with [`Task::random`] (a `Pcg64` seeded with `seed`) and starts
    /// an episode on it.
    fn reset(&mut self, seed: u64) -> (Vec<f64>, Task) {
        let mut rng = Pcg64::seed_from_u64(seed);
        // The config was validated when the environment was built (or deserialised).
        let task = Task::draw(&mut rng, &self.config);
        (self.reset_to(task), task)
    }

    fn step(&mut self, action: &Action) -> Result<Step, StepError> {
        if self.done {
            return Err(StepError::EpisodeOver);
        }
        if action.control.len() != CONTROL_DIM {
            return Err(StepError::WrongDimension {
                expected: CONTROL_DIM,
                got: action.control.len(),
            });
        }
        // Step 1: non-finite values are refused, finite ones clamped.
        // (Checked here rather than by `Action::is_finite`, which would not inline across crates.)
        let (duration, fx, fy) = (action.duration, action.control[0], action.control[1]);
        if !(duration.is_finite() && fx.is_finite() && fy.is_finite()) {
            return Err(StepError::NonFinite {
                duration: action.duration,
                control: action.control.clone(),
            });
        }
        let cfg = &self.config;
        let t = duration.clamp(cfg.t_min, cfg.t_max);
        let force = clamp_each(DVec2::new(fx, fy), -cfg.max_force, cfg.max_force);

        // Step 2: free velocity.
        let v0 = self.vel;
        let v_free = v0 + force * (t / cfg.mass);
        // Step 3: Coulomb friction, an impulse against the free velocity that never reverses it;
        // from rest it is static friction (|F| <= mu m g leaves the agent at rest).
        let impulse = self.friction * t;
        let speed = v_free.length();
        let v1 = if speed > impulse {
            v_free * (1.0 - impulse / speed)
        } else {
            DVec2::ZERO
        };
        // Step 4: speed limit per axis.
        let v1 = clamp_each(v1, -cfg.max_speed, cfg.max_speed);
        // Step 5: constant acceleration within the step.
        let path = Path {
            x0: self.pos,
            v0,
            h: (v1 - v0) * (0.5 / t),
        };

        let (event, pos, vel, elapsed) = self.resolve(&path, v1, t);
        debug_assert!(pos.is_finite() && vel.is_finite());

        // Step 7: task reward (paper, Appendix B, reward settings table).
        let terminated = matches!(event, Event::Goal | Event::Obstacle);
        // R_t = D_origin - D_goal: D_origin is the start-to-goal distance fixed at reset, so R_t is
        // the progress since the episode began, not over the last step.
        let task_reward = match event {
            Event::Goal => GOAL_REWARD,
            Event::Obstacle => CRASH_REWARD,
            Event::None | Event::Wall => self.origin_distance - (pos - self.goal).length(),
        };

        self.pos = pos;
        self.vel = vel;
        self.last_duration = t;
        self.last_force = force;
        self.steps += 1;
        self.elapsed += elapsed;
        let truncated = !terminated && self.steps >= self.config.max_steps;
        self.done = terminated || truncated;

        Ok(Step {
            obs: self.observation(),
            parts: RewardParts {
                task_reward,
                duration: t,
                elapsed,
                terminal: terminated,
            },
            terminated,
            truncated,
            event,
        })
    }

    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    fn control_dim(&self) -> usize {
        CONTROL_DIM
    }

    fn duration_range(&self) -> DurationRange {
        self.range
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env_with(cfg: EnvConfig, task: Task) -> KinematicsEnv {
        let mut env = KinematicsEnv::new(cfg).unwrap();
        env.reset_to(task);
        env
    }

    fn act(t: f64, fx: f64, fy: f64) -> Action {
        Action::new(t, vec![fx, fy])
    }

    #[test]
    fn observation_layout_after_reset() {
        let task = Task {
            agent: [0.1, 0.2],
            goal: [0.3, 0.4],
            obstacle: [0.5, 0.6],
        };
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        let obs = env.reset_to(task);
        assert_eq!(
            obs,
            vec![0.1, 0.2, 0.5, 0.6, 0.3, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0]
        );
        assert_eq!(obs.len(), env.obs_dim());
    }

    #[test]
    fn one_step_matches_hand_computation() {
        // Ice: mu g = 0.18 * 9.80665. From rest, F = (100, 0) N for 0.2 s on 20 kg.
        let task = Task {
            agent: [-0.5, -0.5],
            goal: [0.9, 0.9],
            obstacle: [-0.9, 0.9],
        };
        let mut env = env_with(EnvConfig::default(), task);
        let s = env.step(&act(0.2, 150.0, 0.0)).unwrap();
        let v_free = 100.0 / 20.0 * 0.2;
        let v1 = v_free - 0.18 * 9.80665 * 0.2;
        let x1 = -0.5 + v1 * 0.2 / 2.0;
        assert!((env.velocity()[0] - v1).abs() < 1e-15);
        assert!((env.position()[0] - x1).abs() < 1e-15);
        assert_eq!(s.event, Event::None);
        assert_eq!(
            &s.obs[8..],
            &[0.2, 100.0, 0.0],
            "duration and clamped force"
        );
        let d0 = (1.4f64).hypot(1.4);
        let d1 = (0.9 - x1).hypot(1.4);
        assert!((s.parts.task_reward - (d0 - d1)).abs() < 1e-15);
        assert_eq!(s.parts.elapsed, 0.2);
    }

    #[test]
    fn sunny_needs_both_axes() {
        let cfg = EnvConfig {
            surface: crate::Surface::Sunny,
            ..EnvConfig::default()
        };
        let task = Task {
            agent: [0.0, 0.0],
            goal: [0.9, 0.9],
            obstacle: [-0.9, 0.9],
        };
        let mut env = env_with(cfg.clone(), task);
        env.step(&act(0.5, 100.0, 0.0)).unwrap();
        assert_eq!(env.velocity(), [0.0, 0.0]);
        let mut env = env_with(cfg, task);
        env.step(&act(0.5, 100.0, 100.0)).unwrap();
        assert!(env.velocity()[0] > 0.0);
    }

    #[test]
    fn a_diagonal_wall_stop_is_where_the_path_crosses_not_the_clipped_end_point() {
        // From (0.8, 0) pushing (100, 100) N for 1 s on ice: v_free = (5, 5) m/s, friction
        // leaves 0.75 of it, each axis clamped to 2 m/s, so a = (2, 2) m/s^2 and the path is
        // (0.8 + t^2, t^2). It reaches x = 1 at t = sqrt(0.2), where y = 0.2; clipping its end
        // point (1.8, 1) instead, as the published code does, would give (1, 1).
        let task = Task {
            agent: [0.8, 0.0],
            goal: [-0.9, 0.9],
            obstacle: [-0.9, -0.9],
        };
        let mut env = env_with(EnvConfig::default(), task);
        let s = env.step(&act(1.0, 100.0, 100.0)).unwrap();
        assert_eq!(s.event, Event::Wall);
        let [x, y] = env.position();
        assert_eq!(x, 1.0);
        assert!((y - 0.2).abs() < 1e-9, "stopped at y = {y}");
        assert_eq!(env.velocity(), [0.0, 0.0]);
        assert_eq!(s.parts.elapsed, 1.0);
    }

    #[test]
    fn a_deserialised_environment_is_checked() {
        let task = Task {
            agent: [0.1, 0.2],
            goal: [0.5, 0.5],
            obstacle: [-0.5, 0.5],
        };
        let mut env = env_with(EnvConfig::default(), task);
        env.step(&act(0.2, 50.0, 20.0)).unwrap();
        let text = toml::to_string(&env).unwrap();
        assert_eq!(toml::from_str::<KinematicsEnv>(&text).unwrap(), env);
        let refused = |from: &str, to: &str| {
            let bad = text.replacen(from, to, 1);
            assert_ne!(bad, text, "{from:?} is in the state");
            toml::from_str::<KinematicsEnv>(&bad)
                .unwrap_err()
                .to_string()
        };
        // An edited surface: the stored friction no longer follows from it.
        let err = refused("surface = \"ice\"", "surface = \"sunny\"");
        assert!(err.contains("friction"), "{err}");
        let err = refused("t_max = 1.0", "t_max = 0.001");
        assert!(err.contains("t_max"), "{err}");
        let err = refused("goal = [0.5, 0.5]", "goal = [1.5, 0.5]");
        assert!(err.contains("task goal"), "{err}");
    }

    #[test]
    #[should_panic(expected = "Task::random: contact_radius")]
    fn a_task_is_not_drawn_in_a_world_the_config_check_refuses() {
        let cfg = EnvConfig {
            contact_radius: 3.0,
            ..EnvConfig::default()
        };
        let mut rng = Pcg64::seed_from_u64(1);
        Task::random(&mut rng, &cfg);
    }

    #[test]
    fn wall_stops_the_agent_at_the_crossing_point() {
        let task = Task {
            agent: [0.8, 0.0],
            goal: [-0.9, 0.9],
            obstacle: [-0.9, -0.9],
        };
        let mut env = env_with(EnvConfig::default(), task);
        let s = env.step(&act(1.0, 100.0, 0.0)).unwrap();
        assert_eq!(s.event, Event::Wall);
        assert!(!s.terminated);
        assert_eq!(env.position(), [1.0, 0.0]);
        assert_eq!(env.velocity(), [0.0, 0.0]);
        assert_eq!(s.parts.elapsed, 1.0);
        // Pushing on into the wall keeps it there; pulling away moves it off.
        let s = env.step(&act(0.5, 100.0, 0.0)).unwrap();
        assert_eq!(s.event, Event::Wall);
        assert_eq!(env.position(), [1.0, 0.0]);
        let s = env.step(&act(0.5, -100.0, 0.0)).unwrap();
        assert_eq!(s.event, Event::None);
        assert!(env.position()[0] < 1.0);
    }

    #[test]
    fn goal_reached_mid_step_ends_there() {
        let task = Task {
            agent: [-0.5, 0.0],
            goal: [0.0, 0.0],
            obstacle: [0.0, 0.9],
        };
        let mut env = env_with(EnvConfig::default(), task);
        let s = env.step(&act(1.0, 100.0, 0.0)).unwrap();
        assert_eq!(s.event, Event::Goal);
        assert!(s.terminated && !s.truncated);
        assert_eq!(s.parts.task_reward, 500.0);
        assert!(s.parts.elapsed < 1.0 && s.parts.terminal);
        let d = env.position()[0].hypot(env.position()[1]);
        assert!((d - 0.05).abs() < 1e-9, "stopped on the goal's edge: {d}");
        assert_eq!(env.step(&act(0.1, 0.0, 0.0)), Err(StepError::EpisodeOver));
    }

    #[test]
    fn obstacle_beats_goal_at_the_same_time() {
        // Goal and obstacle at the same place: both are touched at the same instant.
        let task = Task {
            agent: [-0.5, 0.0],
            goal: [0.0, 0.0],
            obstacle: [0.0, 0.0],
        };
        let mut env = env_with(EnvConfig::default(), task);
        let s = env.step(&act(1.0, 100.0, 0.0)).unwrap();
        assert_eq!(s.event, Event::Obstacle);
        assert_eq!(s.parts.task_reward, -500.0);
    }

    #[test]
    fn goal_at_the_wall_beats_the_wall() {
        // The goal's disc reaches past the wall; the path touches it before the wall.
        let task = Task {
            agent: [0.5, 0.0],
            goal: [1.0, 0.0],
            obstacle: [0.0, 0.9],
        };
        let mut env = env_with(EnvConfig::default(), task);
        let s = env.step(&act(1.0, 100.0, 0.0)).unwrap();
        assert_eq!(s.event, Event::Goal);
    }

    #[test]
    fn truncation_after_max_steps() {
        let cfg = EnvConfig {
            max_steps: 3,
            ..EnvConfig::default()
        };
        let task = Task {
            agent: [0.0, 0.0],
            goal: [0.9, 0.9],
            obstacle: [-0.9, 0.9],
        };
        let mut env = env_with(cfg, task);
        for i in 1..=3 {
            let s = env.step(&act(0.01, 0.0, 0.0)).unwrap();
            assert_eq!((s.truncated, s.terminated), (i == 3, false));
        }
        assert!(env.is_done());
        assert!((env.elapsed() - 0.03).abs() < 1e-15);
        assert_eq!(env.step(&act(0.01, 0.0, 0.0)), Err(StepError::EpisodeOver));
        env.reset(5);
        assert!(!env.is_done());
        assert_eq!(env.steps(), 0);
    }

    #[test]
    fn wrong_dimension_is_refused() {
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        let err = env.step(&Action::new(0.1, vec![1.0])).unwrap_err();
        assert_eq!(
            err,
            StepError::WrongDimension {
                expected: 2,
                got: 1
            }
        );
    }

    #[test]
    #[should_panic(expected = "task agent must be finite")]
    fn reset_to_refuses_a_task_outside_the_world() {
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        env.reset_to(Task {
            agent: [2.0, 0.0],
            goal: [0.0, 0.0],
            obstacle: [0.5, 0.5],
        });
    }

    #[test]
    fn endpoint_mode_checks_the_end_point() {
        let cfg = EnvConfig {
            collision: Collision::Endpoint,
            ..EnvConfig::default()
        };
        let task = Task {
            agent: [-0.2, 0.0],
            goal: [0.9, 0.9],
            obstacle: [0.0, 0.0],
        };
        // x(0.35) = -0.2 + (5 - mu g) * 0.35^2 / 2 = -0.0019: the step ends inside the disc.
        let mut env = env_with(cfg, task);
        let s = env.step(&act(0.35, 100.0, 0.0)).unwrap();
        assert_eq!(s.event, Event::Obstacle);
        assert_eq!(
            s.parts.elapsed, 0.35,
            "endpoint events happen at the end of the step"
        );
        assert!(env.position()[0].abs() < 0.05);
    }

    #[test]
    fn vectors_serialise_as_x_y_tables_as_old_checkpoints_hold_them() {
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        env.reset(3);
        env.step(&act(0.3, 60.0, -40.0)).unwrap();
        let table: toml::Table = toml::from_str(&toml::to_string(&env).unwrap()).unwrap();
        for key in ["goal", "obstacle", "pos", "vel", "last_force"] {
            let v = table[key]
                .as_table()
                .unwrap_or_else(|| panic!("{key}: {}", table[key]));
            let keys: Vec<&str> = v.keys().map(String::as_str).collect();
            assert_eq!(keys, ["x", "y"], "{key}");
        }
        assert_eq!(table["pos"]["x"].as_float(), Some(env.position()[0]));
        assert_eq!(table["vel"]["y"].as_float(), Some(env.velocity()[1]));
    }

    #[test]
    fn serde_round_trip_resumes_mid_episode() {
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        env.reset(3);
        env.step(&act(0.3, 60.0, -40.0)).unwrap();
        let text = toml::to_string(&env).unwrap();
        let mut back: KinematicsEnv = toml::from_str(&text).unwrap();
        assert_eq!(back, env);
        assert_eq!(
            back.step(&act(0.2, 10.0, 90.0)),
            env.step(&act(0.2, 10.0, 90.0))
        );
    }
}
