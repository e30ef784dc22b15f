use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

use crate::adam::{Adam, ScalarAdam};
use crate::flat::{FlatMlp, flat};
use crate::shard::{Head, Nets, Shard, Workspace, actor_shard, critic_shard, rows};
use crate::worker::{THREADS, Worker, on_halves};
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
    pub(crate) actor_net: FlatMlp,
    pub(crate) critic_net: FlatMlp,
    /// The flat parameter tensors. They are only ever changed in place, since `nets` holds views
    /// into them.
    pub(crate) actor: Tensor,
    pub(crate) critic: Tensor,
    pub(crate) critic_target: Tensor,
    /// The flat gradients of the last update, in the parameters' layout.
    pub(crate) actor_grad: Tensor,
    pub(crate) critic_grad: Tensor,
    /// Views of the parameters and of the gradients above.
    pub(crate) nets: Nets,
    /// The second shard's gradient buffers and views, made when two threads first update.
    spare: Option<Spare>,
    /// Buffers for each shard's passes, for the last batch split seen.
    work: Vec<Workspace>,
    /// The thread the second shard runs on, when [`crate::set_threads`] allows two.
    worker: Option<Worker>,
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

/// Gradient buffers for the second shard, added into the first's after each phase.
#[derive(Debug)]
struct Spare {
    actor_grad: Tensor,
    critic_grad: Tensor,
    nets: Nets,
}

/// The twin critics.
const CRITICS: i64 = 2;

