//! One gradient step of SAC, [`Sac::update`], in the published MOSEAC code's order (`MOSEAC.py`,
//! `train`, which the temperature step follows too: its loss reuses the actor step's
//! log-probabilities, `-log_alpha * (log pi + eta)`): the TD target under no_grad,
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
use super::shard::{Shard, Workspace};
use crate::executor::{Executor, half};
use crate::nn::{AdamStep, Net, Pass, backward, forward, gemm, host};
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
    /// One gradient step of SAC on `batch`, in the published MOSEAC code's order: target under
    /// no_grad, twin-Q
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
        // The second shard's gradient, if any, is added inside Adam's loop.
        let more = self.second_gradients(shards.len());
        adam(
            &self.exec,
            self.critic_opt.step(
                &self.critic,
                &self.critic_grad,
                more.as_ref().map(|[_, critic]| critic),
            ),
        );

        // Actor step, through the updated critics: the gradient of mean(alpha log pi(a | s) -
        // min_k Q_k(s, a)) with a ~ pi(s), and one Adam step of the actor.
        let (losses, logps): (Vec<Tensor>, Vec<Tensor>) =
            self.exec.on_shards(actor_phase, shards).into_iter().unzip();
        let actor_loss = finite("actor loss", update, &sum(losses))?;
        let more = self.second_gradients(logps.len());
        let actor_step = self.actor_opt.step(
            &self.actor,
            &self.actor_grad,
            more.as_ref().map(|[actor, _]| actor),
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

        // Polyak update of the target critics: target += tau * (critic - target). It runs with
        // the actor's Adam step, which it does not depend on: one join of the threads for both.
        let polyak = Polyak {
            target: self.critic_target.shallow_clone(),
            critic: self.critic.shallow_clone(),
            tau: self.config.tau,
        };
        adam_and_polyak(&self.exec, actor_step, polyak);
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

/// The policy head's constants: action length, the log-std clamp, and whether the first output
/// is `relu6` rather than `tanh` ([`crate::FirstSquash`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Head {
    pub(super) action_dim: i64,
    pub(super) log_std_min: f64,
    pub(super) log_std_max: f64,
    pub(super) relu6_first: bool,
}

/// `relu6(u) = min(max(u, 0), 6)`, as PyTorch's `F.relu6`, in `f32`.
pub(super) fn relu6(u: f32) -> f32 {
    u.clamp(0.0, 6.0)
}

/// A reparameterised policy sample and what its backward pass needs.
pub(super) struct PolicySample {
    /// `tanh(u)`, `[B, A]` (`relu6(u)` in the first column under a relu6 head).
    pub(super) action: Tensor,
    /// `log pi(action | obs)`, `[B]`.
    pub(super) log_prob: Tensor,
    /// The actor's log-std outputs before clamping, `[B, A]` (a view into the actor's pass).
    raw_log_std: Tensor,
    /// `exp(clamp(raw_log_std))`, `[B, A]`.
    std: Tensor,
    /// Under a relu6 head, `u` itself, `[B, A]`, for the backward pass (whose Jacobian term
    /// needs `tanh(u)` where the action holds `relu6(u)`); `None` under tanh.
    u: Option<Tensor>,
}

/// A reparameterised sample `a = tanh(mean + std * eps)` from the actor on `obs`, and its
/// exact log-probability under the squashed Gaussian, summed over dimensions. Under a relu6
/// head the first column is `relu6(u)` instead, the log-probability unchanged (the published
/// code's).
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
    let raw_log_std = pass.out.narrow(1, a_dim, a_dim);
    if let Some(pi) = sample_rows(head, &pass.out, eps, &raw_log_std) {
        return pi;
    }
    let mean = pass.out.narrow(1, 0, a_dim);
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
    let (action, u) = if head.relu6_first {
        let first = u.narrow(1, 0, 1).clamp(0.0, 6.0);
        let rest = u.narrow(1, 1, a_dim - 1).tanh();
        (Tensor::cat(&[first, rest], 1), Some(u))
    } else {
        (u.tanh(), None)
    };
    PolicySample {
        action,
        log_prob: gauss - log_det,
        raw_log_std,
        std,
        u,
    }
}

