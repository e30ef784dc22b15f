//! One gradient step of SAC, [`Sac::update`], in CleanRL's order: the TD target under no_grad,
//! the critic step, the actor step, the temperature step and the Polyak update. The function
//! reads top to bottom; the arithmetic of each step follows it in the same order, down to the
//! gradients, which are written out (the networks' own passes are `crate::nn`'s).
//!
//! Every quantity of an update but the weight gradients is per row: the target, the critics'
//! errors, the minimum over the twin critics, the policy sample and its log-probability. So the
//! batch splits into row blocks (shards) that need each other only where the gradients are
//! summed: on two threads (`crate::executor`) each thread runs one shard through the critic step
//! ([`critic_phase`]), the gradients are added and Adam steps, then each runs its shard through
//! the actor step ([`actor_phase`]). A shard owns handles (shallow clones) to everything it
//! touches, so it can move to the worker thread; the losses are scaled by the whole batch's
//! size, so the shards' gradients add up to the whole batch's.

use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

use super::Sac;
use crate::executor::Executor;
use crate::nn::{AdamStep, FlatMlp, Net, Pass, backward, forward};
use crate::{Batch, Entropy, SacError};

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

impl Sac {
    /// One gradient step of SAC on `batch`, in CleanRL's order: target under no_grad, twin-Q
    /// minimum, critic step, actor step, temperature step, Polyak update.
    ///
    /// The gradients are hand-written passes on preallocated buffers, checked against autograd
    /// in the tests. With two threads ([`SacConfig::threads`](crate::SacConfig::threads)) the
    /// batch is split into two halves, one per thread, whose gradients are summed; the numbers
    /// then differ from one thread's in the last bits (the sums group differently). They
    /// repeated from run to run in every check but one, a CI run under heavy load whose losses
    /// differed in the seventh digit: for runs that must repeat bit for bit, use one thread.
    ///
    /// A NaN or infinite loss is an error naming the loss and the update number. The step
    /// stops there (a NaN critic loss before any weight changes, a NaN actor loss after the
    /// critic's step), so the caller should stop and fall back on its last checkpoint, as `vts
    /// train` does.
    pub fn update(&mut self, batch: &Batch) -> Result<UpdateStats, SacError> {
        let b = batch.obs.size()[0];
        let alpha = self.alpha();
        // The policy noise of the next actions (for the target) and of the actions now (for the
        // actor step), from the learner's generator.
        let (eps_next, eps_now) = (self.noise(b as usize), self.noise(b as usize));
        let update = self.updates + 1;
        let shards = self.shards(batch, [&eps_next, &eps_now], alpha);
        let _no_grad = tch::no_grad_guard();

        // TD target and critic step: y = r + discount * (1 - terminated) * (min_k Q'_k(s', a') -
        // alpha log pi(a' | s')) with a' ~ pi(s'), then the gradient of sum_k mean (Q_k(s, a) -
        // y)^2 and one Adam step of the critics.
        let (shards, losses): (Vec<Shard>, Vec<Tensor>) = self
            .exec
            .on_shards(critic_phase, shards)
            .into_iter()
            .unzip();
        let critic_loss = finite("critic loss", update, &sum(losses))?;
        if let Some(spare) = self.scratch.spare.as_ref().filter(|_| shards.len() > 1) {
            elementwise(&self.exec, add, &self.critic_grad, &spare.critic_grad, 1.0);
        }
        adam(
            &self.exec,
            self.critic_opt.step(&self.critic, &self.critic_grad),
        );

        // Actor step, through the updated critics: the gradient of mean(alpha log pi(a | s) -
        // min_k Q_k(s, a)) with a ~ pi(s), and one Adam step of the actor.
        let (losses, logps): (Vec<Tensor>, Vec<Tensor>) =
            self.exec.on_shards(actor_phase, shards).into_iter().unzip();
        let actor_loss = finite("actor loss", update, &sum(losses))?;
        if let Some(spare) = self.scratch.spare.as_ref().filter(|_| logps.len() > 1) {
            elementwise(&self.exec, add, &self.actor_grad, &spare.actor_grad, 1.0);
        }
        adam(
            &self.exec,
            self.actor_opt.step(&self.actor, &self.actor_grad),
        );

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
        let tau = self.config.tau;
        elementwise(&self.exec, lerp, &self.critic_target, &self.critic, tau);
        self.updates = update;
        Ok(UpdateStats {
            critic_loss,
            actor_loss,
            alpha,
            log_prob: mean_logp,
        })
    }
}

