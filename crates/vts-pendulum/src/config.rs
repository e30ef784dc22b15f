//! The environment's configuration: Gymnasium's constants, the time limit, the duration range and
//! the task reward the learners see.

use serde::{Deserialize, Serialize};
use vts_core::ConfigError;

/// The task reward [`crate::PendulumEnv`] reports to the learners (`RewardParts::task_reward`),
/// summed over the base steps a held torque ran. Gymnasium's own reward is reported beside it in
/// either case ([`crate::PendulumEnv::gymnasium_return`]).
///
/// docs/algorithms.md ("A task reward that is a cost") argues the default: under MOSEAC's
/// R_tau the shift becomes a bonus per action that outweighs any cost, so that more actions
/// always pay.
///
/// ```
/// use vts_pendulum::TaskReward;
/// assert_eq!(TaskReward::default(), TaskReward::Gymnasium);
/// assert_eq!(TaskReward::Gymnasium.as_str(), "gymnasium");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskReward {
    /// Gymnasium's reward, `-cost`, in `[-max_cost, 0]` per base step.
    #[default]
    Gymnasium,
    /// Gymnasium's reward shifted up by the largest cost a base step can have,
    /// `max_cost - cost`, in `[0, max_cost]` per base step ([`PendulumConfig::max_cost`],
    /// 16.2736044 for Gymnasium's constants). An episode is always `max_episode_steps` base steps,
    /// so every episode's return is Gymnasium's plus the same `max_episode_steps * max_cost`.
    Shifted,
}

impl TaskReward {
    /// The lowercase name used in TOML (`gymnasium`, `shifted`).
    pub fn as_str(self) -> &'static str {
        match self {
            TaskReward::Gymnasium => "gymnasium",
            TaskReward::Shifted => "shifted",
        }
    }
}

/// The pendulum's configuration. The defaults are Gymnasium 1.4's `Pendulum-v1`
/// (`PendulumEnv.__init__` and the registration's `max_episode_steps=200`), with the duration range
/// of this project's Python examples (`VariableTimeStep(gym.make("Pendulum-v1"), t_min=0.05,
/// t_max=0.5)`): from one base step to ten.
///
/// Every key is optional in TOML, and an unknown key is an error:
///
/// ```
/// use vts_pendulum::{PendulumConfig, TaskReward};
/// let cfg: PendulumConfig = toml::from_str("g = 9.81\nreward = \"gymnasium\"").unwrap();
/// assert_eq!(cfg.g, 9.81);
/// assert_eq!(cfg.reward, TaskReward::Gymnasium);
/// assert_eq!(cfg.max_episode_steps, 200);
/// assert!(toml::from_str::<PendulumConfig>("gravity = 9.81").is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PendulumConfig {
    /// Gravitational acceleration, in m/s^2 (Gymnasium's `g`, the one argument `gymnasium.make`
    /// takes), finite and >= 0.
    pub g: f64,
    /// The pendulum's mass, in kilograms (Gymnasium's `m`), finite and > 0.
    pub m: f64,
    /// The pendulum's length, in metres (Gymnasium's `l`), finite and > 0.
    pub l: f64,
    /// The base step, in seconds (Gymnasium's `dt`): one Gymnasium `step`. Finite and > 0.
    pub dt: f64,
    /// The largest angular speed, in rad/s (Gymnasium's `max_speed`); the speed is clipped to
    /// `[-max_speed, max_speed]` after every base step. Finite and > 0.
    pub max_speed: f64,
    /// The largest torque, in N m (Gymnasium's `max_torque`); the torque is clipped to
    /// `[-max_torque, max_torque]`. Finite and > 0.
    pub max_torque: f64,
    /// The base steps after which an episode is truncated (Gymnasium's `TimeLimit`,
    /// `max_episode_steps`), at least 1.
    pub max_episode_steps: u32,
    /// The shortest action duration, in seconds; shorter commands are clamped up to it. A whole
    /// number >= 1 of `dt`, and <= `t_max`.
    pub t_min: f64,
    /// The longest action duration, in seconds; longer commands are clamped down to it. A whole
    /// number of `dt`, >= `t_min`.
    pub t_max: f64,
    /// The task reward the learners see: `gymnasium` (the default) or `shifted`.
    pub reward: TaskReward,
}

impl Default for PendulumConfig {
    fn default() -> Self {
        Self {
            g: 10.0,
            m: 1.0,
            l: 1.0,
            dt: 0.05,
            max_speed: 8.0,
            max_torque: 2.0,
            max_episode_steps: 200,
            t_min: 0.05,
            t_max: 0.5,
            reward: TaskReward::Gymnasium,
        }
    }
}

