use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

use crate::adam::{Adam, ScalarAdam};
use crate::flat::{FlatMlp, leaf};
use crate::{Batch, Entropy, SacConfig, SacError};

/// The losses and temperature of one gradient step, for logging.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct UpdateStats {
    /// The sum of both critics' mean squared TD errors.
    pub critic_loss: f64,
    /// The actor's loss, `mean(alpha * log pi - min Q)`.
    pub actor_loss: f64,
    /// The temperature alpha used in this step.
    pub alpha: f64,
    /// The mean log-probability of the policy's actions, in nats (minus the entropy estimate).
    pub log_prob: f64,
}

/// A Soft Actor-Critic learner (Haarnoja et al., 2018): a tanh-squashed Gaussian actor, twin
/// critics with targets, and a learned temperature.
///
/// Every action dimension, the duration included, is squashed by tanh into `[-1, 1]`; the caller
/// maps that onto the environment's ranges.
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
    pub(crate) config: SacConfig,
    pub(crate) obs_dim: usize,
    pub(crate) action_dim: usize,
    pub(crate) device: tch::Device,
    actor_net: FlatMlp,
    critic_net: FlatMlp,
    pub(crate) actor: Tensor,
    pub(crate) critic: Tensor,
    pub(crate) critic_target: Tensor,
    pub(crate) actor_opt: Adam,
    pub(crate) critic_opt: Adam,
    pub(crate) log_alpha: f64,
    pub(crate) alpha_opt: ScalarAdam,
    pub(crate) updates: u64,
    /// Drives the policy's Gaussian noise, in training and in stochastic actions.
    pub(crate) rng: Pcg64,
    /// A host copy of the actor's parameters and the update count it was taken at, for acting.
    pub(crate) host_actor: Option<(u64, Vec<f32>)>,
}

const LOG_SQRT_2PI: f64 = 0.918_938_533_204_672_7;
const LN_2: f64 = std::f64::consts::LN_2;