// The policy, which both the target and the actor step sample.

pub(super) const LOG_SQRT_2PI: f64 = 0.918_938_533_204_672_7;
pub(super) const LN_2: f64 = std::f64::consts::LN_2;

/// The policy head's constants: action length and the log-std clamp.
#[derive(Debug, Clone, Copy)]
pub(super) struct Head {
    pub(super) action_dim: i64,
    pub(super) log_std_min: f64,
    pub(super) log_std_max: f64,
}

/// A reparameterised policy sample and what its backward pass needs.
pub(super) struct PolicySample {
    /// `tanh(u)`, `[B, A]`.
    pub(super) action: Tensor,
    /// `log pi(action | obs)`, `[B]`.
    pub(super) log_prob: Tensor,
    /// The actor's log-std outputs before clamping, `[B, A]` (a view into the actor's pass).
    raw_log_std: Tensor,
    /// `exp(clamp(raw_log_std))`, `[B, A]`.
    std: Tensor,
}

/// A reparameterised sample `a = tanh(mean + std * eps)` from the actor on `obs`, and its
/// exact log-probability under the squashed Gaussian, summed over dimensions.
///
/// `raw_log_std` is a view into `pass`, valid until the actor's next forward pass.
pub(super) fn sample(
    actor: &Net,
    head: Head,
    obs: &Tensor,
    eps: &Tensor,
    pass: &mut Pass,
) -> PolicySample {
    forward(actor, obs, pass);
    let a_dim = head.action_dim;
    let mean = pass.out.narrow(1, 0, a_dim);
    let raw_log_std = pass.out.narrow(1, a_dim, a_dim);
    let log_std = raw_log_std.clamp(head.log_std_min, head.log_std_max);
    let std = log_std.exp();
    let u = &mean + &std * eps;
    // log N(u; mean, std) with (u - mean) / std = eps.
    let gauss =
        (eps.square() * -0.5 - &log_std - LOG_SQRT_2PI).sum_dim_intlist(1, false, Kind::Float);
    // Change of variables through tanh: log |d tanh(u) / du| = log(1 - tanh(u)^2), written as
    // 2 (ln 2 - u - softplus(-2u)) so it stays exact where tanh(u) rounds to +-1.
    let log_det =
        (((&u * -2.0).softplus() + &u - LN_2) * -2.0).sum_dim_intlist(1, false, Kind::Float);
    PolicySample {
        action: u.tanh(),
        log_prob: gauss - log_det,
        raw_log_std,
        std,
    }
}

/// Both critics (`nets`) on `work.critic_in`: `[2, B]`.
fn critics(nets: &[Net; 2], work: &mut Workspace) -> Tensor {
    let q = [0, 1].map(|m| {
        forward(&nets[m], &work.critic_in, &mut work.critic[m]);
        work.critic[m].out.squeeze_dim(-1)
    });
    Tensor::stack(&q, 0)
}

// TD target and critic step.

/// The critic phase of an update on one shard: target, then critic gradient. Returns the shard
/// (for the actor phase) and its share of the critic loss.
pub(super) fn critic_phase(mut s: Shard) -> (Shard, Tensor) {
    let y = target(&mut s);
    let loss = critic_gradient(&mut s, &y);
    (s, loss)
}

/// The target from a fresh policy sample on the next observations and the target critics, `[B]`.
pub(super) fn target(s: &mut Shard) -> Tensor {
    let next = sample(
        &s.nets.actor,
        s.head,
        &s.batch.next_obs,
        &s.eps_next,
        &mut s.work.actor,
    );
    let _ = Tensor::cat_out(&s.work.critic_in, &[&s.batch.next_obs, &next.action], 1);
    let q_next = critics(&s.nets.target, &mut s.work);
    td_target(&s.batch, &q_next, &next.log_prob, s.alpha)
}

