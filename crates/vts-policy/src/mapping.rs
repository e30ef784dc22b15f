//! [`ActionMapping`]: how the policy's squashed outputs, each in `[-1, 1]`, become a duration in
//! seconds and forces in newtons, exactly as the training loop (`baselines`' `execute`) maps them.

use serde::{Deserialize, Serialize};

/// How the normalised action (each entry `tanh` of the mean, in `[-1, 1]`) becomes physical
/// units: the `[action]` section of the run together with the environment's ranges.
///
/// The arithmetic is the training loop's, in `f64` from the `f32` outputs: a duration
/// `t_min + (u + 1) / 2 * (t_max - t_min)` with `u` clamped to `[-1, 1]`, a force `u * max_force`.
///
/// ```
/// use vts_policy::ActionMapping;
/// let m = ActionMapping::Variable { t_min: 0.01, t_max: 1.0, max_force: 6.0 };
/// let mut physical = [0.0; 3];
/// m.to_physical(&[-1.0, 0.5, -0.25], &mut physical);
/// assert_eq!(physical, [0.01, 3.0, -1.5]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ActionMapping {
    /// MOSEAC and SEAC: the outputs are `[duration, fx, fy]`; the physical action is
    /// `[seconds, newtons, newtons]`.
    Variable {
        /// The shortest duration, in seconds (output -1).
        t_min: f64,
        /// The longest duration, in seconds (output 1).
        t_max: f64,
        /// The force of output 1 on either axis, in newtons.
        max_force: f64,
    },
    /// MOSEAC and SEAC as the published code ran them: the outputs are `[duration, fx, fy]`, the
    /// duration's `relu6` in `[0, 6]` becoming `(a / 6) (t_max - t_min) + t_min` seconds
    /// (`Adapter.py`, `Action_t_relu6_adapter`), the forces as [`ActionMapping::Variable`]'s.
    ///
    /// ```
    /// use vts_policy::ActionMapping;
    /// let m = ActionMapping::VariableRelu6 { t_min: 0.01, t_max: 1.0, max_force: 6.0 };
    /// let mut physical = [0.0; 3];
    /// m.to_physical(&[3.0, 0.5, -0.25], &mut physical);
    /// assert_eq!(physical, [0.505, 3.0, -1.5]);
    /// m.to_physical(&[0.0, 0.0, 0.0], &mut physical);
    /// assert_eq!(physical[0], 0.01);
    /// ```
    #[serde(rename = "variable_relu6")]
    VariableRelu6 {
        /// The shortest duration, in seconds (output 0).
        t_min: f64,
        /// The longest duration, in seconds (output 6).
        t_max: f64,
        /// The force of output 1 on either axis, in newtons.
        max_force: f64,
    },
    /// Fixed-rate SAC: the outputs are `[fx, fy]`, held for `duration`; the physical action is
    /// `[seconds, newtons, newtons]`, its first entry always `duration`.
    Fixed {
        /// The duration of every action, in seconds.
        duration: f64,
        /// The force of output 1 on either axis, in newtons.
        max_force: f64,
    },
    /// A variable action in an environment of `controls` control components (any number but the
    /// kinematics task's two forces, which [`ActionMapping::Variable`] keeps): the outputs are
    /// `[duration, u_1..u_controls]`, the physical action `[seconds, control..]`, each control
    /// its output times `max_control`.
    ///
    /// ```
    /// use vts_policy::ActionMapping;
    /// let m = ActionMapping::VariableControls { t_min: 0.05, t_max: 0.5, max_control: 2.0, controls: 1 };
    /// let mut physical = [0.0; 2];
    /// m.to_physical(&[1.0, -0.5], &mut physical);
    /// assert_eq!(physical, [0.5, -1.0]);
    /// ```
    #[serde(rename = "variable_controls")]
    VariableControls {
        /// The shortest duration, in seconds (output -1).
        t_min: f64,
        /// The longest duration, in seconds (output 1).
        t_max: f64,
        /// The control of output 1, in the environment's units.
        max_control: f64,
        /// The number of control components.
        controls: usize,
    },
    /// A fixed duration in an environment of `controls` control components (any number but the
    /// kinematics task's two, which [`ActionMapping::Fixed`] keeps): the outputs are the
    /// controls, the physical action `[duration, control..]`.
    #[serde(rename = "fixed_controls")]
    FixedControls {
        /// The duration of every action, in seconds.
        duration: f64,
        /// The control of output 1, in the environment's units.
        max_control: f64,
        /// The number of control components.
        controls: usize,
    },
    /// A CTCO option: the outputs are a duration and `n_basis` radial-basis weights per force
    /// axis; the physical action is the duration in seconds and the weights in newtons
    /// (`[seconds, wx_1..wx_n, wy_1..wy_n]`), the option run as base steps of `dt` seconds whose
    /// force is the weights' normalised radial-basis profile (`baselines::rbf_profile`).
    Ctco {
        /// The shortest duration, in seconds (output -1).
        t_min: f64,
        /// The longest duration, in seconds (output 1).
        t_max: f64,
        /// The force of weight 1, in newtons.
        max_force: f64,
        /// Radial basis functions per force axis.
        n_basis: usize,
        /// The option's base step, in seconds.
        dt: f64,
    },
}