/// Views of `actor`, `critic` and `target`, with gradients in `actor_grad` and `critic_grad`.
fn nets(
    actor_net: &FlatMlp,
    critic_net: &FlatMlp,
    params: [&Tensor; 3],
    grads: [&Tensor; 2],
    obs_dim: usize,
    action_dim: usize,
) -> Nets {
    let [actor, critic, target] = params;
    let [actor_grad, critic_grad] = grads;
    let members = |t: &Tensor| [0, 1].map(|m| critic_net.net(t, Some(m)));
    let critic = members(critic);
    Nets {
        actor: actor_net.net(actor, None),
        actor_grad: actor_net.net(actor_grad, None),
        critic_action_rows_t: [0, 1].map(|m| {
            critic[m].w[0]
                .narrow(0, obs_dim as i64, action_dim as i64)
                .tr()
        }),
        critic,
        critic_grad: members(critic_grad),
        target: members(target),
    }
}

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
        let critic_net = FlatMlp::new(&widths(obs_dim + action_dim, 1), Some(CRITICS));
        let actor = flat(&actor_net.init(&mut rng), device);
        let critic_init = critic_net.init(&mut rng);
        let critic = flat(&critic_init, device);
        let critic_target = flat(&critic_init, device);
        let (actor_grad, critic_grad) = (actor.zeros_like(), critic.zeros_like());
        let nets = nets(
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
            spare: None,
            work: Vec::new(),
            worker: None,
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

    /// The policy head's constants.
    pub(crate) fn head(&self) -> Head {
        Head {
            action_dim: self.action_dim as i64,
            log_std_min: self.config.log_std_min,
            log_std_max: self.config.log_std_max,
        }
    }

    /// Buffers for a shard of `rows` rows.
    pub(crate) fn new_workspace(&self, rows: i64) -> Workspace {
        Workspace::new(
            rows,
            self.actor_net.sizes(),
            self.critic_net.sizes(),
            self.device,
        )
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
    /// The gradients are hand-written passes on preallocated buffers (`crate::passes`), checked
    /// against autograd in the tests. With two threads ([`crate::set_threads`]) the batch is
    /// split into two halves, one per thread, whose gradients are summed (`crate::shard`); the
    /// numbers then differ from one thread's in the last bits (the sums group differently).
    /// They repeated from run to run in every check but one, a CI run under heavy load whose
    /// losses differed in the seventh digit: for runs that must repeat bit for bit, use one
    /// thread.
    ///
    /// A NaN or infinite loss is an error naming the loss and the update number. The step
    /// stops there (a NaN critic loss before any weight changes, a NaN actor loss after the
    /// critic's step), so the caller should stop and fall back on its last checkpoint, as `vts
    /// train` does.
    pub fn update(&mut self, batch: &Batch) -> Result<UpdateStats, SacError> {
        let threads = THREADS.load(std::sync::atomic::Ordering::Relaxed);
        self.update_on(batch, threads)
    }

    /// [`Sac::update`] on `threads` threads.
    pub(crate) fn update_on(
        &mut self,
        batch: &Batch,
        threads: usize,
    ) -> Result<UpdateStats, SacError> {
        let b = batch.obs.size()[0];
        let alpha = self.alpha();
        let (eps_next, eps_now) = (self.noise(b as usize), self.noise(b as usize));
        let update = self.updates + 1;
        let bounds = if threads >= 2 && b >= 2 {
            vec![(0, b / 2), (b / 2, b - b / 2)]
        } else {
            vec![(0, b)]
        };
        self.prepare(&bounds, threads);
        let _no_grad = tch::no_grad_guard();

        let shards: Vec<Shard> = bounds
            .iter()
            .enumerate()
            .map(|(i, &(start, len))| {
                let nets = match (i, &self.spare) {
                    (0, _) => &self.nets,
                    (_, Some(spare)) => &spare.nets,
                    (_, None) => unreachable!("prepare made the spare buffers"),
                };
                Shard::new(
                    nets,
                    &self.work[i],
                    rows(batch, start, len),
                    [&eps_next, &eps_now].map(|e| e.narrow(0, start, len)),
                    self.head(),
                    alpha,
                    1.0 / b as f64,
                )
            })
            .collect();

        // Target and critic step.
        let (shards, losses): (Vec<Shard>, Vec<Tensor>) =
            self.on_shards(critic_shard, shards).into_iter().unzip();
        let critic_loss = finite("critic loss", update, &sum(losses))?;
        if let Some(spare) = self.spare.as_ref().filter(|_| shards.len() > 1) {
            self.elementwise(add_job, &self.critic_grad, &spare.critic_grad, 1.0);
        }
        self.critic_opt
            .step(&mut self.critic, &self.critic_grad, self.worker.as_ref());

        // Actor step, through the updated critics.
        let (losses, logps): (Vec<Tensor>, Vec<Tensor>) =
            self.on_shards(actor_shard, shards).into_iter().unzip();
        let actor_loss = finite("actor loss", update, &sum(losses))?;
        if let Some(spare) = self.spare.as_ref().filter(|_| logps.len() > 1) {
            self.elementwise(add_job, &self.actor_grad, &spare.actor_grad, 1.0);
        }
        self.actor_opt
            .step(&mut self.actor, &self.actor_grad, self.worker.as_ref());

        // Temperature step: d/d(log alpha) of -log_alpha * (log pi + eta) is -(mean log pi + eta).
        let logp = Tensor::cat(&logps, 0);
        let mean_logp = finite("log-probability", update, &logp.mean(Kind::Float))?;
        if let Entropy::Auto { lr, .. } = self.config.entropy {
            let grad = -(mean_logp + self.target_entropy());
            let c = &self.config;
            self.log_alpha +=
                self.alpha_opt
                    .delta(grad, lr, c.adam_beta1, c.adam_beta2, c.adam_eps);
        }

        // Polyak update of the target critics: target += tau * (critic - target).
        self.elementwise(lerp_job, &self.critic_target, &self.critic, self.config.tau);
        self.updates = update;
        Ok(UpdateStats {
            critic_loss,
            actor_loss,
            alpha,
            log_prob: mean_logp,
        })
    }

    /// Makes the buffers and the worker thread for shards of `bounds` on `threads` threads.
    fn prepare(&mut self, bounds: &[(i64, i64)], threads: usize) {
        let fits = self.work.len() == bounds.len()
            && self
                .work
                .iter()
                .zip(bounds)
                .all(|(w, &(_, len))| w.rows() == len);
        if !fits {
            self.work = bounds
                .iter()
                .map(|&(_, len)| self.new_workspace(len))
                .collect();
        }
        if bounds.len() < 2 {
            self.worker = None;
            return;
        }
        if self.spare.is_none() {
            let (actor_grad, critic_grad) = (self.actor.zeros_like(), self.critic.zeros_like());
            let nets = nets(
                &self.actor_net,
                &self.critic_net,
                [&self.actor, &self.critic, &self.critic_target],
                [&actor_grad, &critic_grad],
                self.obs_dim,
                self.action_dim,
            );
            self.spare = Some(Spare {
                actor_grad,
                critic_grad,
                nets,
            });
        }
        if self.worker.as_ref().is_none_or(|w| w.threads() != threads) {
            self.worker = Some(Worker::start(threads));
        }
    }

    /// `f((a, b, x))`, an in-place elementwise change of the flat tensor `a` from `b`, split in
    /// halves between this thread and the worker when there is one (no bit changes).
    fn elementwise(&self, f: fn((Tensor, Tensor, f64)), a: &Tensor, b: &Tensor, x: f64) {
        let part = |start, len| (a.narrow(0, start, len), b.narrow(0, start, len), x);
        on_halves(self.worker.as_ref(), a.numel() as i64, part, f);
    }

    /// Runs `f` on each shard: the second on the worker thread.
    fn on_shards<T, R>(&self, f: fn(T) -> R, jobs: Vec<T>) -> Vec<R>
    where
        T: Send + 'static,
        R: Send + 'static,
    {
        match (&self.worker, <[T; 2]>::try_from(jobs)) {
            (Some(worker), Ok([a, b])) => {
                let (a, b) = worker.join(f, a, b);
                vec![a, b]
            }
            (_, Ok(two)) => two.into_iter().map(f).collect(),
            (_, Err(jobs)) => jobs.into_iter().map(f).collect(),
        }
    }
}

/// `a += b`.
fn add_job((mut a, b, _): (Tensor, Tensor, f64)) {
    let _ = a.g_add_(&b);
}

/// `a += weight * (b - a)`.
fn lerp_job((mut a, b, weight): (Tensor, Tensor, f64)) {
    let _ = a.lerp_(&b, weight);
}

/// The sum of the shards' scalar losses.
fn sum(parts: Vec<Tensor>) -> Tensor {
    parts
        .into_iter()
        .reduce(|a, b| a + b)
        .expect("at least one shard")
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
    use crate::passes::Pass;
    use crate::shard::{
        LN_2, LOG_SQRT_2PI, actor_shard, sample, shard_critic_gradient, shard_target, td_target,
    };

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

    /// The production sample (hand-written passes) on `obs` with noise `eps`: actions and
    /// log-probabilities.
    fn sample_values(agent: &Sac, obs: &Tensor, eps: &Tensor) -> (Vec<f64>, Vec<f64>) {
        let mut pass = Pass::new(agent.actor_net.sizes(), obs.size()[0], tch::Device::Cpu);
        let pi = tch::no_grad(|| sample(&agent.nets.actor, agent.head(), obs, eps, &mut pass));
        (values(&pi.action), values(&pi.log_prob))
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
        let (a, logp) = sample_values(&agent, &obs, &eps);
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
        let zero = Tensor::zeros([1, 1], (Kind::Float, tch::Device::Cpu));
        let (mean, log_std) = tch::no_grad(|| reference::gaussian(&agent, &agent.actor, &zero));
        let (m, s) = (values(&mean)[0], values(&log_std)[0].exp());
        let u = 15.0;
        let eps = Tensor::from_slice(&[((u - m) / s) as f32]).view([1, 1]);
        let (_, logp) = sample_values(&agent, &zero, &eps);
        let e = (u - m) / s;
        let exact =
            -0.5 * e * e - s.ln() - LOG_SQRT_2PI - 2.0 * (LN_2 - u - (-2.0 * u).exp().ln_1p());
        let got = logp[0];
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
            let want = values(&tch::no_grad(|| {
                reference::gaussian(&agent, &agent.actor, &x).0.tanh()
            }));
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

    /// `got` equals `want` to within `tol` of the largest `|want|`.
    fn assert_close(what: &str, got: &Tensor, want: &Tensor, tol: f64) {
        let (g, w) = (values(got), values(want));
        assert_eq!(g.len(), w.len(), "{what}: lengths");
        let scale = w.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-6);
        let worst = g
            .iter()
            .zip(&w)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= tol * scale,
            "{what}: worst difference {worst:e} against a scale of {scale:e}"
        );
    }

    /// Runs the hand-written target, critic gradient and actor gradient on one batch and checks
    /// each against autograd (`reference`), from the same parameters and noise.
    fn check_gradients_against_autograd(agent: &Sac, batch: &Batch, eps_scale: f64) {
        let b = batch.obs.size()[0];
        let alpha = 0.37;
        let mut rng = Pcg64::seed_from_u64(99);
        let mut noise = || {
            let v: Vec<f32> = (0..b as usize * agent.action_dim)
                .map(|_| {
                    let e: f32 = StandardNormal.sample(&mut rng);
                    eps_scale as f32 * e
                })
                .collect();
            Tensor::from_slice(&v).view([b, agent.action_dim as i64])
        };
        let (eps_next, eps_now) = (noise(), noise());
        let work = agent.new_workspace(b);
        let _g = tch::no_grad_guard();
        let mut shard = Shard::new(
            &agent.nets,
            &work,
            rows(batch, 0, b),
            [eps_next.shallow_clone(), eps_now.shallow_clone()],
            agent.head(),
            alpha,
            1.0 / b as f64,
        );
        let y = shard_target(&mut shard);
        // Everything to 1e-3 of its scale: float rounding is some 1e-6 and a wrong term (the
        // Jacobian's factor, the clamp mask, the tie split, each tried) 7e-2 to 1; one run saw
        // the target off by 1e-4, never again, so the margin is wide.
        assert_close(
            "TD target",
            &y,
            &reference::td_target(agent, batch, &eps_next, alpha),
            1e-3,
        );
        let loss = shard_critic_gradient(&mut shard, &y);
        let (ref_loss, ref_grad) = reference::critic_gradient(agent, batch, &y);
        assert_close("critic loss", &loss, &ref_loss, 1e-3);
        assert_close("critic gradient", &agent.critic_grad, &ref_grad, 1e-3);

        let (loss, logp) = actor_shard(shard);
        let (ref_loss, ref_logp, ref_grad) =
            reference::actor_gradient(agent, &batch.obs, &eps_now, alpha);
        assert_close("actor loss", &loss, &ref_loss, 1e-3);
        assert_close("log-probabilities", &logp, &ref_logp, 1e-3);
        assert_close("actor gradient", &agent.actor_grad, &ref_grad, 1e-3);
    }

    #[test]
    fn hand_written_gradients_match_autograd() {
        // Paper-like depth at a small width, three hidden layers to exercise the chain.
        let cfg = SacConfig {
            hidden: vec![32, 24, 16],
            ..small()
        };
        let agent = Sac::new(5, 3, &cfg, 11).unwrap();
        check_gradients_against_autograd(&agent, &batch_for(&agent, 16, 4), 1.0);
    }

    #[test]
    fn hand_written_gradients_match_autograd_at_the_clamp_and_in_saturation() {
        // A log-std range so narrow that many raw outputs (about 0.18 to 0.21 in the first
        // dimension, -0.34 to -0.30 in the second, at this seed) fall outside it on either side,
        // where the clamp passes no gradient, and noise large enough to drive tanh into
        // saturation.
        let (lo, hi) = (-0.32, 0.19);
        let cfg = SacConfig {
            log_std_min: lo,
            log_std_max: hi,
            ..small()
        };
        let agent = Sac::new(3, 2, &cfg, 5).unwrap();
        let batch = batch_for(&agent, 32, 6);
        let raw = tch::no_grad(|| {
            let out = agent
                .actor_net
                .forward(&agent.actor_net.views(&agent.actor), &batch.obs);
            values(&out.narrow(1, 2, 2))
        });
        let below = raw.iter().filter(|&&r| r < lo).count();
        let above = raw.iter().filter(|&&r| r > hi).count();
        assert!(
            below > 0 && above > 0 && below + above < raw.len(),
            "the case must hit both sides of the clamp and its inside: {below} below, {above} \
             above, of {}",
            raw.len()
        );
        check_gradients_against_autograd(&agent, &batch, 4.0);
    }

    #[test]
    fn tensor_operation_paths_match_autograd_too() {
        // The fused host loops stand aside (as on a GPU): the same checks through libtorch ops.
        crate::host::TENSOR_OPS_ONLY.with(|f| f.set(true));
        let cfg = SacConfig {
            hidden: vec![32, 24],
            ..small()
        };
        let agent = Sac::new(4, 2, &cfg, 13).unwrap();
        check_gradients_against_autograd(&agent, &batch_for(&agent, 12, 5), 1.0);
        crate::host::TENSOR_OPS_ONLY.with(|f| f.set(false));
    }

    #[test]
    fn two_threads_agree_with_one() {
        // Two shards (of 3 and 4 rows) on two threads: one thread's result up to the grouping of
        // the gradient sums.
        let run = |threads| {
            let mut agent = Sac::new(3, 2, &small(), 21).unwrap();
            let stats: Vec<UpdateStats> = (0..4)
                .map(|i| {
                    let batch = batch_for(&agent, 7, i);
                    agent.update_on(&batch, threads).unwrap()
                })
                .collect();
            (stats, values(&agent.actor), values(&agent.critic))
        };
        let (two, one) = (run(2), run(1));
        assert!(
            two.1 != one.1 || two.2 != one.2,
            "the two-thread split did not run"
        );
        for (a, b) in one.0.iter().zip(&two.0) {
            assert!((a.critic_loss - b.critic_loss).abs() < 1e-5 * a.critic_loss.abs().max(1.0));
            assert!((a.actor_loss - b.actor_loss).abs() < 1e-5 * a.actor_loss.abs().max(1.0));
            assert!((a.log_prob - b.log_prob).abs() < 1e-5 * a.log_prob.abs().max(1.0));
        }
        for (x, y) in [(&one.1, &two.1), (&one.2, &two.2)] {
            let worst = x
                .iter()
                .zip(y)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-5, "parameters differ by {worst:e}");
        }
        assert_ne!(one.1, values(&Sac::new(3, 2, &small(), 21).unwrap().actor));
    }

    #[test]
    fn hand_written_gradients_split_ties_between_critics_as_autograd() {
        // Identical critics tie everywhere: amin's gradient goes half to each.
        let agent = Sac::new(3, 2, &small(), 2).unwrap();
        let half = agent.critic_net.numel() / 2;
        tch::no_grad(|| {
            // Member 1 := member 0, layer by layer (the layout stacks members per layer).
            for (dst, src) in agent.nets.critic[1].w.iter().zip(&agent.nets.critic[0].w) {
                dst.shallow_clone().copy_(src);
            }
            for (dst, src) in agent.nets.critic[1].b.iter().zip(&agent.nets.critic[0].b) {
                dst.shallow_clone().copy_(src);
            }
        });
        assert!(half > 0);
        let batch = batch_for(&agent, 8, 3);
        check_gradients_against_autograd(&agent, &batch, 1.0);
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

/// The autograd implementation the hand-written passes replaced, kept as their reference.
#[cfg(test)]
mod reference {
    use super::*;
    use crate::shard::{LN_2, LOG_SQRT_2PI};

    /// Mean and clamped log standard deviation of the pre-squash Gaussian.
    pub(super) fn gaussian(agent: &Sac, actor: &Tensor, obs: &Tensor) -> (Tensor, Tensor) {
        let net = &agent.actor_net;
        let out = net.forward(&net.views(actor), obs);
        let parts = out.split(agent.action_dim as i64, 1);
        let c = &agent.config;
        let log_std = parts[1].clamp(c.log_std_min, c.log_std_max);
        (parts[0].shallow_clone(), log_std)
    }

    fn sample(agent: &Sac, actor: &Tensor, obs: &Tensor, eps: &Tensor) -> (Tensor, Tensor) {
        let (mean, log_std) = gaussian(agent, actor, obs);
        let u = &mean + log_std.exp() * eps;
        let gauss =
            (eps.square() * -0.5 - &log_std - LOG_SQRT_2PI).sum_dim_intlist(1, false, Kind::Float);
        let log_det =
            (((&u * -2.0).softplus() + &u - LN_2) * -2.0).sum_dim_intlist(1, false, Kind::Float);
        (u.tanh(), gauss - log_det)
    }

    fn critics(agent: &Sac, params: &Tensor, obs: &Tensor, action: &Tensor) -> Tensor {
        let net = &agent.critic_net;
        net.forward(&net.views(params), &Tensor::cat(&[obs, action], 1))
            .squeeze_dim(-1)
    }

    fn leaf(t: &Tensor) -> Tensor {
        t.detach().copy().set_requires_grad(true)
    }

    pub(super) fn td_target(agent: &Sac, batch: &Batch, eps: &Tensor, alpha: f64) -> Tensor {
        tch::no_grad(|| {
            let (next_a, next_logp) = sample(agent, &agent.actor, &batch.next_obs, eps);
            let q_next = critics(agent, &agent.critic_target, &batch.next_obs, &next_a);
            crate::shard::td_target(batch, &q_next, &next_logp, alpha)
        })
    }

    pub(super) fn critic_gradient(agent: &Sac, batch: &Batch, y: &Tensor) -> (Tensor, Tensor) {
        tch::with_grad(|| {
            let params = leaf(&agent.critic);
            let q = critics(agent, &params, &batch.obs, &batch.action);
            let loss = (q - y.unsqueeze(0))
                .square()
                .mean_dim(1, false, Kind::Float)
                .sum(Kind::Float);
            loss.backward();
            (loss.detach(), params.grad())
        })
    }

    pub(super) fn actor_gradient(
        agent: &Sac,
        obs: &Tensor,
        eps: &Tensor,
        alpha: f64,
    ) -> (Tensor, Tensor, Tensor) {
        tch::with_grad(|| {
            let params = leaf(&agent.actor);
            let (a_pi, logp) = sample(agent, &params, obs, eps);
            let q_pi = critics(agent, &agent.critic.detach(), obs, &a_pi).amin(0, false);
            let loss = (&logp * alpha - q_pi).mean(Kind::Float);
            loss.backward();
            (loss.detach(), logp.detach(), params.grad())
        })
    }
}