impl Sac {
    /// A new learner for observations of `obs_dim` and actions of `action_dim`, its initial
    /// weights and noise drawn from `seed` alone.
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        config: &SacConfig,
        seed: u64,
    ) -> Result<Self, SacError> {
        config.validate()?;
        if obs_dim == 0 || action_dim == 0 {
            return Err(SacError::Config(format!(
                "obs_dim and action_dim must be >= 1, got {obs_dim} and {action_dim}"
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
        let critic_net = FlatMlp::new(&widths(obs_dim + action_dim, 1), Some(2));
        let actor = leaf(&actor_net.init(&mut rng), device);
        let critic_init = critic_net.init(&mut rng);
        let critic = leaf(&critic_init, device);
        let critic_target = Tensor::from_slice(&critic_init).to_device(device);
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
            config: config.clone(),
            obs_dim,
            action_dim,
            device,
            actor_net,
            critic_net,
            actor,
            critic,
            critic_target,
            log_alpha,
            alpha_opt: ScalarAdam::new(),
            updates: 0,
            rng,
            host_actor: None,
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

    /// The current temperature alpha.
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

    /// The number of parameters of the actor and of both critics together.
    pub fn parameter_counts(&self) -> (i64, i64) {
        (self.actor_net.numel(), self.critic_net.numel())
    }

    fn noise(&mut self, rows: usize) -> Tensor {
        let n = rows * self.action_dim;
        let v: Vec<f32> = (0..n)
            .map(|_| StandardNormal.sample(&mut self.rng))
            .collect();
        Tensor::from_slice(&v)
            .view([rows as i64, self.action_dim as i64])
            .to_device(self.device)
    }

    /// Mean and clamped log standard deviation of the pre-squash Gaussian.
    fn gaussian(&self, actor: &Tensor, obs: &Tensor) -> (Tensor, Tensor) {
        let out = self.actor_net.forward(&self.actor_net.views(actor), obs);
        let parts = out.split(self.action_dim as i64, 1);
        let log_std = parts[1].clamp(self.config.log_std_min, self.config.log_std_max);
        (parts[0].shallow_clone(), log_std)
    }

    /// A reparameterised sample `a = tanh(mean + std * eps)` and its exact log-probability under
    /// the squashed Gaussian, summed over dimensions: `[B, A]` and `[B]`.
    fn sample(&self, actor: &Tensor, obs: &Tensor, eps: &Tensor) -> (Tensor, Tensor) {
        let (mean, log_std) = self.gaussian(actor, obs);
        let u = &mean + log_std.exp() * eps;
        // log N(u; mean, std) with (u - mean) / std = eps.
        let gauss =
            (eps.square() * -0.5 - &log_std - LOG_SQRT_2PI).sum_dim_intlist(1, false, Kind::Float);
        // Change of variables through tanh: log |d tanh(u) / du| = log(1 - tanh(u)^2), written as
        // 2 (ln 2 - u - softplus(-2u)) so it stays exact where tanh(u) rounds to +-1.
        let log_det =
            (((&u * -2.0).softplus() + &u - LN_2) * -2.0).sum_dim_intlist(1, false, Kind::Float);
        (u.tanh(), gauss - log_det)
    }

    /// The policy's action for one observation, each dimension in `[-1, 1]`: `tanh(mean)` when
    /// `deterministic` (evaluation), a sample otherwise.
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
            self.host_actor = Some((self.updates, crate::flat::to_host(&self.actor)));
        }
        let params = &self.host_actor.as_ref().expect("just filled").1;
        let out = self.actor_net.forward_host(params, obs);
        let (mean, log_std) = out.split_at(self.action_dim);
        let (lo, hi) = (
            self.config.log_std_min as f32,
            self.config.log_std_max as f32,
        );
        mean.iter()
            .zip(log_std)
            .map(|(&m, &ls)| {
                if deterministic {
                    m.tanh()
                } else {
                    let eps: f32 = StandardNormal.sample(&mut self.rng);
                    (m + ls.clamp(lo, hi).exp() * eps).tanh()
                }
            })
            .collect()
    }

    /// One gradient step of SAC on `batch`, in CleanRL's order: target under no_grad, twin-Q
    /// minimum, critic step, actor step, temperature step, Polyak update.
    ///
    /// A NaN or infinite loss is an error naming the loss and the update number. The step
    /// stops there (a NaN critic loss before any weight changes, a NaN actor loss after the
    /// critic's step), so the caller should stop and fall back on its last checkpoint, as `vts
    /// train` does.
    pub fn update(&mut self, batch: &Batch) -> Result<UpdateStats, SacError> {
        let b = batch.obs.size()[0] as usize;
        let alpha = self.alpha();
        let (eps_next, eps_now) = (self.noise(b), self.noise(b));
        let update = self.updates + 1;

        // Target: y = r + discount * (1 - terminated) * (min Q'(s', a') - alpha log pi(a'|s')).
        let y = tch::no_grad(|| {
            let (next_a, next_logp) = self.sample(&self.actor, &batch.next_obs, &eps_next);
            let q_next = self.critic_net.forward(
                &self.critic_net.views(&self.critic_target),
                &Tensor::cat(&[&batch.next_obs, &next_a], 1),
            );
            td_target(batch, &q_next.squeeze_dim(-1), &next_logp, alpha)
        });

        // Critic step: the sum of both critics' mean squared errors.
        let q = self
            .critic_net
            .forward(
                &self.critic_net.views(&self.critic),
                &Tensor::cat(&[&batch.obs, &batch.action], 1),
            )
            .squeeze_dim(-1);
        let critic_loss = (q - y.unsqueeze(0))
            .square()
            .mean_dim(1, false, Kind::Float)
            .sum(Kind::Float);
        let critic_loss_value = finite("critic loss", update, &critic_loss)?;
        critic_loss.backward();
        self.critic_opt.step(&mut self.critic);

        // Actor step: the critics' weights are detached, so no gradient flows into them.
        let (a_pi, logp) = self.sample(&self.actor, &batch.obs, &eps_now);
        let q_pi = self
            .critic_net
            .forward(
                &self.critic_net.views(&self.critic.detach()),
                &Tensor::cat(&[&batch.obs, &a_pi], 1),
            )
            .amin(0, false)
            .squeeze_dim(-1);
        let actor_loss = (&logp * alpha - q_pi).mean(Kind::Float);
        let actor_loss_value = finite("actor loss", update, &actor_loss)?;
        actor_loss.backward();
        self.actor_opt.step(&mut self.actor);

        // Temperature step: d/d(log alpha) of -log_alpha * (log pi + eta) is -(mean log pi + eta).
        let mean_logp = finite("log-probability", update, &logp.detach().mean(Kind::Float))?;
        if let Entropy::Auto { lr, .. } = self.config.entropy {
            let grad = -(mean_logp + self.target_entropy());
            let c = &self.config;
            self.log_alpha +=
                self.alpha_opt
                    .delta(grad, lr, c.adam_beta1, c.adam_beta2, c.adam_eps);
        }

        // Polyak update of the target critics: target += tau * (critic - target).
        tch::no_grad(|| {
            let _ = self.critic_target.lerp_(&self.critic, self.config.tau);
        });
        self.updates = update;
        Ok(UpdateStats {
            critic_loss: critic_loss_value,
            actor_loss: actor_loss_value,
            alpha,
            log_prob: mean_logp,
        })
    }
}

/// The clipped double-Q target `r + discount * mask * (min_k Q'_k - alpha * log pi)`, from the
/// target critics' values `q_next` (`[2, B]`) and the next actions' log-probabilities (`[B]`).
pub(crate) fn td_target(batch: &Batch, q_next: &Tensor, next_logp: &Tensor, alpha: f64) -> Tensor {
    let min_q = q_next.amin(0, false);
    &batch.reward + &batch.discount * &batch.mask * (min_q - next_logp * alpha)
}

fn finite(loss: &'static str, update: u64, t: &Tensor) -> Result<f64, SacError> {
    let v = f64::try_from(t).expect("a scalar tensor converts to f64");
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SacError::NonFinite {
            loss,
            update,
            value: v,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> SacConfig {
        SacConfig {
            hidden: vec![16, 16],
            batch_size: 4,
            ..SacConfig::default()
        }
    }

    fn values(t: &Tensor) -> Vec<f64> {
        Vec::<f64>::try_from(&t.to_kind(Kind::Double).contiguous().view(-1)).unwrap()
    }

    #[test]
    fn log_prob_matches_a_numerical_density() {
        // One action dimension: walk eps over a fine grid, map it through the actor to a, and
        // compare exp(log pi(a)) * da/deps, with da/deps by finite differences, against the
        // standard normal density of eps. A wrong Jacobian term fails this by a wide margin.
        let agent = Sac::new(2, 1, &small(), 3).unwrap();
        let obs = Tensor::from_slice(&[0.3f32, -0.7])
            .view([1, 2])
            .repeat([4001, 1]);
        let grid: Vec<f32> = (0..4001).map(|i| -4.0 + 8.0 * i as f32 / 4000.0).collect();
        let eps = Tensor::from_slice(&grid)
            .view([4001, 1])
            .to_kind(Kind::Float);
        let (a, logp) = tch::no_grad(|| agent.sample(&agent.actor, &obs, &eps));
        let (a, logp) = (values(&a), values(&logp));
        let mut mass = 0.0;
        for i in 1..4000 {
            let da = (a[i + 1] - a[i - 1]) / (grid[i + 1] - grid[i - 1]) as f64;
            let e = grid[i] as f64;
            let std_normal = (-0.5 * e * e).exp() / (2.0 * std::f64::consts::PI).sqrt();
            let density = logp[i].exp() * da;
            assert!(
                (density - std_normal).abs() < 2e-3 * std_normal.max(1e-3),
                "eps {e}: {density} vs {std_normal}"
            );
            mass += logp[i].exp() * (a[i + 1] - a[i - 1]) / 2.0;
        }
        // The squashed density integrates to one over [-1, 1] (the grid covers +-4 sigma).
        assert!((mass - 1.0).abs() < 1e-3, "mass {mass}");
    }

    #[test]
    fn log_prob_is_exact_where_tanh_saturates() {
        // At |u| ~ 15, 1 - tanh(u)^2 rounds to 0 in f32: the naive log(1 - a^2) is -inf, the
        // softplus form stays finite and close to the exact 2 (ln 2 - |u| - ln(1 + e^{-2|u|})).
        let agent = Sac::new(1, 1, &small(), 0).unwrap();
        let (mean, log_std) = tch::no_grad(|| {
            agent.gaussian(
                &agent.actor,
                &Tensor::zeros([1, 1], (Kind::Float, tch::Device::Cpu)),
            )
        });
        let (m, s) = (values(&mean)[0], values(&log_std)[0].exp());
        let u = 15.0;
        let eps = Tensor::from_slice(&[((u - m) / s) as f32]).view([1, 1]);
        let (_, logp) = tch::no_grad(|| {
            agent.sample(
                &agent.actor,
                &Tensor::zeros([1, 1], (Kind::Float, tch::Device::Cpu)),
                &eps,
            )
        });
        let e = (u - m) / s;
        let exact =
            -0.5 * e * e - s.ln() - LOG_SQRT_2PI - 2.0 * (LN_2 - u - (-2.0 * u).exp().ln_1p());
        let got = values(&logp)[0];
        assert!(got.is_finite());
        assert!(
            (got - exact).abs() < 1e-3 * exact.abs().max(1.0),
            "{got} vs {exact}"
        );
    }

    #[test]
    fn acting_on_the_host_matches_the_tensor_forward_pass() {
        let mut agent = Sac::new(3, 2, &small(), 8).unwrap();
        let batch = batch_for(&agent, 4, 1);
        agent.update(&batch).unwrap();
        for obs in [[0.1f32, -0.4, 0.9], [1.0, 2.0, -3.0]] {
            let x = Tensor::from_slice(&obs).view([1, 3]);
            let want = values(&tch::no_grad(|| agent.gaussian(&agent.actor, &x).0.tanh()));
            let got = agent.act(&obs, true);
            for (g, w) in got.iter().zip(&want) {
                assert!((*g as f64 - w).abs() < 1e-5, "{got:?} vs {want:?}");
            }
        }
        // The host copy follows updates.
        let before = agent.act(&[0.1, -0.4, 0.9], true);
        agent.update(&batch).unwrap();
        assert_ne!(before, agent.act(&[0.1, -0.4, 0.9], true));
    }

    #[test]
    fn target_masks_only_terminal_transitions() {
        let batch = Batch {
            obs: Tensor::zeros([3, 1], (Kind::Float, tch::Device::Cpu)),
            action: Tensor::zeros([3, 1], (Kind::Float, tch::Device::Cpu)),
            reward: Tensor::from_slice(&[1.0f32, 2.0, -1.0]),
            next_obs: Tensor::zeros([3, 1], (Kind::Float, tch::Device::Cpu)),
            mask: Tensor::from_slice(&[1.0f32, 0.0, 1.0]),
            discount: Tensor::from_slice(&[0.99f32, 0.99, 0.5]),
        };
        // Two critics; the target takes the smaller of each pair.
        let q_next = Tensor::from_slice(&[10.0f32, 4.0, 3.0, 8.0, 5.0, 6.0]).view([2, 3]);
        let logp = Tensor::from_slice(&[-1.0f32, 2.0, 0.5]);
        let y = values(&td_target(&batch, &q_next, &logp, 0.2));
        let want = [1.0 + 0.99 * (8.0 + 0.2), 2.0, -1.0 + 0.5 * (3.0 - 0.1)];
        for (g, w) in y.iter().zip(want) {
            assert!((g - w).abs() < 1e-5, "{y:?} vs {want:?}");
        }
    }

    fn batch_for(agent: &Sac, n: usize, seed: u64) -> Batch {
        let mut buf = crate::ReplayBuffer::new(agent.obs_dim, agent.action_dim, 64);
        let mut rng = Pcg64::seed_from_u64(seed);
        for i in 0..32 {
            let x = i as f32 / 32.0;
            let obs = vec![x; agent.obs_dim];
            let a = vec![0.5 - x; agent.action_dim];
            buf.push(&vts_core::Transition {
                obs: &obs,
                action: &a,
                reward: x,
                next_obs: &obs,
                terminated: i % 7 == 0,
                truncated: false,
                discount: 0.99,
            });
        }
        buf.sample(n, &mut rng, tch::Device::Cpu)
    }

    #[test]
    fn polyak_moves_targets_by_tau() {
        let mut agent = Sac::new(3, 2, &small(), 1).unwrap();
        let before = values(&agent.critic_target);
        let batch = batch_for(&agent, 4, 2);
        agent.update(&batch).unwrap();
        let critic = values(&agent.critic);
        let after = values(&agent.critic_target);
        let tau = agent.config.tau;
        let mut moved = 0;
        for ((b, c), a) in before.iter().zip(&critic).zip(&after) {
            assert!((a - ((1.0 - tau) * b + tau * c)).abs() < 1e-6);
            moved += usize::from(a != b);
        }
        assert!(moved > 0, "the critic step changed nothing");
    }

    #[test]
    fn same_seed_same_updates_bit_for_bit() {
        let run = |seed| {
            let mut agent = Sac::new(3, 2, &small(), seed).unwrap();
            let batch = batch_for(&agent, 4, 9);
            let stats: Vec<_> = (0..5).map(|_| agent.update(&batch).unwrap()).collect();
            (stats, values(&agent.actor))
        };
        assert_eq!(run(4), run(4));
        assert_ne!(run(4).1, run(5).1);
    }

    #[test]
    fn non_finite_loss_names_the_loss_and_update() {
        let mut agent = Sac::new(3, 2, &small(), 1).unwrap();
        let mut batch = batch_for(&agent, 4, 2);
        batch.reward = Tensor::from_slice(&[f32::NAN, 0.0, 0.0, 0.0]);
        agent.update(&batch_for(&agent, 4, 3)).unwrap();
        let err = agent.update(&batch).unwrap_err().to_string();
        assert!(
            err.contains("critic loss") && err.contains("update 2"),
            "{err}"
        );
    }
}