/// The clipped double-Q target `r + discount * mask * (min_k Q'_k - alpha * log pi)`, from the
/// target critics' values `q_next` (`[2, B]`) and the next actions' log-probabilities (`[B]`).
/// The mask is `1 - terminated`: a time-limit cut (truncated) still bootstraps.
pub(super) fn td_target(batch: &Batch, q_next: &Tensor, next_logp: &Tensor, alpha: f64) -> Tensor {
    let min_q = q_next.amin(0, false);
    &batch.reward + &batch.discount * &batch.mask * (min_q - next_logp * alpha)
}

/// The critic step's gradient on the shard toward targets `y`, written into
/// `nets.critic_grad`; returns the shard's share of the loss (both critics' squared errors summed
/// over its rows, times `scale`).
pub(super) fn critic_gradient(s: &mut Shard, y: &Tensor) -> Tensor {
    let _ = Tensor::cat_out(&s.work.critic_in, &[&s.batch.obs, &s.batch.action], 1);
    let [l0, l1] = [0, 1].map(|m| {
        let (net, pass) = (&s.nets.critic[m], &mut s.work.critic[m]);
        forward(net, &s.work.critic_in, pass);
        let diff = pass.out.squeeze_dim(-1) - y;
        let sq = diff.square().sum(Kind::Float) * s.scale;
        // d loss / d q = 2 (q - y) / B.
        let d_out = (diff * (2.0 * s.scale)).unsqueeze(1);
        let _ = backward(
            net,
            &s.work.critic_in,
            pass,
            &d_out,
            Some(&s.nets.critic_grad[m]),
        );
        sq
    });
    l0 + l1
}

// Actor step.

/// The actor phase on one shard, with the critics as they are now: the actor loss's gradient
/// written into `nets.actor_grad`. Returns the shard's share of the actor loss (its rows' sum of
/// `alpha log pi - min_k Q_k`, times `scale`) and its log-probabilities (`[rows]`). The critics'
/// weights get no gradient.
pub(super) fn actor_phase(mut s: Shard) -> (Tensor, Tensor) {
    let obs = &s.batch.obs;
    let pi = sample(&s.nets.actor, s.head, obs, &s.eps_now, &mut s.work.actor);
    let _ = Tensor::cat_out(&s.work.critic_in, &[obs, &pi.action], 1);
    let q = critics(&s.nets.critic, &mut s.work);
    let q_min = q.amin(0, false);
    let (alpha, scale) = (s.alpha, s.scale);
    let loss = (&pi.log_prob * alpha - &q_min).sum(Kind::Float) * scale;

    // d loss / d q_k = -1/B for the smaller critic, split evenly on a tie (as autograd's amin).
    let on_min = q.eq_tensor(&q_min.unsqueeze(0)).to_kind(Kind::Float);
    let d_q = &on_min / on_min.sum_dim_intlist(0, true, Kind::Float) * -scale;
    let [d0, d1] = [0, 1].map(|m| {
        let d_out = d_q.get(m as i64).unsqueeze(1);
        let net = &s.nets.critic[m];
        let d_first = backward(net, &s.work.critic_in, &mut s.work.critic[m], &d_out, None);
        d_first.mm(&s.nets.critic_action_rows_t[m])
    });
    let d_action = d0 + d1;

    // Through a = tanh(u) and log pi: d a / d u = 1 - a^2, and d log pi / d u = 2 a (the
    // Jacobian term's derivative); u = mean + std eps, and log pi has -log std besides.
    let a = &pi.action;
    let d_u = d_action * (1.0 - a.square()) + a * (2.0 * alpha * scale);
    let d_log_std = &d_u * &s.eps_now * &pi.std - alpha * scale;
    // The clamp passes gradient where lo <= raw <= hi, as autograd's clamp.
    let (lo, hi) = (s.head.log_std_min, s.head.log_std_max);
    let inside = pi.raw_log_std.ge(lo).logical_and(&pi.raw_log_std.le(hi));
    let d_raw = d_log_std * inside;
    let d_out = Tensor::cat(&[&d_u, &d_raw], 1);
    let _ = backward(
        &s.nets.actor,
        obs,
        &mut s.work.actor,
        &d_out,
        Some(&s.nets.actor_grad),
    );
    (loss, pi.log_prob)
}

// The steps between the phases: losses, gradient sums, Adam, Polyak.

