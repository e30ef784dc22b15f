//! One decision of the agent, executed in the environment: the part of the training loop that
//! differs between algorithms.

use vts_core::{Action, Event, RewardScheme, StepError, VtsEnv};
use vts_env::KinematicsEnv;

use crate::{ActionConfig, OptionReward};
use sac::FirstSquash;
use vts_core::DurationRange;

/// What one decision did.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The observation after the decision.
    pub obs: Vec<f64>,
    /// The shaped reward the learner stores (CTCO: the discounted sum over its base steps).
    pub reward: f64,
    /// The sum of the task rewards of the decision's base steps.
    pub task_reward: f64,
    /// Seconds that passed.
    pub elapsed: f64,
    /// The duration the decision commanded, in seconds.
    pub duration: f64,
    /// The episode reached a terminal state.
    pub terminated: bool,
    /// The environment cut the episode (its own step limit).
    pub truncated: bool,
    /// The last event.
    pub event: Event,
    /// The bootstrap discount: gamma, or gamma^k for a CTCO option of k base steps.
    pub discount: f64,
    /// Environment steps executed (1, or k for CTCO).
    pub base_steps: u32,
    /// The force held through the decision (N per axis, before the environment's clamp), or
    /// `None` for a CTCO option, whose force changes from one base step to the next, and in an
    /// environment whose control is not two components ([`Outcome::control`] holds it there).
    pub force: Option<[f64; 2]>,
    /// The control held through the decision (before the environment's clamp), or `None` for a
    /// CTCO option.
    pub control: Option<Vec<f64>>,
}

/// The force of normalised weights `w` (one per basis function, each in `[-1, 1]`) at phase `tau`
/// of an option, as a fraction of the maximum force: normalised Gaussian radial basis functions,
/// centres `linspace(-0.5/n, 1 + 0.5/n, n)` and variance `0.5 * ((1 + 1/n) / n)^2`, as in the CTCO
/// authors' code.
///
/// ```
/// // One basis function: the profile is its weight, whatever the phase.
/// assert!((baselines::rbf_profile(&[0.4], 0.7) - 0.4).abs() < 1e-6); // 0.4 as f32
/// ```
pub fn rbf_profile(w: &[f32], tau: f64) -> f64 {
    let n = w.len();
    let nf = n as f64;
    let variance = 0.5 * ((1.0 + 1.0 / nf) / nf).powi(2);
    let (lo, hi) = (-0.5 / nf, 1.0 + 0.5 / nf);
    let mut num = 0.0;
    let mut den = 0.0;
    for (j, &wj) in w.iter().enumerate() {
        let c = if n == 1 {
            lo
        } else {
            lo + (hi - lo) * j as f64 / (nf - 1.0)
        };
        let phi = (-(tau - c).powi(2) / (2.0 * variance)).exp();
        num += wj as f64 * phi;
        den += phi;
    }
    if den > 0.0 { num / den } else { 0.0 }
}

/// The number of base steps of `dt` seconds in an option of `d` seconds: `max(1, floor(d / dt))`
/// (with a tolerance of 1e-6 of a base step, so that 0.3 / 0.01 counts as 30 even when the duration
/// comes from an f32 policy output and lands a hair below the multiple).
pub fn base_steps(d: f64, dt: f64) -> u32 {
    ((d / dt + 1e-6).floor() as u32).max(1)
}

/// The duration of a relu6 head's output `a` in `[0, 6]` (clamped there): `(a / 6)(t_max - t_min)
/// + t_min`, as the published code's `Action_t_relu6_adapter` (`Adapter.py`), whose floor at
/// t_min (`main.py`) only the clamp's 0 reaches.
///
/// ```
/// let range = vts_core::DurationRange::new(0.01, 1.0).unwrap();
/// assert_eq!(baselines::relu6_duration(range, 0.0), 0.01);
/// assert_eq!(baselines::relu6_duration(range, 6.0), 1.0);
/// assert_eq!(baselines::relu6_duration(range, -2.0), 0.01);
/// ```
pub fn relu6_duration(range: DurationRange, a: f32) -> f64 {
    let a = (a as f64).clamp(0.0, 6.0);
    (a / 6.0) * (range.max() - range.min()) + range.min()
}

