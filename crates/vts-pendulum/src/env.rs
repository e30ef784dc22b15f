//! The pendulum: Gymnasium's `PendulumEnv.step` as one base step, and the held step over whole
//! base steps that `VariableTimeStep` makes of it.

use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use vts_core::{Action, ConfigError, DurationRange, Event, RewardParts, Step, StepError, VtsEnv};

use crate::config::{PendulumConfig, TaskReward};

/// The length of an observation: cos(theta), sin(theta), thetadot.
const OBS_DIM: usize = 3;
/// The length of an action's control vector: the torque.
const CONTROL_DIM: usize = 1;

/// `x ** 2` as numpy computes it for a float64 scalar: the C library's `pow(x, 2)`, which is not
/// always the correctly rounded `x * x` (glibc's differs from it in about one square in a
/// thousand, by one ulp). The exponent goes through `black_box` so that the compiler cannot
/// replace the call with `x * x`, as it does for a constant exponent.
fn square(x: f64) -> f64 {
    x.powf(std::hint::black_box(2.0))
}

/// `u ** 2` for a float32 scalar, as numpy computes it: the C library's `powf(u, 2)`.
fn square_f32(u: f32) -> f32 {
    u.powf(std::hint::black_box(2.0))
}

/// Gymnasium's `angle_normalize`, `((x + pi) % (2 pi)) - pi`, with numpy's remainder: C's
/// `fmod`, plus the divisor when the result's sign differs from it, and +0 for a zero result.
/// The angle comes out in [-pi, pi].
fn angle_normalize(x: f64) -> f64 {
    let period = 2.0 * PI;
    let mut r = (x + PI) % period;
    if r == 0.0 {
        r = 0.0;
    } else if r < 0.0 {
        r += period;
    }
    r - PI
}

/// Gymnasium's cost of a base step, `angle_normalize(th) ** 2 + 0.1 * thdot ** 2 + 0.001 * u ** 2`,
/// in its types: the first two terms in float64, the torque's term in float32 (numpy 2 keeps a
/// float32 scalar times a Python float in float32), then widened for the sum.
pub(crate) fn cost(th: f64, thdot: f64, u: f32) -> f64 {
    square(angle_normalize(th)) + 0.1 * square(thdot) + f64::from(0.001_f32 * square_f32(u))
}

/// The pendulum's state: its angle and angular speed.
///
/// ```
/// use vts_pendulum::PendulumState;
/// let s = PendulumState { theta: 0.0, thetadot: 0.0 };
/// assert_eq!(s.observation(), [1.0, 0.0, 0.0]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PendulumState {
    /// The angle, in radians, 0 upright, positive counter-clockwise; not wrapped (Gymnasium keeps
    /// it unwrapped and normalises it only in the cost).
    pub theta: f64,
    /// The angular speed, in rad/s.
    pub thetadot: f64,
}

impl PendulumState {
    /// Gymnasium's observation `[cos(theta), sin(theta), thetadot]` as float32.
    pub fn observation(&self) -> [f32; 3] {
        [
            self.theta.cos() as f32,
            self.theta.sin() as f32,
            self.thetadot as f32,
        ]
    }
}

/// Why [`PendulumEnv::reset_to`] refused a state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} must be {expected}, got {got}")]
pub struct StateError {
    /// The value at fault: `theta` or `thetadot`.
    pub key: &'static str,
    /// What would be valid, in words.
    pub expected: String,
    /// The value given.
    pub got: f64,
}

/// What one held step did beyond the [`Step`] it returns: how many base steps ran and
/// Gymnasium's own reward over them.
#[derive(Debug, Clone, PartialEq)]
pub struct Held {
    /// The step as [`VtsEnv::step`] returns it; `parts.task_reward` is the configured
    /// [`TaskReward`].
    pub step: Step,
    /// The base steps that ran: [`PendulumEnv::base_steps_for`] the duration, fewer when the time limit fell
    /// inside them.
    pub base_steps: u32,
    /// The sum of Gymnasium's rewards over those base steps, summed in order from 0, as
    /// `VariableTimeStep` sums them.
    pub gymnasium_reward: f64,
}