/// The sum of the shards' scalar losses.
fn sum(parts: Vec<Tensor>) -> Tensor {
    parts
        .into_iter()
        .reduce(|a, b| a + b)
        .expect("at least one shard")
}

/// The scalar `t`, or an error naming the loss when it is NaN or infinite.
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

/// Runs one Adam step, the fused loop split in halves between the threads (every element's
/// step is its own: the split changes no bit).
fn adam(exec: &Executor, step: AdamStep) {
    if step.splits() {
        exec.on_halves(
            step.len(),
            |start, len| step.part(start, len),
            AdamStep::run,
        );
    } else {
        step.run();
    }
}

/// `f((a, b, x))`, an in-place elementwise change of the flat tensor `a` from `b`, split in
/// halves between the threads when there are two (no bit changes).
fn elementwise(exec: &Executor, f: fn((Tensor, Tensor, f64)), a: &Tensor, b: &Tensor, x: f64) {
    let part = |start, len| (a.narrow(0, start, len), b.narrow(0, start, len), x);
    exec.on_halves(a.numel() as i64, part, f);
}

/// `a += b`.
fn add((mut a, b, _): (Tensor, Tensor, f64)) {
    let _ = a.g_add_(&b);
}

/// `a += weight * (b - a)`.
fn lerp((mut a, b, weight): (Tensor, Tensor, f64)) {
    let _ = a.lerp_(&b, weight);
}

// The buffers the phases work in, and the shards that carry them.

/// The layer views of every network, and of one set of gradient buffers.
#[derive(Debug)]
pub(super) struct Nets {
    pub(super) actor: Net,
    pub(super) actor_grad: Net,
    pub(super) critic: [Net; 2],
    pub(super) critic_grad: [Net; 2],
    pub(super) target: [Net; 2],
    /// Each critic's first-layer weights on the action inputs, transposed (`[hidden_0, A]`): the
    /// critics' gradient with respect to the action is the first layer's gradient times these.
    pub(super) critic_action_rows_t: [Tensor; 2],
}

