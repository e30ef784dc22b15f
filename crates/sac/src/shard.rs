//! One update's arithmetic on a block of rows of the batch (a shard).
//!
//! Every quantity of an update but the weight gradients is per row: the target, the critics'
//! errors, the minimum over the twin critics, the policy sample and its log-probability. So the
//! batch splits into row blocks that need each other only where the gradients are summed: on two
//! threads, each thread runs one shard through the critic step ([`critic_shard`]), the gradients
//! are added and Adam steps, then each runs its shard through the actor step ([`actor_shard`]).
//! A shard owns handles (shallow clones) to everything it touches, so it can move to the worker
//! thread; the losses are scaled by the whole batch's size, so the shards' gradients add up to the
//! whole batch's.

use tch::{Kind, Tensor};

use crate::Batch;
use crate::passes::{Net, Pass, backward, forward};

pub(crate) const LOG_SQRT_2PI: f64 = 0.918_938_533_204_672_7;
pub(crate) const LN_2: f64 = std::f64::consts::LN_2;

/// The layer views of every network, and of one set of gradient buffers.
#[derive(Debug)]
pub(crate) struct Nets {
    pub(crate) actor: Net,
    pub(crate) actor_grad: Net,
    pub(crate) critic: [Net; 2],
    pub(crate) critic_grad: [Net; 2],
    pub(crate) target: [Net; 2],
    /// Each critic's first-layer weights on the action inputs, transposed (`[hidden_0, A]`): the
    /// critics' gradient with respect to the action is the first layer's gradient times these.
    pub(crate) critic_action_rows_t: [Tensor; 2],
}

impl Nets {
    pub(crate) fn shallow_clone(&self) -> Self {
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
pub(crate) struct Workspace {
    pub(crate) critic_in: Tensor,
    pub(crate) actor: Pass,
    pub(crate) critic: [Pass; 2],
}

impl Workspace {
    /// Buffers for `rows` rows of the given actor and critic widths.
    pub(crate) fn new(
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

    pub(crate) fn rows(&self) -> i64 {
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

/// The policy head's constants: action length and the log-std clamp.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Head {
    pub(crate) action_dim: i64,
    pub(crate) log_std_min: f64,
    pub(crate) log_std_max: f64,
}

/// A reparameterised policy sample and what its backward pass needs.
pub(crate) struct PolicySample {
    /// `tanh(u)`, `[B, A]`.
    pub(crate) action: Tensor,
    /// `log pi(action | obs)`, `[B]`.
    pub(crate) log_prob: Tensor,
    /// The actor's log-std outputs before clamping, `[B, A]` (a view into the actor's pass).
    raw_log_std: Tensor,
    /// `exp(clamp(raw_log_std))`, `[B, A]`.
    std: Tensor,
}

/// A reparameterised sample `a = tanh(mean + std * eps)` from the actor on `obs`, and its
/// exact log-probability under the squashed Gaussian, summed over dimensions.
///
/// `raw_log_std` is a view into `pass`, valid until the actor's next forward pass.
pub(crate) fn sample(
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

/// Everything one shard of an update needs, as handles it owns.
pub(crate) struct Shard {
    /// The parameters, and the gradient buffers this shard writes.
    pub(crate) nets: Nets,
    pub(crate) work: Workspace,
    /// This shard's rows of the batch.
    pub(crate) batch: Batch,
    /// This shard's rows of the policy noise for the target and for the actor step.
    pub(crate) eps_next: Tensor,
    pub(crate) eps_now: Tensor,
    pub(crate) head: Head,
    pub(crate) alpha: f64,
    /// `1 / B` for the whole batch's `B` rows: the losses are means over the whole batch.
    pub(crate) scale: f64,
}

/// The rows `[start, start + len)` of every tensor of `batch`.
pub(crate) fn rows(batch: &Batch, start: i64, len: i64) -> Batch {
    let r = |t: &Tensor| t.narrow(0, start, len);
    Batch {
        obs: r(&batch.obs),
        action: r(&batch.action),
        reward: r(&batch.reward),
        next_obs: r(&batch.next_obs),
        mask: r(&batch.mask),
        discount: r(&batch.discount),
    }
}

impl Shard {
    pub(crate) fn new(
        nets: &Nets,
        work: &Workspace,
        batch: Batch,
        eps: [Tensor; 2],
        head: Head,
        alpha: f64,
        scale: f64,
    ) -> Self {
        let [eps_next, eps_now] = eps;
        Self {
            nets: nets.shallow_clone(),
            work: work.shallow_clone(),
            batch,
            eps_next,
            eps_now,
            head,
            alpha,
            scale,
        }
    }
}

/// The clipped double-Q target `r + discount * mask * (min_k Q'_k - alpha * log pi)`, from the
/// target critics' values `q_next` (`[2, B]`) and the next actions' log-probabilities (`[B]`).
pub(crate) fn td_target(batch: &Batch, q_next: &Tensor, next_logp: &Tensor, alpha: f64) -> Tensor {
    let min_q = q_next.amin(0, false);
    &batch.reward + &batch.discount * &batch.mask * (min_q - next_logp * alpha)
}

/// Both critics (`nets`) on `work.critic_in`: `[2, B]`.
fn critics(nets: &[Net; 2], work: &mut Workspace) -> Tensor {
    let q = [0, 1].map(|m| {
        forward(&nets[m], &work.critic_in, &mut work.critic[m]);
        work.critic[m].out.squeeze_dim(-1)
    });
    Tensor::stack(&q, 0)
}

/// The target from a fresh policy sample on the next observations, `[B]`.
pub(crate) fn shard_target(s: &mut Shard) -> Tensor {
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

/// The critic step's gradient on the shard toward targets `y`, written into
/// `nets.critic_grad`; returns the shard's share of the loss (both critics' squared errors summed
/// over its rows, times `scale`).
pub(crate) fn shard_critic_gradient(s: &mut Shard, y: &Tensor) -> Tensor {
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

/// The critic phase of an update on one shard: target, then critic gradient. Returns the shard
/// (for the actor phase) and its share of the critic loss.
pub(crate) fn critic_shard(mut s: Shard) -> (Shard, Tensor) {
    let y = shard_target(&mut s);
    let loss = shard_critic_gradient(&mut s, &y);
    (s, loss)
}

/// The actor phase on one shard, with the critics as they are now: the actor loss's gradient
/// written into `nets.actor_grad`. Returns the shard's share of the actor loss (its rows' sum of
/// `alpha log pi - min_k Q_k`, times `scale`) and its log-probabilities (`[rows]`). The critics'
/// weights get no gradient.
pub(crate) fn actor_shard(mut s: Shard) -> (Tensor, Tensor) {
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