/// Executes the policy's normalised action `u` in the kinematics environment `env`, under
/// `reward` and `gamma`: [`execute_in`] with the environment's `max_force`.
pub fn execute(
    env: &mut KinematicsEnv,
    action: &ActionConfig,
    squash: FirstSquash,
    u: &[f32],
    reward: &dyn RewardScheme,
    gamma: f64,
) -> Result<Outcome, StepError> {
    let f_max = env.config().max_force;
    execute_in(env, f_max, action, squash, u, reward, gamma)
}

/// Executes the policy's normalised action `u` in `env`, each control output times
/// `max_control`, under `reward` and `gamma`.
pub fn execute_in<E: VtsEnv + ?Sized>(
    env: &mut E,
    max_control: f64,
    action: &ActionConfig,
    squash: FirstSquash,
    u: &[f32],
    reward: &dyn RewardScheme,
    gamma: f64,
) -> Result<Outcome, StepError> {
    let (range, f_max) = (env.duration_range(), max_control);
    let controls = env.control_dim();
    let force = |x: f32| x as f64 * f_max;
    let single = |env: &mut E, a: Action| -> Result<Outcome, StepError> {
        let s = env.step(&a)?;
        let force = (a.control.len() == 2).then(|| [a.control[0], a.control[1]]);
        Ok(Outcome {
            control: Some(a.control),
            reward: reward.reward(&s.parts),
            task_reward: s.parts.task_reward,
            elapsed: s.parts.elapsed,
            duration: s.parts.duration,
            terminated: s.terminated,
            truncated: s.truncated,
            event: s.event,
            discount: gamma,
            base_steps: 1,
            force,
            obs: s.obs,
        })
    };
    match *action {
        ActionConfig::Variable {} => {
            let duration = match squash {
                FirstSquash::Tanh => range.from_unit(u[0] as f64),
                FirstSquash::Relu6 => relu6_duration(range, u[0]),
            };
            single(
                env,
                Action::new(duration, u[1..].iter().map(|&x| force(x)).collect()),
            )
        }
        ActionConfig::Fixed { duration } => single(
            env,
            Action::new(duration, u.iter().map(|&x| force(x)).collect()),
        ),
        ActionConfig::Ctco {
            n_basis,
            dt,
            option_reward,
            option_penalty,
        } => {
            let d = range.from_unit(u[0] as f64);
            let k = base_steps(d, dt);
            let weights: Vec<&[f32]> = u[1..].chunks(n_basis).take(controls).collect();
            let mut out = Outcome {
                obs: Vec::new(),
                reward: 0.0,
                task_reward: 0.0,
                elapsed: 0.0,
                duration: d,
                terminated: false,
                truncated: false,
                event: Event::None,
                discount: 1.0,
                base_steps: 0,
                force: None,
                control: None,
            };
            for i in 0..k {
                let tau = i as f64 * dt / d;
                let a = Action::new(
                    dt,
                    weights
                        .iter()
                        .map(|w| f_max * rbf_profile(w, tau))
                        .collect(),
                );
                let s = env.step(&a)?;
                // The option's reward: sum_i gamma^i r_i over its base steps, each weighted by the
                // time it lasted under the authors' continuous-time integral (dt, or less on the
                // step that ends the episode at a contact).
                let weight = match option_reward {
                    OptionReward::Sum => 1.0,
                    OptionReward::Integral => s.parts.elapsed,
                };
                out.reward += weight * out.discount * reward.reward(&s.parts);
                out.discount *= gamma;
                out.task_reward += s.parts.task_reward;
                out.elapsed += s.parts.elapsed;
                out.base_steps += 1;
                out.terminated = s.terminated;
                out.truncated = s.truncated;
                if s.event != Event::None {
                    out.event = s.event;
                }
                out.obs = s.obs;
                if s.terminated || s.truncated {
                    break;
                }
            }
            // The authors' price on the option, once, after its reward (`CTCO/run.py`); x - 0 is
            // x, bit for bit, so the default changes nothing.
            out.reward -= option_penalty;
            Ok(out)
        }
    }
}