impl Nets {
    /// Views of `actor`, `critic` and `target`, with gradients in `actor_grad` and `critic_grad`.
    pub(super) fn new(
        actor_net: &FlatMlp,
        critic_net: &FlatMlp,
        params: [&Tensor; 3],
        grads: [&Tensor; 2],
        obs_dim: usize,
        action_dim: usize,
    ) -> Self {
        let [actor, critic, target] = params;
        let [actor_grad, critic_grad] = grads;
        let members = |t: &Tensor| [0, 1].map(|m| critic_net.net(t, Some(m)));
        let critic = members(critic);
        Self {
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

    fn shallow_clone(&self) -> Self {
        Self {
            actor: self.actor.shallow_clone(),
            actor_grad: self.actor_grad.shallow_clone(),
            critic: self.critic.each_ref().map(Net::shallow_clone),
            critic_grad: self.critic_grad.each_ref().map(Net::shallow_clone),
            target: self.target.each_ref().map(Net::shallow_clone),
            critic_action_rows_t: self
                .critic_action_rows_t
                .each_ref()
                .map(Tensor::shallow_clone),
        }
    }
}

/// Preallocated buffers for one shard: the critics' input and one pass per network.
#[derive(Debug)]
pub(super) struct Workspace {
    critic_in: Tensor,
    actor: Pass,
    critic: [Pass; 2],
}

impl Workspace {
    /// Buffers for `rows` rows of the given actor and critic widths.
    pub(super) fn new(
        rows: i64,
        actor_sizes: &[usize],
        critic_sizes: &[usize],
        device: tch::Device,
    ) -> Self {
        Self {
            critic_in: Tensor::zeros([rows, critic_sizes[0] as i64], (Kind::Float, device)),
            actor: Pass::new(actor_sizes, rows, device),
            critic: [0, 1].map(|_| Pass::new(critic_sizes, rows, device)),
        }
    }

    fn rows(&self) -> i64 {
        self.actor.batch()
    }

    fn shallow_clone(&self) -> Self {
        Self {
            critic_in: self.critic_in.shallow_clone(),
            actor: self.actor.shallow_clone(),
            critic: self.critic.each_ref().map(Pass::shallow_clone),
        }
    }
}

/// Gradient buffers for the second shard, added into the first's after each phase.
#[derive(Debug)]
pub(super) struct Spare {
    actor_grad: Tensor,
    critic_grad: Tensor,
    nets: Nets,
}

/// The buffers of each shard, for the last split of a batch: made at the first update, and
/// again whenever the split changes.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    work: Vec<Workspace>,
    /// The second shard's gradients, made when a batch first splits in two.
    spare: Option<Spare>,
}

/// Everything one shard of an update needs, as handles it owns.
pub(super) struct Shard {
    /// The parameters, and the gradient buffers this shard writes.
    nets: Nets,
    work: Workspace,
    /// This shard's rows of the batch.
    batch: Batch,
    /// This shard's rows of the policy noise for the target and for the actor step.
    eps_next: Tensor,
    eps_now: Tensor,
    head: Head,
    alpha: f64,
    /// `1 / B` for the whole batch's `B` rows: the losses are means over the whole batch.
    scale: f64,
}

impl Shard {
    /// The shard of rows `[start, start + len)` of `batch` (of `B` rows) and of the noise `eps`,
    /// on the views `nets` and the buffers `work`.
    pub(super) fn new(
        nets: &Nets,
        work: &Workspace,
        (batch, start, len): (&Batch, i64, i64),
        eps: [&Tensor; 2],
        head: Head,
        alpha: f64,
    ) -> Self {
        let r = |t: &Tensor| t.narrow(0, start, len);
        let [eps_next, eps_now] = eps.map(r);
        Self {
            nets: nets.shallow_clone(),
            work: work.shallow_clone(),
            scale: 1.0 / batch.obs.size()[0] as f64,
            batch: Batch {
                obs: r(&batch.obs),
                action: r(&batch.action),
                reward: r(&batch.reward),
                next_obs: r(&batch.next_obs),
                mask: r(&batch.mask),
                discount: r(&batch.discount),
            },
            eps_next,
            eps_now,
            head,
            alpha,
        }
    }
}

impl Sac {
    /// The policy head's constants.
    pub(super) fn head(&self) -> Head {
        Head {
            action_dim: self.action_dim as i64,
            log_std_min: self.config.log_std_min,
            log_std_max: self.config.log_std_max,
        }
    }

    /// Buffers for a shard of `rows` rows.
    pub(super) fn new_workspace(&self, rows: i64) -> Workspace {
        Workspace::new(
            rows,
            self.actor_net.sizes(),
            self.critic_net.sizes(),
            self.device,
        )
    }

    /// `batch` and the noise `eps` split into shards as the executor runs them, with the
    /// buffers each needs (made when the split changes).
    fn shards(&mut self, batch: &Batch, eps: [&Tensor; 2], alpha: f64) -> Vec<Shard> {
        let bounds = self.exec.split(batch.obs.size()[0]);
        let fits = self.scratch.work.len() == bounds.len()
            && self
                .scratch
                .work
                .iter()
                .zip(&bounds)
                .all(|(w, &(_, len))| w.rows() == len);
        if !fits {
            self.scratch.work = bounds
                .iter()
                .map(|&(_, len)| self.new_workspace(len))
                .collect();
        }
        if bounds.len() > 1 && self.scratch.spare.is_none() {
            let (actor_grad, critic_grad) = (self.actor.zeros_like(), self.critic.zeros_like());
            let nets = Nets::new(
                &self.actor_net,
                &self.critic_net,
                [&self.actor, &self.critic, &self.critic_target],
                [&actor_grad, &critic_grad],
                self.obs_dim,
                self.action_dim,
            );
            self.scratch.spare = Some(Spare {
                actor_grad,
                critic_grad,
                nets,
            });
        }
        bounds
            .iter()
            .enumerate()
            .map(|(i, &(start, len))| {
                let nets = match (i, &self.scratch.spare) {
                    (0, _) => &self.nets,
                    (_, Some(spare)) => &spare.nets,
                    (_, None) => unreachable!("the spare buffers were just made"),
                };
                Shard::new(
                    nets,
                    &self.scratch.work[i],
                    (batch, start, len),
                    eps,
                    self.head(),
                    alpha,
                )
            })
            .collect()
    }
}