/// The most control components a mapping may have: far beyond any environment's, and small
/// enough that the action's length cannot overflow.
pub const MAX_CONTROLS: usize = 1024;

/// The most radial-basis weights per axis a CTCO mapping may have (the paper's runs use 3): far
/// beyond any trained network's output, and small enough that the action's length cannot
/// overflow.
pub const MAX_BASIS: usize = 1024;

impl ActionMapping {
    /// Whether the first output is `relu6` of the mean, in `[0, 6]`, rather than `tanh`.
    pub fn relu6_first(&self) -> bool {
        matches!(self, ActionMapping::VariableRelu6 { .. })
    }

    /// The number of policy outputs: 3, 2, `1 + 2 * n_basis`, or `1 + controls` and `controls`
    /// for the mappings of any number of controls.
    pub fn action_dim(&self) -> usize {
        match *self {
            ActionMapping::Variable { .. } | ActionMapping::VariableRelu6 { .. } => 3,
            ActionMapping::Fixed { .. } => 2,
            ActionMapping::VariableControls { controls, .. } => controls.saturating_add(1),
            ActionMapping::FixedControls { controls, .. } => controls,
            // Saturating, so that a crafted file's n_basis cannot overflow before `validate`
            // refuses it.
            ActionMapping::Ctco { n_basis, .. } => n_basis.saturating_mul(2).saturating_add(1),
        }
    }

    /// The length of the physical action: 3 for the variable and fixed actions (the duration
    /// first), `1 + 2 * n_basis` for an option, `1 + controls` for the mappings of any number of
    /// controls.
    pub fn physical_dim(&self) -> usize {
        match *self {
            ActionMapping::VariableControls { controls, .. }
            | ActionMapping::FixedControls { controls, .. } => controls.saturating_add(1),
            ActionMapping::Variable { .. }
            | ActionMapping::VariableRelu6 { .. }
            | ActionMapping::Fixed { .. } => 3,
            ActionMapping::Ctco { n_basis, .. } => n_basis.saturating_mul(2).saturating_add(1),
        }
    }

