//! The buffers the update's phases work in ([`Workspace`], [`Scratch`]), the layer views of the
//! networks and their gradients ([`Nets`]), and the shards that carry a block of the batch with
//! handles to all of it to a thread ([`Shard`], made by `Sac::shards`): the plumbing of
//! `update.rs`, which reads as the algorithm.

use tch::{Kind, Tensor};

use super::Sac;
use super::update::Head;
use crate::Batch;
use crate::nn::{FlatMlp, Net, Pass};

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
    pub(super) critic_in: Tensor,
    pub(super) actor: Pass,
    pub(super) critic: [Pass; 2],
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
    pub(super) actor_grad: Tensor,
    pub(super) critic_grad: Tensor,
    pub(super) nets: Nets,
}

/// The buffers of each shard, for the last split of a batch: made at the first update, and
/// again whenever the split changes.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    pub(super) work: Vec<Workspace>,
    /// The second shard's gradients, made when a batch first splits in two.
    pub(super) spare: Option<Spare>,
}

/// Everything one shard of an update needs, as handles it owns.
pub(super) struct Shard {
    /// The parameters, and the gradient buffers this shard writes.
    pub(super) nets: Nets,
    pub(super) work: Workspace,
    /// This shard's rows of the batch.
    pub(super) batch: Batch,
    /// This shard's rows of the policy noise for the target and for the actor step.
    pub(super) eps_next: Tensor,
    pub(super) eps_now: Tensor,
    pub(super) head: Head,
    pub(super) alpha: f64,
    /// `1 / B` for the whole batch's `B` rows: the losses are means over the whole batch.
    pub(super) scale: f64,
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
    /// The second shard's gradients `[actor, critic]`, when a batch of `shards` shards split in
    /// two.
    pub(super) fn second_gradients(&self, shards: usize) -> Option<[Tensor; 2]> {
        let spare = self.scratch.spare.as_ref().filter(|_| shards > 1)?;
        Some([&spare.actor_grad, &spare.critic_grad].map(Tensor::shallow_clone))
    }

    /// The policy head's constants.
    pub(super) fn head(&self) -> Head {
        Head {
            action_dim: self.action_dim as i64,
            log_std_min: self.config.log_std_min,
            log_std_max: self.config.log_std_max,
            relu6_first: self.config.first_squash == crate::FirstSquash::Relu6,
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
    pub(super) fn shards(&mut self, batch: &Batch, eps: [&Tensor; 2], alpha: f64) -> Vec<Shard> {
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