/// [`sample`]'s head as one loop over the rows on the CPU, from the actor's output `out`
/// (`[B, 2A]`: means, then raw log-stds): the same arithmetic in `f32`, in place of some twenty
/// libtorch operations. `None` off the CPU.
fn sample_rows(
    head: Head,
    out: &Tensor,
    eps: &Tensor,
    raw_log_std: &Tensor,
) -> Option<PolicySample> {
    if out.device() != tch::Device::Cpu {
        return None;
    }
    let (rows, a) = (eps.size()[0], head.action_dim);
    let like = (Kind::Float, tch::Device::Cpu);
    let (action, std, log_prob) = (
        Tensor::empty([rows, a], like),
        Tensor::empty([rows, a], like),
        Tensor::empty([rows], like),
    );
    let (lo, hi) = (head.log_std_min as f32, head.log_std_max as f32);
    let a = a as usize;
    #[allow(unsafe_code)]
    // SAFETY: the outputs are new tensors of this call; `out` is this shard's own pass buffer
    // and `eps` its noise, which no other thread writes.
    unsafe {
        host::with_slices(
            [&action, &std, &log_prob],
            [out, eps],
            |[action, std, log_prob], [out, eps]| {
                for (r, lp) in log_prob.iter_mut().enumerate() {
                    let (o, e) = (&out[2 * a * r..][..2 * a], &eps[a * r..][..a]);
                    let (act, sd) = (&mut action[a * r..][..a], &mut std[a * r..][..a]);
                    let (mut gauss, mut log_det) = (0f32, 0f32);
                    for j in 0..a {
                        let log_std = o[a + j].clamp(lo, hi);
                        sd[j] = log_std.exp();
                        let u = o[j] + sd[j] * e[j];
                        gauss += e[j] * e[j] * -0.5 - log_std - LOG_SQRT_2PI as f32;
                        log_det += (softplus(-2.0 * u) + u - LN_2 as f32) * -2.0;
                        act[j] = if j == 0 && head.relu6_first {
                            relu6(u)
                        } else {
                            u.tanh()
                        };
                    }
                    *lp = gauss - log_det;
                }
            },
        )
    }?;
    Some(PolicySample {
        action,
        log_prob,
        raw_log_std: raw_log_std.shallow_clone(),
        std,
        u: None,
    })
}

/// `log(1 + e^x)` as libtorch's `softplus` (beta 1, threshold 20) computes it in `f32`.
fn softplus(x: f32) -> f32 {
    if x > 20.0 { x } else { x.exp().ln_1p() }
}

/// Both critics (`nets`) on `work.critic_in`, their values left in `work.critic[m].out`.
fn forward_critics(nets: &[Net; 2], work: &mut Workspace) {
    for (net, pass) in nets.iter().zip(&mut work.critic) {
        forward(net, &work.critic_in, pass);
    }
}

/// The critics' values of the last [`forward_critics`], stacked: `[2, B]`.
fn stacked(work: &Workspace) -> Tensor {
    let q = [0, 1].map(|m| work.critic[m].out.squeeze_dim(-1));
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
    forward_critics(&s.nets.target, &mut s.work);
    let q_next = [&s.work.critic[0].out, &s.work.critic[1].out];
    td_target_rows(&s.batch, q_next, &next.log_prob, s.alpha)
        .unwrap_or_else(|| td_target(&s.batch, &stacked(&s.work), &next.log_prob, s.alpha))
}

/// The clipped double-Q target `r + discount * mask * (min_k Q'_k - alpha * log pi)`, from the
/// target critics' values `q_next` (`[2, B]`) and the next actions' log-probabilities (`[B]`).
/// The mask is `1 - terminated`: a time-limit cut (truncated) still bootstraps.
pub(super) fn td_target(batch: &Batch, q_next: &Tensor, next_logp: &Tensor, alpha: f64) -> Tensor {
    let min_q = q_next.amin(0, false);
    &batch.reward + &batch.discount * &batch.mask * (min_q - next_logp * alpha)
}

