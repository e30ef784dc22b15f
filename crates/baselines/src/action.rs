//! The action parameterisation of each algorithm ([`ActionConfig`], the `[action]` section):
//! how the policy's outputs become a duration and a force, and how many outputs there are.

use crate::EnvSpec;
use serde::{Deserialize, Serialize};

/// How the policy's output becomes an action.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ActionConfig {
    /// Duration and force: the policy outputs `[duration, fx, fy]`, each in `[-1, 1]`, mapped to
    /// `[t_min, t_max]` seconds and `[-max_force, max_force]` newtons (MOSEAC, SEAC).
    Variable {},
    /// Force only, held for a fixed duration (fixed-rate SAC).
    Fixed {
        /// The duration of every action, in seconds (1/20 or 1/60), within
        /// [env.t_min, env.t_max].
        duration: f64,
    },
    /// A CTCO option: a duration and `n_basis` radial-basis weights per force axis, executed as
    /// base steps of `dt` seconds.
    Ctco {
        /// Radial basis functions per force axis, at least 1.
        n_basis: usize,
        /// The base step, in seconds (the env's t_min), within [env.t_min, env.t_max]. An option
        /// of duration d runs `floor(d / dt)` base steps, at least one ([`crate::base_steps`]):
        /// so with dt above t_min an option shorter than dt still runs a whole dt. The
        /// duration a step reports is the commanded d; its elapsed time is what ran.
        dt: f64,
        /// How the option's base-step rewards add up.
        #[serde(default)]
        option_reward: OptionReward,
        /// Subtracted once from every option's reward, finite and >= 0: the CTCO authors'
        /// `Duration_penalty_const` (`CTCO/run.py`, `R -= ...`; 0.02 in their example config),
        /// a price on each option that favours fewer, longer ones. 0 (the default) adds none.
        #[serde(default)]
        option_penalty: f64,
    },
}

/// How a CTCO option's reward is made from the rewards r_i of its base steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OptionReward {
    /// `sum_i gamma^i r_i`: the discrete-time return of the option.
    #[default]
    Sum,
    /// `sum_i dt_i gamma^i r_i`, dt_i the time base step i lasted (dt, or less when a contact
    /// ends it): the CTCO authors' continuous-time integral of the reward over the option, in
    /// reward-seconds (Karimi et al., 2023). The +-500 of a goal or crash shrink with it.
    Integral,
}

impl ActionConfig {
    /// Checks the parameterisation against the environment `env` it acts in; the error names the
    /// key relative to `[action]`.
    pub fn validate(&self, env: &impl EnvSpec) -> Result<(), vts_core::ConfigError> {
        let range = env.durations();
        let (t_min, t_max) = (range.min(), range.max());
        let within = |key: &'static str, d: f64| {
            if d.is_finite() && d >= t_min && d <= t_max {
                Ok(())
            } else {
                Err(vts_core::ConfigError::new(
                    key,
                    &format!("in [env.t_min, env.t_max] = [{t_min}, {t_max}] seconds"),
                    d,
                ))
            }
        };
        match *self {
            ActionConfig::Variable {} => Ok(()),
            ActionConfig::Fixed { duration } => within("duration", duration),
            ActionConfig::Ctco {
                n_basis,
                dt,
                option_penalty,
                ..
            } => {
                if !(1..=vts_policy::MAX_BASIS).contains(&n_basis) {
                    return Err(vts_core::ConfigError::new(
                        "n_basis",
                        &format!(
                            "an integer from 1 to {} (what a policy file can hold)",
                            vts_policy::MAX_BASIS
                        ),
                        n_basis,
                    ));
                }
                if !(option_penalty.is_finite() && option_penalty >= 0.0) {
                    return Err(vts_core::ConfigError::new(
                        "option_penalty",
                        "a finite number >= 0 (the CTCO authors' 0.02; 0 for none)",
                        option_penalty,
                    ));
                }
                within("dt", dt)
            }
        }
    }

    /// The number of policy outputs: 3 for the variable action (duration, fx, fy), 2 for a
    /// fixed duration (fx, fy), `1 + 2 * n_basis` for a CTCO option.
    ///
    /// ```
    /// use baselines::ActionConfig;
    /// assert_eq!(ActionConfig::Variable {}.dim(), 3);
    /// assert_eq!(ActionConfig::Fixed { duration: 0.05 }.dim(), 2);
    /// ```
    pub fn dim(&self) -> usize {
        self.dim_for(2)
    }

    /// The number of policy outputs in an environment of `controls` control components: the
    /// duration (but for a fixed one) and each control, or `n_basis` weights per control.
    ///
    /// ```
    /// use baselines::ActionConfig;
    /// assert_eq!(ActionConfig::Variable {}.dim_for(1), 2);
    /// assert_eq!(ActionConfig::Fixed { duration: 0.05 }.dim_for(1), 1);
    /// ```
    pub fn dim_for(&self, controls: usize) -> usize {
        match *self {
            ActionConfig::Variable {} => 1 + controls,
            ActionConfig::Fixed { .. } => controls,
            ActionConfig::Ctco { n_basis, .. } => 1 + controls * n_basis,
        }
    }
}