impl PendulumConfig {
    /// Checks every key; the error names the first bad key, what would be valid and the value
    /// given. Values are checked in the order of the fields.
    ///
    /// ```
    /// use vts_pendulum::PendulumConfig;
    /// let bad = PendulumConfig { dt: 0.0, ..PendulumConfig::default() };
    /// assert_eq!(bad.validate().unwrap_err().to_string(), "dt must be > 0 seconds (finite), got 0");
    /// ```
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(ok: bool, key: &'static str, expected: &str, got: f64) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError::new(key, expected, got))
            }
        }
        let finite_pos = |v: f64| v.is_finite() && v > 0.0;
        check(
            self.g.is_finite() && self.g >= 0.0,
            "g",
            ">= 0 m/s^2 (finite)",
            self.g,
        )?;
        check(finite_pos(self.m), "m", "> 0 kilograms (finite)", self.m)?;
        check(finite_pos(self.l), "l", "> 0 metres (finite)", self.l)?;
        check(finite_pos(self.dt), "dt", "> 0 seconds (finite)", self.dt)?;
        check(
            finite_pos(self.max_speed),
            "max_speed",
            "> 0 rad/s (finite)",
            self.max_speed,
        )?;
        // The torque is clipped in float32, as Gymnasium's float32 action space clips it: a bound
        // that float32 cannot hold would clip to infinity.
        check(
            finite_pos(self.max_torque) && (self.max_torque as f32).is_finite(),
            "max_torque",
            "> 0 N m (finite in float32)",
            self.max_torque,
        )?;
        if self.max_episode_steps < 1 {
            return Err(ConfigError::new(
                "max_episode_steps",
                ">= 1 base steps",
                self.max_episode_steps,
            ));
        }
        let t_min_range = format!("> 0 seconds and <= t_max ({})", self.t_max);
        check(finite_pos(self.t_min), "t_min", &t_min_range, self.t_min)?;
        check(
            self.t_max.is_finite(),
            "t_max",
            &format!(">= t_min ({}) seconds (finite)", self.t_min),
            self.t_max,
        )?;
        check(self.t_min <= self.t_max, "t_min", &t_min_range, self.t_min)?;
        // Only whole base steps can run, so the bounds must be whole numbers of them (as
        // `VariableTimeStep` requires): otherwise MOSEAC's R_tau = t_min / t would compare
        // durations that never ran.
        for (key, seconds) in [("t_min", self.t_min), ("t_max", self.t_max)] {
            if whole_steps(seconds, self.dt).is_none() {
                // To 12 digits, so that 3 * 0.05 reads 0.15.
                let short = |k: f64| (k.max(1.0) * self.dt * 1e12).round() / 1e12;
                let below = short((seconds / self.dt).floor());
                let above = short((seconds / self.dt).ceil());
                return Err(ConfigError::new(
                    key,
                    &format!(
                        "a whole number >= 1 of base steps dt = {} s (the nearest: {below} or \
                         {above})",
                        self.dt
                    ),
                    seconds,
                ));
            }
        }
        Ok(())
    }

    /// The fewest and the most base steps an action holds its torque for: `t_min / dt` and
    /// `t_max / dt`.
    ///
    /// # Panics
    ///
    /// If the configuration does not pass [`PendulumConfig::validate`].
    ///
    /// ```
    /// use vts_pendulum::PendulumConfig;
    /// assert_eq!(PendulumConfig::default().base_step_range(), (1, 10));
    /// ```
    pub fn base_step_range(&self) -> (u32, u32) {
        match (
            whole_steps(self.t_min, self.dt),
            whole_steps(self.t_max, self.dt),
        ) {
            (Some(lo), Some(hi)) => (lo, hi),
            _ => panic!("base_step_range: t_min and t_max are not whole numbers of dt"),
        }
    }

    /// The largest cost one base step can have, in reward units: Gymnasium's cost at the angle
    /// pi, the speed `max_speed` and the torque `max_torque`, computed by the same arithmetic as
    /// every step's cost (so that no cost exceeds it by a rounding). 16.2736044 for Gymnasium's
    /// constants, the minimum reward its docstring states.
    ///
    /// ```
    /// use vts_pendulum::PendulumConfig;
    /// let c = PendulumConfig::default().max_cost();
    /// assert!((c - 16.2736044).abs() < 1e-7);
    /// ```
    pub fn max_cost(&self) -> f64 {
        crate::env::cost(
            -std::f64::consts::PI,
            self.max_speed,
            self.max_torque as f32,
        )
    }
}

