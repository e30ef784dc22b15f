//! The learner, [`Sac`]: its parameters, optimisers and generator, how it is built, how it acts,
//! and its state as plain values for the checkpoint. Its gradient step is `update.rs`.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use tch::Tensor;

use crate::executor::Executor;
use crate::nn::{Adam, FlatMlp, ScalarAdam, flat, to_host};
use crate::{Entropy, SacConfig, SacError};

mod shard;
mod update;

#[cfg(test)]
mod tests;

use shard::{Nets, Scratch};
pub use update::UpdateStats;

/// A Soft Actor-Critic learner (Haarnoja et al., 2018): a tanh-squashed Gaussian actor, twin
/// critics with targets, and a learned temperature.
///
/// Every action dimension, the duration included, is squashed by tanh into `[-1, 1]`, or the
/// first one by relu6 into `[0, 6]` as the published MOSEAC code does
/// ([`crate::FirstSquash`]); the caller maps that onto the environment's ranges.
///
/// ```
/// use sac::{Sac, SacConfig};
/// let cfg = SacConfig { hidden: vec![16, 16], ..SacConfig::default() };
/// let mut agent = Sac::new(3, 2, &cfg, 7).unwrap();
/// let a = agent.act(&[0.1, -0.2, 0.3], true);
/// assert_eq!(a.len(), 2);
/// assert!(a.iter().all(|x| (-1.0..=1.0).contains(x)));
/// ```
#[derive(Debug)]
pub struct Sac {
    config: SacConfig,
    obs_dim: usize,
    action_dim: usize,
    device: tch::Device,
    /// The layouts of the actor and of the twin critics in their flat tensors.
    actor_net: FlatMlp,
    critic_net: FlatMlp,
    /// The flat parameter tensors. They are only ever changed in place, since `nets` holds views
    /// into them.
    actor: Tensor,
    critic: Tensor,
    critic_target: Tensor,
    /// The flat gradients of the last update, in the parameters' layout.
    actor_grad: Tensor,
    critic_grad: Tensor,
    /// Views of the parameters and of the gradients above.
    nets: Nets,
    actor_opt: Adam,
    critic_opt: Adam,
    log_alpha: f64,
    alpha_opt: ScalarAdam,
    updates: u64,
    /// Drives the policy's Gaussian noise, in training and in stochastic actions.
    rng: Pcg64,
    /// A host copy of the actor's parameters and the update count it was taken at, for acting.
    host_actor: Option<(u64, Vec<f32>)>,
    /// The update's threads, from `config.threads`.
    exec: Executor,
    /// The update's buffers, for the last split of a batch between the threads.
    scratch: Scratch,
}

/// One dense layer of the actor, copied to the host: `y = x W + b`.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorLayer {
    /// The input width.
    pub inputs: usize,
    /// The output width.
    pub outputs: usize,
    /// `inputs * outputs` weights, row-major `[inputs, outputs]`: row `k` holds input `k`'s
    /// weight to each output.
    pub weight: Vec<f32>,
    /// `outputs` biases.
    pub bias: Vec<f32>,
}

/// A learner as plain values, everything a checkpoint keeps: [`Sac::to_state`] takes it and
/// [`Sac::from_state`] builds the learner again.
#[derive(Debug, Clone)]
pub(crate) struct SacState {
    pub(crate) config: SacConfig,
    pub(crate) obs_dim: usize,
    pub(crate) action_dim: usize,
    /// Gradient steps taken.
    pub(crate) updates: u64,
    pub(crate) log_alpha: f64,
    pub(crate) alpha_opt: ScalarAdam,
    /// The step counts of the actor's and the critics' Adam.
    pub(crate) actor_opt_step: u64,
    pub(crate) critic_opt_step: u64,
    pub(crate) rng: Pcg64,
    /// The flat tensors on the host, in the order of [`Sac::flat_tensors`].
    pub(crate) tensors: [Vec<f32>; 7],
}

/// Why a [`SacState`] cannot become a learner.
#[derive(Debug)]
pub(crate) enum StateError {
    /// Its configuration or dimensions are invalid.
    Invalid(SacError),
    /// A flat tensor has the wrong number of values for the networks.
    Size {
        /// The values it has.
        got: usize,
        /// The values the networks need.
        want: usize,
    },
}

/// The twin critics.
const CRITICS: i64 = 2;