/// Gymnasium's `Pendulum-v1` with variable time steps: the torque is held for whole base steps
/// of `dt`, their rewards summed.
///
/// Build it with [`PendulumEnv::new`], start an episode with [`VtsEnv::reset`] (a state drawn
/// from a seed) or [`PendulumEnv::reset_to`] (an explicit state), and drive it with
/// [`VtsEnv::step`] or [`PendulumEnv::hold`]. It comes out of `new` in the state of `reset(0)`.
///
/// ```
/// use vts_core::{Action, VtsEnv};
/// use vts_pendulum::{PendulumConfig, PendulumEnv, TaskReward};
///
/// let shifted = PendulumConfig { reward: TaskReward::Shifted, ..PendulumConfig::default() };
/// let mut env = PendulumEnv::new(shifted).unwrap();
/// env.reset_to(0.0, 0.0).unwrap();
/// // Upright and still with no torque: Gymnasium's reward is 0, the shifted reward the most.
/// let held = env.hold(&Action::new(0.2, vec![0.0])).unwrap();
/// assert_eq!(held.base_steps, 4);
/// assert_eq!(held.gymnasium_reward, 0.0);
/// assert_eq!(held.step.parts.task_reward, 4.0 * env.config().max_cost());
/// assert_eq!(held.step.parts.elapsed, 4.0 * 0.05);
/// ```
///
/// It serialises (with serde) so that a checkpoint can resume mid-episode; a deserialised one is
/// checked as [`PendulumEnv::new`] and [`PendulumEnv::reset_to`] check theirs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Stored")]
pub struct PendulumEnv {
    config: PendulumConfig,
    range: DurationRange,
    /// The fewest and the most base steps an action runs ([`PendulumConfig::base_step_range`]).
    #[serde(skip_serializing)]
    step_range: (u32, u32),
    state: PendulumState,
    /// Base steps run in this episode (Gymnasium's `TimeLimit._elapsed_steps`).
    base_steps: u32,
    /// Actions taken in this episode (the paper's energy).
    steps: u32,
    /// The sum of Gymnasium's rewards over this episode's base steps.
    gymnasium_return: f64,
    done: bool,
}

/// The serialised form of a [`PendulumEnv`], checked before it becomes one.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Stored {
    config: PendulumConfig,
    range: DurationRange,
    state: PendulumState,
    base_steps: u32,
    steps: u32,
    gymnasium_return: f64,
    done: bool,
}

impl TryFrom<Stored> for PendulumEnv {
    type Error = String;

    fn try_from(s: Stored) -> Result<Self, String> {
        let mut env = PendulumEnv::new(s.config).map_err(|e| e.to_string())?;
        if s.range != env.range {
            return Err(format!(
                "the state's duration range [{}, {}] s is not its config's t_min and t_max",
                s.range.min(),
                s.range.max()
            ));
        }
        env.reset_to(s.state.theta, s.state.thetadot)
            .map_err(|e| e.to_string())?;
        let max = env.config.max_episode_steps;
        if s.base_steps > max || s.steps > s.base_steps || s.done != (s.base_steps == max) {
            return Err(format!(
                "the counters (base_steps {}, steps {}, done {}) are not those of an episode of \
                 at most {max} base steps, done at {max}",
                s.base_steps, s.steps, s.done
            ));
        }
        if !s.gymnasium_return.is_finite() {
            return Err(format!(
                "gymnasium_return must be finite, got {}",
                s.gymnasium_return
            ));
        }
        env.base_steps = s.base_steps;
        env.steps = s.steps;
        env.gymnasium_return = s.gymnasium_return;
        env.done = s.done;
        Ok(env)
    }
}

impl PendulumEnv {
    /// Builds the environment after checking `config` ([`PendulumConfig::validate`]).
    pub fn new(config: PendulumConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        let range = DurationRange::new(config.t_min, config.t_max)
            .expect("validate checked 0 < t_min <= t_max, both finite");
        let step_range = config.base_step_range();
        let mut env = Self {
            config,
            range,
            step_range,
            state: PendulumState {
                theta: 0.0,
                thetadot: 0.0,
            },
            base_steps: 0,
            steps: 0,
            gymnasium_return: 0.0,
            done: false,
        };
        env.reset(0);
        Ok(env)
    }