/// `seconds / dt` as a whole number >= 1, to a relative 1e-9 (so that 0.15 / 0.05 =
/// 2.9999999999999996 is 3, as `VariableTimeStep` reads it), or `None`.
fn whole_steps(seconds: f64, dt: f64) -> Option<u32> {
    let q = seconds / dt;
    let k = q.round_ties_even();
    (k >= 1.0 && k <= f64::from(u32::MAX) && (q - k).abs() <= 1e-9 * k).then_some(k as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_gymnasiums_pendulum_and_valid() {
        let c = PendulumConfig::default();
        c.validate().unwrap();
        assert_eq!((c.g, c.m, c.l, c.dt), (10.0, 1.0, 1.0, 0.05));
        assert_eq!((c.max_speed, c.max_torque), (8.0, 2.0));
        assert_eq!(c.max_episode_steps, 200);
        assert_eq!((c.t_min, c.t_max), (0.05, 0.5));
    }

    #[test]
    fn each_error_names_its_key_and_what_is_valid() {
        let d = PendulumConfig::default;
        let cases: Vec<(PendulumConfig, &str, &str)> = vec![
            (PendulumConfig { g: -1.0, ..d() }, "g", ">= 0 m/s^2"),
            (PendulumConfig { g: f64::NAN, ..d() }, "g", ">= 0 m/s^2"),
            (PendulumConfig { m: 0.0, ..d() }, "m", "> 0 kilograms"),
            (
                PendulumConfig {
                    l: f64::INFINITY,
                    ..d()
                },
                "l",
                "> 0 metres",
            ),
            (PendulumConfig { dt: -0.05, ..d() }, "dt", "> 0 seconds"),
            (
                PendulumConfig {
                    max_speed: 0.0,
                    ..d()
                },
                "max_speed",
                "> 0 rad/s",
            ),
            (
                PendulumConfig {
                    max_torque: 1e39,
                    ..d()
                },
                "max_torque",
                "float32",
            ),
            (
                PendulumConfig {
                    max_episode_steps: 0,
                    ..d()
                },
                "max_episode_steps",
                ">= 1",
            ),
            (
                PendulumConfig { t_min: 0.0, ..d() },
                "t_min",
                "<= t_max (0.5)",
            ),
            (
                PendulumConfig {
                    t_max: f64::NAN,
                    ..d()
                },
                "t_max",
                ">= t_min (0.05)",
            ),
            (
                PendulumConfig { t_max: 0.01, ..d() },
                "t_min",
                "<= t_max (0.01)",
            ),
        ];
        for (cfg, key, expected) in cases {
            let err = cfg.validate().expect_err(key);
            let msg = err.to_string();
            assert_eq!(err.key, key, "{msg}");
            assert!(msg.starts_with(key), "{msg}");
            assert!(msg.contains(expected), "{msg} should say {expected}");
            assert!(msg.contains(", got "), "{msg}");
        }
    }

    #[test]
    fn toml_round_trips_rejects_unknown_keys_and_fills_defaults() {
        let cfg = PendulumConfig {
            g: 9.81,
            reward: TaskReward::Gymnasium,
            max_episode_steps: 500,
            ..PendulumConfig::default()
        };
        let text = toml::to_string(&cfg).unwrap();
        assert_eq!(toml::from_str::<PendulumConfig>(&text).unwrap(), cfg);
        assert_eq!(
            toml::from_str::<PendulumConfig>("").unwrap(),
            PendulumConfig::default()
        );
        let err = toml::from_str::<PendulumConfig>("max_steps = 10")
            .unwrap_err()
            .to_string();
        assert!(err.contains("max_steps"), "{err}");
        let err = toml::from_str::<PendulumConfig>("reward = \"negative\"")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("gymnasium") && err.contains("shifted"),
            "{err}"
        );
    }

    #[test]
    fn max_cost_is_gymnasiums_stated_minimum_reward() {
        // Gymnasium's docstring: -(pi^2 + 0.1 * 8^2 + 0.001 * 2^2) = -16.2736044.
        let c = PendulumConfig::default().max_cost();
        let exact = std::f64::consts::PI.powi(2) + 6.4 + 0.004;
        assert!((c - exact).abs() < 1e-9, "{c} vs {exact}");
        // The torque term is float32 arithmetic, so the bound sits just above the real number.
        assert!(c >= exact);
    }
}