impl Sac {
    /// A new learner for observations of `obs_dim` and actions of `action_dim`, its initial
    /// weights and noise drawn from `seed` alone.
    ///
    /// It sets libtorch's thread count on the calling thread to its share of
    /// [`SacConfig::threads`]: build the learner on the thread that will update it.
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        config: &SacConfig,
        seed: u64,
    ) -> Result<Self, SacError> {
        config.validate()?;
        let dims = 1..=SacConfig::MAX_IO_DIM;
        if !dims.contains(&obs_dim) || !dims.contains(&action_dim) {
            return Err(SacError::Config(format!(
                "obs_dim and action_dim must be >= 1 and <= {}, got {obs_dim} and {action_dim}",
                SacConfig::MAX_IO_DIM
            )));
        }
        let device = config.device.to_tch()?;
        let mut rng = Pcg64::seed_from_u64(seed);
        let widths = |input: usize, output: usize| {
            let mut v = vec![input];
            v.extend(&config.hidden);
            v.push(output);
            v
        };
        let actor_net = FlatMlp::new(&widths(obs_dim, 2 * action_dim), None);
        let critic_net = FlatMlp::new(&widths(obs_dim + action_dim, 1), Some(CRITICS));
        let actor = flat(&actor_net.init(&mut rng), device);
        let critic_init = critic_net.init(&mut rng);
        let critic = flat(&critic_init, device);
        let critic_target = flat(&critic_init, device);
        let (actor_grad, critic_grad) = (actor.zeros_like(), critic.zeros_like());
        let nets = Nets::new(
            &actor_net,
            &critic_net,
            [&actor, &critic, &critic_target],
            [&actor_grad, &critic_grad],
            obs_dim,
            action_dim,
        );
        let adam = |p: &Tensor, lr: f64| {
            Adam::new(p, lr, config.adam_beta1, config.adam_beta2, config.adam_eps)
        };
        let log_alpha = match config.entropy {
            Entropy::Auto { init, .. } => init.ln(),
            Entropy::Fixed { alpha } => alpha.ln(),
        };
        Ok(Self {
            actor_opt: adam(&actor, config.actor_lr),
            critic_opt: adam(&critic, config.critic_lr),
            exec: Executor::new(config.threads),
            config: config.clone(),
            obs_dim,
            action_dim,
            device,
            actor_net,
            critic_net,
            actor,
            critic,
            critic_target,
            actor_grad,
            critic_grad,
            nets,
            log_alpha,
            alpha_opt: ScalarAdam::new(),
            updates: 0,
            rng,
            host_actor: None,
            scratch: Scratch::default(),
        })
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// The observation length.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The action length.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// The device the networks live on.
    pub fn device(&self) -> tch::Device {
        self.device
    }

    /// The current temperature alpha, `exp(log alpha)`: under a fixed temperature the
    /// configured value to its last bit or one from it (`exp(ln 0.05)` is 0.05000000000000001),
    /// and 0 exactly for 0.
    pub fn alpha(&self) -> f64 {
        self.log_alpha.exp()
    }

    /// Gradient steps taken so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The target entropy eta, in nats: configured, or `-action_dim`.
    pub fn target_entropy(&self) -> f64 {
        match self.config.entropy {
            Entropy::Auto {
                target: Some(t), ..
            } => t,
            _ => -(self.action_dim as f64),
        }
    }

    /// The jobs of [`Sac::update`] that ran on the second thread since this learner was built
    /// or its threads set (0 on one thread): how a caller learns that the split really ran,
    /// whatever the numbers (on some CPUs the two groupings of the sums round to the same bits).
    pub fn worker_jobs(&self) -> u64 {
        self.exec.worker_jobs()
    }

    /// The number of parameters of the actor and of both critics together.
    pub fn parameter_counts(&self) -> (i64, i64) {
        (self.actor_net.numel(), self.critic_net.numel())
    }

    /// Changes [`SacConfig::threads`], the threads of [`Sac::update`], as for a learner loaded
    /// from a checkpoint (which comes back on one thread: checkpoints do not keep the count).
    /// Like [`Sac::new`], it sets libtorch's thread count on the calling thread. An error names
    /// the key when `threads` is out of range.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), SacError> {
        let config = SacConfig {
            threads,
            ..self.config.clone()
        };
        config.validate()?;
        self.config = config;
        self.exec = Executor::new(threads);
        Ok(())
    }

    /// The policy's action for one observation, each dimension in `[-1, 1]`: `tanh(mean)` when
    /// `deterministic` (evaluation), a sample otherwise; under a relu6 head
    /// ([`crate::FirstSquash::Relu6`]) the first dimension is `relu6` of the same, in `[0, 6]`.
    ///
    /// It runs on the host from a copy of the actor taken after the last update, since one small
    /// forward pass costs less in plain Rust than libtorch's overhead per operation.
    pub fn act(&mut self, obs: &[f32], deterministic: bool) -> Vec<f32> {
        assert_eq!(obs.len(), self.obs_dim, "observation length");
        if self
            .host_actor
            .as_ref()
            .is_none_or(|(at, _)| *at != self.updates)
        {
            self.host_actor = Some((self.updates, to_host(&self.actor)));
        }
        let params = &self.host_actor.as_ref().expect("just filled").1;
        let out = self.actor_net.forward_host(params, obs);
        let (mean, log_std) = out.split_at(self.action_dim);
        let (lo, hi) = (
            self.config.log_std_min as f32,
            self.config.log_std_max as f32,
        );
        let relu6_first = self.config.first_squash == crate::FirstSquash::Relu6;
        mean.iter()
            .zip(log_std)
            .enumerate()
            .map(|(j, (&m, &ls))| {
                let u = if deterministic {
                    m
                } else {
                    let eps: f32 = StandardNormal.sample(&mut self.rng);
                    m + ls.clamp(lo, hi).exp() * eps
                };
                if j == 0 && relu6_first {
                    update::relu6(u)
                } else {
                    u.tanh()
                }
            })
            .collect()
    }

    /// The deterministic policy's layers, copied to the host: the hidden layers (a ReLU after
    /// each), then the mean head, which is the actor's last layer without its log-std outputs.
    /// `tanh` of the mean head's output (`relu6` of its first entry under
    /// [`FirstSquash::Relu6`](crate::FirstSquash::Relu6)) is [`Sac::act`]'s deterministic
    /// action; a policy exported
    /// from these layers (`vts export`) acts without this crate.
    pub fn deterministic_actor(&self) -> Vec<ActorLayer> {
        let params = to_host(&self.actor);
        let layers = self.actor_net.host_layers(&params);
        let last = layers.len() - 1;
        layers
            .into_iter()
            .enumerate()
            .map(|(i, (inputs, outputs, weight, bias))| {
                if i < last {
                    return ActorLayer {
                        inputs,
                        outputs,
                        weight: weight.to_vec(),
                        bias: bias.to_vec(),
                    };
                }
                // The outputs are [mean, log_std], `action_dim` each: keep each row's means.
                let keep = self.action_dim;
                ActorLayer {
                    inputs,
                    outputs: keep,
                    weight: weight
                        .chunks_exact(outputs)
                        .flat_map(|row| &row[..keep])
                        .copied()
                        .collect(),
                    bias: bias[..keep].to_vec(),
                }
            })
            .collect()
    }

    /// `rows` rows of standard normal policy noise, `[rows, action_dim]`, from the learner's
    /// generator.
    fn noise(&mut self, rows: usize) -> Tensor {
        let n = rows * self.action_dim;
        let v: Vec<f32> = (0..n)
            .map(|_| StandardNormal.sample(&mut self.rng))
            .collect();
        Tensor::from_slice(&v)
            .view([rows as i64, self.action_dim as i64])
            .to_device(self.device)
    }

    /// The flat tensors a state holds, in its order: the actor, the critics, the target critics,
    /// the actor's Adam moments `m` and `v`, the critics' `m` and `v`.
    fn flat_tensors(&self) -> [&Tensor; 7] {
        [
            &self.actor,
            &self.critic,
            &self.critic_target,
            &self.actor_opt.m,
            &self.actor_opt.v,
            &self.critic_opt.m,
            &self.critic_opt.v,
        ]
    }

    /// Everything needed to build this learner again, as plain values on the host.
    pub(crate) fn to_state(&self) -> SacState {
        SacState {
            config: self.config.clone(),
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            updates: self.updates,
            log_alpha: self.log_alpha,
            alpha_opt: self.alpha_opt,
            actor_opt_step: self.actor_opt.step,
            critic_opt_step: self.critic_opt.step,
            rng: self.rng.clone(),
            tensors: self.flat_tensors().map(to_host),
        }
    }

    /// The learner [`Sac::to_state`] described, on the device its configuration names. It
    /// continues exactly where that one stopped.
    pub(crate) fn from_state(state: SacState) -> Result<Self, StateError> {
        let mut agent = Self::new(state.obs_dim, state.action_dim, &state.config, 0)
            .map_err(StateError::Invalid)?;
        let device = agent.device;
        for (t, values) in agent.flat_tensors().into_iter().zip(&state.tensors) {
            if t.numel() != values.len() {
                return Err(StateError::Size {
                    got: values.len(),
                    want: t.numel(),
                });
            }
            // In place: the layer views in `nets` must stay valid.
            tch::no_grad(|| {
                t.shallow_clone()
                    .copy_(&Tensor::from_slice(values).to_device(device))
            });
        }
        agent.updates = state.updates;
        agent.log_alpha = state.log_alpha;
        agent.alpha_opt = state.alpha_opt;
        agent.actor_opt.step = state.actor_opt_step;
        agent.critic_opt.step = state.critic_opt_step;
        agent.rng = state.rng;
        Ok(agent)
    }
}