    /// Checks the values: finite, `0 < t_min <= t_max`, a positive force, `n_basis` from 1 to
    /// [`MAX_BASIS`] and a positive `dt`. The error says which.
    pub(crate) fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a finite number > 0, got {x}"))
            }
        };
        let range = |t_min: f64, t_max: f64| {
            positive("t_min", t_min)?;
            positive("t_max", t_max)?;
            if t_min <= t_max {
                Ok(())
            } else {
                Err(format!("t_min {t_min} is above t_max {t_max}"))
            }
        };
        let controls = |controls: usize| {
            if (1..=MAX_CONTROLS).contains(&controls) {
                Ok(())
            } else {
                Err(format!(
                    "controls must be an integer from 1 to {MAX_CONTROLS}, got {controls}"
                ))
            }
        };
        match *self {
            ActionMapping::Variable {
                t_min,
                t_max,
                max_force,
            }
            | ActionMapping::VariableRelu6 {
                t_min,
                t_max,
                max_force,
            } => {
                range(t_min, t_max)?;
                positive("max_force", max_force)
            }
            ActionMapping::VariableControls {
                t_min,
                t_max,
                max_control,
                controls: n,
            } => {
                range(t_min, t_max)?;
                positive("max_control", max_control)?;
                controls(n)
            }
            ActionMapping::FixedControls {
                duration,
                max_control,
                controls: n,
            } => {
                positive("duration", duration)?;
                positive("max_control", max_control)?;
                controls(n)
            }
            ActionMapping::Fixed {
                duration,
                max_force,
            } => {
                positive("duration", duration)?;
                positive("max_force", max_force)
            }
            ActionMapping::Ctco {
                t_min,
                t_max,
                max_force,
                n_basis,
                dt,
            } => {
                range(t_min, t_max)?;
                positive("max_force", max_force)?;
                positive("dt", dt)?;
                if !(1..=MAX_BASIS).contains(&n_basis) {
                    return Err(format!(
                        "n_basis must be an integer from 1 to {MAX_BASIS}, got {n_basis}"
                    ));
                }
                Ok(())
            }
        }
    }

    /// Maps a normalised action `u` (of [`ActionMapping::action_dim`] entries) into `out` (of
    /// [`ActionMapping::physical_dim`] entries), in seconds and newtons.
    ///
    /// # Panics
    ///
    /// When the lengths are not those; [`crate::Policy`] always passes the right ones.
    pub fn to_physical(&self, u: &[f32], out: &mut [f64]) {
        assert_eq!(u.len(), self.action_dim(), "normalised action length");
        assert_eq!(out.len(), self.physical_dim(), "physical action length");
        // vts-core's DurationRange::from_unit, term for term.
        let duration = |t_min: f64, t_max: f64, u: f32| {
            let u = (u as f64).clamp(-1.0, 1.0);
            t_min + (u + 1.0) * 0.5 * (t_max - t_min)
        };
        match *self {
            ActionMapping::VariableControls {
                t_min,
                t_max,
                max_control,
                ..
            } => {
                out[0] = duration(t_min, t_max, u[0]);
                for (o, &x) in out[1..].iter_mut().zip(&u[1..]) {
                    *o = x as f64 * max_control;
                }
            }
            ActionMapping::FixedControls {
                duration,
                max_control,
                ..
            } => {
                out[0] = duration;
                for (o, &x) in out[1..].iter_mut().zip(u) {
                    *o = x as f64 * max_control;
                }
            }
            ActionMapping::Variable {
                t_min,
                t_max,
                max_force,
            } => {
                out[0] = duration(t_min, t_max, u[0]);
                out[1] = u[1] as f64 * max_force;
                out[2] = u[2] as f64 * max_force;
            }
            ActionMapping::VariableRelu6 {
                t_min,
                t_max,
                max_force,
            } => {
                // baselines' relu6_duration, term for term.
                let a = (u[0] as f64).clamp(0.0, 6.0);
                out[0] = (a / 6.0) * (t_max - t_min) + t_min;
                out[1] = u[1] as f64 * max_force;
                out[2] = u[2] as f64 * max_force;
            }
            ActionMapping::Fixed {
                duration,
                max_force,
            } => {
                out[0] = duration;
                out[1] = u[0] as f64 * max_force;
                out[2] = u[1] as f64 * max_force;
            }
            ActionMapping::Ctco {
                t_min,
                t_max,
                max_force,
                ..
            } => {
                out[0] = duration(t_min, t_max, u[0]);
                for (o, &w) in out[1..].iter_mut().zip(&u[1..]) {
                    *o = w as f64 * max_force;
                }
            }
        }
    }
}