/// [`td_target`] as one loop over the rows on the CPU, from each target critic's `[B, 1]`
/// output; `None` off the CPU.
fn td_target_rows(
    batch: &Batch,
    q_next: [&Tensor; 2],
    next_logp: &Tensor,
    alpha: f64,
) -> Option<Tensor> {
    let y = Tensor::empty_like(next_logp);
    let alpha = alpha as f32;
    let [q0, q1] = q_next;
    let read = [
        &batch.reward,
        &batch.discount,
        &batch.mask,
        q0,
        q1,
        next_logp,
    ];
    #[allow(unsafe_code)]
    // SAFETY: `y` is new; the rest is this shard's batch rows, pass outputs and sample, which
    // no other thread writes.
    unsafe {
        host::with_slices([&y], read, |[y], [r, d, mask, q0, q1, logp]| {
            for (i, y) in y.iter_mut().enumerate() {
                // As `amin`, a NaN in either critic wins.
                let min_q = if q0[i].is_nan() || q0[i] < q1[i] {
                    q0[i]
                } else {
                    q1[i]
                };
                *y = r[i] + d[i] * mask[i] * (min_q - logp[i] * alpha);
            }
        })
    }?;
    Some(y)
}

/// The critic step's gradient on the shard toward targets `y`, written into
/// `nets.critic_grad`; returns the shard's share of the loss (both critics' squared errors summed
/// over its rows, times `scale`).
pub(super) fn critic_gradient(s: &mut Shard, y: &Tensor) -> Tensor {
    let _ = Tensor::cat_out(&s.work.critic_in, &[&s.batch.obs, &s.batch.action], 1);
    let [l0, l1] = [0, 1].map(|m| {
        let (net, pass) = (&s.nets.critic[m], &mut s.work.critic[m]);
        forward(net, &s.work.critic_in, pass);
        // d loss / d q = 2 (q - y) / B.
        let (sq, d_out) = squared_error_rows(&pass.out, y, s.scale).unwrap_or_else(|| {
            let diff = pass.out.squeeze_dim(-1) - y;
            let sq = diff.square().sum(Kind::Float) * s.scale;
            (sq, (diff * (2.0 * s.scale)).unsqueeze(1))
        });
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

/// One critic's share of the loss, `scale * sum (q - y)^2`, and its gradient with respect to the
/// critic's output `q` (`[B, 1]`), `2 scale (q - y)`, as one loop over the rows on the CPU;
/// `None` off the CPU.
fn squared_error_rows(q: &Tensor, y: &Tensor, scale: f64) -> Option<(Tensor, Tensor)> {
    let d_q = Tensor::empty_like(q);
    let two_scale = (2.0 * scale) as f32;
    #[allow(unsafe_code)]
    // SAFETY: `d_q` is new; `q` is this shard's pass output and `y` its target, which no other
    // thread writes.
    let sum = unsafe {
        host::with_slices([&d_q], [q, y], |[d_q], [q, y]| {
            let mut sum = 0f64;
            for ((d, &q), &y) in d_q.iter_mut().zip(q).zip(y) {
                let diff = q - y;
                sum += f64::from(diff * diff);
                *d = diff * two_scale;
            }
            sum
        })
    }?;
    Some((Tensor::from(sum * scale), d_q))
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
    forward_critics(&s.nets.critic, &mut s.work);
    let (alpha, scale) = (s.alpha, s.scale);
    // d loss / d q_k = -1/B for the smaller critic, split evenly on a tie (as autograd's amin).
    let q = [&s.work.critic[0].out, &s.work.critic[1].out];
    let (loss, d_q) = twin_min_rows(q, &pi.log_prob, alpha, scale).unwrap_or_else(|| {
        let q = stacked(&s.work);
        let q_min = q.amin(0, false);
        let loss = (&pi.log_prob * alpha - &q_min).sum(Kind::Float) * scale;
        let on_min = q.eq_tensor(&q_min.unsqueeze(0)).to_kind(Kind::Float);
        let d_q = &on_min / on_min.sum_dim_intlist(0, true, Kind::Float) * -scale;
        (loss, [0, 1].map(|m| d_q.get(m).unsqueeze(1)))
    });
    let d_action = Tensor::empty_like(&pi.action);
    for (m, d_q) in d_q.iter().enumerate() {
        let net = &s.nets.critic[m];
        let d_first = backward(net, &s.work.critic_in, &mut s.work.critic[m], d_q, None);
        #[allow(unsafe_code)]
        // SAFETY: `d_action` is this call's own; `d_first` is this shard's pass buffer and the
        // weights are not written while passes run.
        unsafe {
            gemm::mm(&d_action, &d_first, &s.nets.critic_action_rows_t[m], m > 0);
        }
    }

    // Through a = tanh(u) and log pi: d a / d u = 1 - a^2, and d log pi / d u = 2 a (the
    // Jacobian term's derivative); u = mean + std eps, and log pi has -log std besides.
    // The clamp passes gradient where lo <= raw <= hi, as autograd's clamp.
    let d_out = head_backward_rows(
        &pi,
        &s.work.actor.out,
        &d_action,
        &s.eps_now,
        s.head,
        alpha * scale,
    )
    .unwrap_or_else(|| {
        let a = &pi.action;
        let d_u = match &pi.u {
            // d relu6(u) / du is 1 on (0, 6), 0 outside (autograd's hardtanh); the Jacobian
            // term is tanh's, on u.
            Some(u) => {
                let t = u.tanh();
                let first = u.narrow(1, 0, 1);
                let inside = first
                    .gt(0.0)
                    .logical_and(&first.lt(6.0))
                    .to_kind(Kind::Float);
                let a_dim = s.head.action_dim;
                let da_du = Tensor::cat(&[inside, 1.0 - a.narrow(1, 1, a_dim - 1).square()], 1);
                &d_action * da_du + t * (2.0 * alpha * scale)
            }
            None => &d_action * (1.0 - a.square()) + a * (2.0 * alpha * scale),
        };
        let d_log_std = &d_u * &s.eps_now * &pi.std - alpha * scale;
        let (lo, hi) = (s.head.log_std_min, s.head.log_std_max);
        let inside = pi.raw_log_std.ge(lo).logical_and(&pi.raw_log_std.le(hi));
        let d_raw = d_log_std * inside;
        Tensor::cat(&[&d_u, &d_raw], 1)
    });
    let _ = backward(
        &s.nets.actor,
        obs,
        &mut s.work.actor,
        &d_out,
        Some(&s.nets.actor_grad),
    );
    (loss, pi.log_prob)
}

/// The actor loss's share, `scale * sum (alpha log pi - min_k Q_k)`, and its gradient with
/// respect to each critic's output (`[B, 1]` each: `-scale` on the smaller, halved on a tie), as
/// one loop over the rows on the CPU; `None` off the CPU.
fn twin_min_rows(
    q: [&Tensor; 2],
    log_prob: &Tensor,
    alpha: f64,
    scale: f64,
) -> Option<(Tensor, [Tensor; 2])> {
    let d_q = [0, 1].map(|m| Tensor::empty_like(q[m]));
    let (alpha_f, neg) = (alpha as f32, -scale as f32);
    #[allow(unsafe_code)]
    // SAFETY: the gradients are new; the critics' outputs and the log-probabilities are this
    // shard's own buffers, which no other thread writes.
    let sum = unsafe {
        host::with_slices(
            [&d_q[0], &d_q[1]],
            [q[0], q[1], log_prob],
            |[d0, d1], [q0, q1, lp]| {
                let mut sum = 0f64;
                for i in 0..lp.len() {
                    let (a, b) = (q0[i], q1[i]);
                    // As autograd's amin: the gradient goes to the smaller value, half to each on a
                    // tie (and, as `eq`, to neither of two NaNs).
                    let (min, on0, on1) = match a.partial_cmp(&b) {
                        Some(std::cmp::Ordering::Less) => (a, 1.0, 0.0),
                        Some(std::cmp::Ordering::Greater) => (b, 0.0, 1.0),
                        Some(std::cmp::Ordering::Equal) => (a, 0.5, 0.5),
                        None => (f32::NAN, f32::NAN, f32::NAN),
                    };
                    sum += f64::from(lp[i] * alpha_f - min);
                    d0[i] = on0 * neg;
                    d1[i] = on1 * neg;
                }
                sum
            },
        )
    }?;
    let [d0, d1] = d_q;
    Some((Tensor::from(sum * scale), [d0, d1]))
}

/// The gradient with respect to the actor's output (`[B, 2A]`: means, then raw log-stds) from
/// the gradient `d_action` with respect to the sampled action, through the squashing, the
/// sample and the clamp, plus the log-probability's own terms (`alpha_scale` is `alpha / B`);
/// one loop over the rows on the CPU, `None` off it.
fn head_backward_rows(
    pi: &PolicySample,
    out: &Tensor,
    d_action: &Tensor,
    eps: &Tensor,
    head: Head,
    alpha_scale: f64,
) -> Option<Tensor> {
    let d_out = Tensor::empty_like(out);
    let a = head.action_dim as usize;
    let (lo, hi) = (head.log_std_min as f32, head.log_std_max as f32);
    let (two_as, as_) = ((2.0 * alpha_scale) as f32, alpha_scale as f32);
    let read = [&pi.action, &pi.std, out, d_action, eps];
    #[allow(unsafe_code)]
    // SAFETY: `d_out` is new; the rest is this shard's sample, pass output, gradient and
    // noise, which no other thread writes.
    unsafe {
        host::with_slices([&d_out], read, |[d_out], [act, std, out, d_a, eps]| {
            for (r, d) in d_out.chunks_exact_mut(2 * a).enumerate() {
                for j in 0..a {
                    let (i, raw) = (a * r + j, out[2 * a * r + a + j]);
                    let d_u = if j == 0 && head.relu6_first {
                        // u as `sample_rows` computed it, bit for bit; relu6's derivative is 1
                        // on (0, 6), and the Jacobian term is tanh's, on u.
                        let u = out[2 * a * r] + std[i] * eps[i];
                        let inside = f32::from(u8::from(0.0 < u && u < 6.0));
                        d_a[i] * inside + u.tanh() * two_as
                    } else {
                        d_a[i] * (1.0 - act[i] * act[i]) + act[i] * two_as
                    };
                    let d_log_std = d_u * eps[i] * std[i] - as_;
                    let inside = f32::from(u8::from(lo <= raw && raw <= hi));
                    d[j] = d_u;
                    d[a + j] = d_log_std * inside;
                }
            }
        })
    }?;
    Some(d_out)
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
        let n = step.len();
        exec.on_parts(
            |i, k| {
                let (start, len) = half(n, i, k);
                step.part(start, len)
            },
            AdamStep::run,
        );
    } else {
        step.run();
    }
}

/// The Polyak update `target += tau * (critic - target)` of the flat target critics, or of the
/// same range of both.
struct Polyak {
    target: Tensor,
    critic: Tensor,
    tau: f64,
}

impl Polyak {
    /// The same update on the `i`-th of `k` parts of the parameters.
    fn part(&self, i: usize, k: usize) -> Self {
        let (start, len) = half(self.target.numel() as i64, i, k);
        Self {
            target: self.target.narrow(0, start, len),
            critic: self.critic.narrow(0, start, len),
            tau: self.tau,
        }
    }

    fn run(mut self) {
        let _ = self.target.lerp_(&self.critic, self.tau);
    }
}

/// The actor's Adam step and the Polyak update, each split in halves between the threads when
/// there are two (no bit changes), in one join.
fn adam_and_polyak(exec: &Executor, step: AdamStep, polyak: Polyak) {
    if !step.splits() {
        adam(exec, step);
        exec.on_parts(|i, k| polyak.part(i, k), Polyak::run);
        return;
    }
    let n = step.len();
    let part = |i, k| {
        let (start, len) = half(n, i, k);
        (step.part(start, len), polyak.part(i, k))
    };
    exec.on_parts(part, |(step, polyak)| {
        step.run();
        polyak.run();
    });
}