    /// Starts an episode in an explicit state (Gymnasium's `env.unwrapped.state = [theta,
    /// thetadot]` after a reset) and returns the first observation. `theta` in radians, any
    /// finite value; `thetadot` in rad/s, finite with `|thetadot| <= max_speed`, the bound every
    /// later state keeps. On an error the environment is left as it was.
    ///
    /// ```
    /// use vts_pendulum::{PendulumConfig, PendulumEnv};
    /// let mut env = PendulumEnv::new(PendulumConfig::default()).unwrap();
    /// assert_eq!(env.reset_to(0.0, 0.5).unwrap(), vec![1.0, 0.0, 0.5]);
    /// assert_eq!(env.reset_to(0.0, 9.0).unwrap_err().key, "thetadot");
    /// ```
    pub fn reset_to(&mut self, theta: f64, thetadot: f64) -> Result<Vec<f64>, StateError> {
        if !theta.is_finite() {
            return Err(StateError {
                key: "theta",
                expected: "a finite number of radians".to_owned(),
                got: theta,
            });
        }
        let max_speed = self.config.max_speed;
        if !(thetadot.is_finite() && thetadot.abs() <= max_speed) {
            return Err(StateError {
                key: "thetadot",
                expected: format!("in [-{max_speed}, {max_speed}] rad/s (max_speed)"),
                got: thetadot,
            });
        }
        self.state = PendulumState { theta, thetadot };
        self.base_steps = 0;
        self.steps = 0;
        self.gymnasium_return = 0.0;
        self.done = false;
        Ok(self.observation())
    }

    /// The configuration the environment was built with.
    pub fn config(&self) -> &PendulumConfig {
        &self.config
    }

    /// The current state.
    pub fn state(&self) -> PendulumState {
        self.state
    }

    /// The base steps run in this episode; the episode is truncated at `max_episode_steps`.
    pub fn base_steps(&self) -> u32 {
        self.base_steps
    }

    /// The actions taken in this episode (the paper's energy).
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The time that has passed in this episode, in seconds: base steps times `dt`.
    pub fn elapsed(&self) -> f64 {
        f64::from(self.base_steps) * self.config.dt
    }

    /// The sum of Gymnasium's rewards over this episode's base steps so far, whatever the
    /// configured [`TaskReward`]: after the last step, the episode's return as Gymnasium would
    /// report it.
    pub fn gymnasium_return(&self) -> f64 {
        self.gymnasium_return
    }

    /// Whether the episode is over (truncated by the time limit): the next step is refused until
    /// a reset.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The base steps a duration covers, `round(duration / dt)` kept within
    /// [`PendulumConfig::base_step_range`], rounding half to even as Python's `round` does
    /// (`VariableTimeStep.base_steps`).
    ///
    /// ```
    /// use vts_pendulum::{PendulumConfig, PendulumEnv};
    /// let env = PendulumEnv::new(PendulumConfig::default()).unwrap();
    /// assert_eq!(env.base_steps_for(0.05), 1);
    /// assert_eq!(env.base_steps_for(0.174), 3);
    /// assert_eq!(env.base_steps_for(0.0), 1); // at least t_min = 0.05 s
    /// assert_eq!(env.base_steps_for(1.0), 10); // at most t_max = 0.5 s
    /// ```
    pub fn base_steps_for(&self, duration: f64) -> u32 {
        let (lo, hi) = self.step_range;
        let k = (self.range.clamp(duration) / self.config.dt).round_ties_even();
        // The quotient is finite (the duration is clamped); a float-to-int cast saturates.
        (k as u32).clamp(lo, hi)
    }

    /// [`VtsEnv::step`], with the base steps that ran and Gymnasium's reward over them.
    ///
    /// # Errors
    ///
    /// As [`VtsEnv::step`]: a finished episode, a control that is not one torque, a NaN or
    /// infinite duration or torque; the state is then unchanged.
    pub fn hold(&mut self, action: &Action) -> Result<Held, StepError> {
        if self.done {
            return Err(StepError::EpisodeOver);
        }
        if action.control.len() != CONTROL_DIM {
            return Err(StepError::WrongDimension {
                expected: CONTROL_DIM,
                got: action.control.len(),
            });
        }
        if !action.is_finite() {
            return Err(StepError::NonFinite {
                duration: action.duration,
                control: action.control.clone(),
            });
        }
        let k = self.base_steps_for(action.duration);
        // The torque as Gymnasium's float32 action space holds it (`VariableTimeStep` casts the
        // wrapped action to the space's dtype); every torque term is float32 from here.
        let u = action.control[0] as f32;
        let shift = match self.config.reward {
            TaskReward::Gymnasium => None,
            TaskReward::Shifted => Some(self.config.max_cost()),
        };
        let mut gymnasium_reward = 0.0;
        let mut task_reward = 0.0;
        let mut ran = 0;
        while ran < k && self.base_steps < self.config.max_episode_steps {
            let r = self.base_step(u);
            gymnasium_reward += r;
            task_reward += shift.map_or(r, |c| c + r);
            self.gymnasium_return += r;
            self.base_steps += 1;
            ran += 1;
        }
        self.steps += 1;
        let truncated = self.base_steps >= self.config.max_episode_steps;
        self.done = truncated;
        Ok(Held {
            step: Step {
                obs: self.observation(),
                parts: RewardParts {
                    task_reward,
                    // The duration the torque was held, k whole base steps, as
                    // `VariableTimeStep` reports it: the t of MOSEAC's R_tau = t_min / t.
                    duration: f64::from(k) * self.config.dt,
                    elapsed: f64::from(ran) * self.config.dt,
                    terminal: false,
                },
                terminated: false,
                truncated,
                event: Event::None,
            },
            base_steps: ran,
            gymnasium_reward,
        })
    }

    /// One Gymnasium `PendulumEnv.step` with the float32 torque `u`; returns Gymnasium's reward.
    /// Each line is the line of `pendulum.py` it ports, in numpy's types: float64 throughout but
    /// for the torque, which numpy 2 keeps in float32 wherever it meets a Python float.
    fn base_step(&mut self, u: f32) -> f64 {
        let PendulumState {
            theta: th,
            thetadot: thdot,
        } = self.state;
        let c = &self.config;
        // u = np.clip(u, -self.max_torque, self.max_torque)[0]  (the bounds cast to float32)
        let max_torque = c.max_torque as f32;
        let u = u.clamp(-max_torque, max_torque);
        // costs = angle_normalize(th) ** 2 + 0.1 * thdot**2 + 0.001 * (u**2)
        let costs = cost(th, thdot, u);
        // newthdot = thdot + (3 * g / (2 * l) * np.sin(th) + 3.0 / (m * l**2) * u) * dt
        let gravity_term = 3.0 * c.g / (2.0 * c.l) * th.sin();
        let torque_term = (3.0 / (c.m * square(c.l))) as f32 * u;
        let newthdot = thdot + (gravity_term + f64::from(torque_term)) * c.dt;
        // newthdot = np.clip(newthdot, -self.max_speed, self.max_speed)
        let newthdot = newthdot.clamp(-c.max_speed, c.max_speed);
        // newth = th + newthdot * dt
        let newth = th + newthdot * c.dt;
        self.state = PendulumState {
            theta: newth,
            thetadot: newthdot,
        };
        -costs
    }

    /// The observation, Gymnasium's float32 values widened to f64.
    fn observation(&self) -> Vec<f64> {
        self.state.observation().map(f64::from).to_vec()
    }
}

impl VtsEnv for PendulumEnv {
    type Info = PendulumState;

    /// Draws the state from `seed`: theta uniform in [-pi, pi), then thetadot uniform in
    /// [-1, 1), from a `Pcg64` seeded with `seed` (Gymnasium's `uniform(low=-high, high=high)`
    /// with `high = [pi, 1]`, the same distribution from another generator: numpy's cannot be
    /// reproduced, so a comparison with Gymnasium sets the state with
    /// [`PendulumEnv::reset_to`]).
    fn reset(&mut self, seed: u64) -> (Vec<f64>, PendulumState) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let theta = rng.random_range(-PI..PI);
        let thetadot = rng.random_range(-1.0..1.0);
        let obs = self
            .reset_to(theta, thetadot)
            .expect("a drawn state is finite and |thetadot| <= 1 < max_speed");
        (obs, self.state)
    }

    fn step(&mut self, action: &Action) -> Result<Step, StepError> {
        self.hold(action).map(|held| held.step)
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

    fn env() -> PendulumEnv {
        PendulumEnv::new(PendulumConfig::default()).unwrap()
    }

    #[test]
    fn angle_normalize_is_numpys_remainder() {
        // Python: ((x + pi) % (2 pi)) - pi for these x.
        assert_eq!(angle_normalize(0.0), 0.0);
        assert_eq!(angle_normalize(PI), -PI);
        assert_eq!(angle_normalize(-PI), -PI);
        assert!((angle_normalize(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((angle_normalize(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-15);
        for x in [-100.0, -7.0, -0.1, 0.1, 7.0, 100.0] {
            let a = angle_normalize(x);
            assert!((-PI..=PI).contains(&a), "{x} -> {a}");
            let turns = (x - a) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-12, "{x} -> {a}");
        }
    }

    #[test]
    fn one_base_step_matches_hand_computation() {
        // From theta = 0.5, thetadot = -0.3 with torque 1.5 (exact in float32):
        // cost = 0.25 + 0.1 * 0.09 + 0.001 * 2.25; thdot' = -0.3 + (15 sin 0.5 + 4.5) 0.05.
        let mut env = env();
        env.reset_to(0.5, -0.3).unwrap();
        let held = env.hold(&Action::new(0.05, vec![1.5])).unwrap();
        let cost = 0.25 + 0.009 + 0.00225;
        assert!((held.gymnasium_reward + cost).abs() < 1e-9);
        let thdot = -0.3 + (15.0 * 0.5_f64.sin() + 4.5) * 0.05;
        let s = env.state();
        assert!((s.thetadot - thdot).abs() < 1e-12);
        assert!((s.theta - (0.5 + thdot * 0.05)).abs() < 1e-12);
        assert_eq!(held.base_steps, 1);
        assert_eq!(held.step.parts.duration, 0.05);
        assert_eq!(env.steps(), 1);
        assert!(!held.step.truncated && !held.step.terminated);
    }

    #[test]
    fn torque_and_speed_are_clipped() {
        let mut env = env();
        env.reset_to(0.0, 7.9).unwrap();
        let held = env.hold(&Action::new(0.05, vec![100.0])).unwrap();
        // 0.001 * 2^2 in float32: the clipped torque's cost term.
        let cost = 0.0 + 0.1 * 7.9_f64.powi(2) + f64::from(0.001_f32 * 4.0);
        assert!((held.gymnasium_reward + cost).abs() < 1e-12);
        assert_eq!(env.state().thetadot, 8.0, "clipped to max_speed");
    }

    #[test]
    fn torque_is_rounded_to_float32_first() {
        let (mut a, mut b) = (env(), env());
        a.reset_to(1.0, 0.0).unwrap();
        b.reset_to(1.0, 0.0).unwrap();
        let u = 0.1_f64;
        a.hold(&Action::new(0.05, vec![u])).unwrap();
        b.hold(&Action::new(0.05, vec![f64::from(u as f32)]))
            .unwrap();
        assert_eq!(a.state(), b.state());
    }

    #[test]
    fn shifted_and_gymnasium_rewards_differ_by_the_shift_per_base_step() {
        let shifted = PendulumConfig {
            reward: TaskReward::Shifted,
            ..PendulumConfig::default()
        };
        let (mut a, mut b) = (env(), PendulumEnv::new(shifted).unwrap());
        a.reset_to(2.0, 0.5).unwrap();
        b.reset_to(2.0, 0.5).unwrap();
        let ha = a.hold(&Action::new(0.3, vec![-1.0])).unwrap();
        let hb = b.hold(&Action::new(0.3, vec![-1.0])).unwrap();
        assert_eq!(ha.base_steps, 6);
        assert_eq!(ha.step.parts.task_reward, ha.gymnasium_reward);
        assert_eq!(hb.gymnasium_reward, ha.gymnasium_reward);
        let shift = 6.0 * b.config().max_cost();
        assert!((hb.step.parts.task_reward - (ha.gymnasium_reward + shift)).abs() < 1e-12);
        assert!(hb.step.parts.task_reward >= 0.0);
    }

    #[test]
    fn the_duration_reported_is_the_one_held() {
        // 0.174 s asks for 3.48 base steps: the torque is held for 3, 0.15 s, and that is the
        // duration MOSEAC's R_tau sees; near the time limit fewer run, which `elapsed` says.
        let mut env = env();
        env.reset_to(1.0, 0.0).unwrap();
        let held = env.hold(&Action::new(0.174, vec![0.5])).unwrap();
        assert_eq!((held.base_steps, held.step.parts.duration), (3, 3.0 * 0.05));
        assert_eq!(held.step.parts.elapsed, 3.0 * 0.05);
        while env.base_steps() < 198 {
            env.step(&Action::new(0.05, vec![0.0])).unwrap();
        }
        let held = env.hold(&Action::new(0.5, vec![0.5])).unwrap();
        assert_eq!(held.base_steps, 2);
        assert_eq!(held.step.parts.duration, 10.0 * 0.05);
        assert_eq!(held.step.parts.elapsed, 2.0 * 0.05);
        assert!(held.step.truncated);
    }

    #[test]
    fn reset_is_deterministic_and_in_gymnasiums_ranges() {
        let (mut a, mut b) = (env(), env());
        for seed in 0..200 {
            let (obs_a, sa) = a.reset(seed);
            let (obs_b, sb) = b.reset(seed);
            assert_eq!((obs_a, sa), (obs_b, sb));
            assert!((-PI..PI).contains(&sa.theta), "{sa:?}");
            assert!((-1.0..1.0).contains(&sa.thetadot), "{sa:?}");
        }
        assert_ne!(a.reset(1).1, a.reset(2).1);
    }

    #[test]
    fn a_finished_episode_refuses_steps_until_reset() {
        let mut env = env();
        env.reset_to(0.0, 0.0).unwrap();
        while !env.is_done() {
            env.step(&Action::new(0.5, vec![0.0])).unwrap();
        }
        assert_eq!(
            env.step(&Action::new(0.05, vec![0.0])),
            Err(StepError::EpisodeOver)
        );
        env.reset(3);
        assert!(env.step(&Action::new(0.05, vec![0.0])).is_ok());
    }

    #[test]
    fn wrong_dimension_and_bad_state_are_refused() {
        let mut env = env();
        assert_eq!(
            env.step(&Action::new(0.05, vec![0.0, 1.0])),
            Err(StepError::WrongDimension {
                expected: 1,
                got: 2
            })
        );
        env.reset_to(0.3, 0.2).unwrap();
        let err = env.reset_to(f64::NAN, 0.0).unwrap_err();
        assert_eq!(err.key, "theta");
        let err = env.reset_to(0.0, -8.5).unwrap_err();
        assert_eq!(
            err.to_string(),
            "thetadot must be in [-8, 8] rad/s (max_speed), got -8.5"
        );
        assert_eq!(
            env.state(),
            PendulumState {
                theta: 0.3,
                thetadot: 0.2
            }
        );
    }

    #[test]
    fn serde_resumes_mid_episode_and_checks_what_it_reads() {
        let mut env = env();
        env.reset(5);
        for _ in 0..7 {
            env.step(&Action::new(0.12, vec![0.7])).unwrap();
        }
        let text = serde_json::to_string(&env).unwrap();
        let mut back: PendulumEnv = serde_json::from_str(&text).unwrap();
        assert_eq!(back, env);
        let a = Action::new(0.33, vec![-1.2]);
        assert_eq!(back.hold(&a), env.hold(&a));
        let bad = text.replace("\"steps\":7", "\"steps\":999");
        assert_ne!(bad, text);
        let err = serde_json::from_str::<PendulumEnv>(&bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("counters"), "{err}");
    }
}
