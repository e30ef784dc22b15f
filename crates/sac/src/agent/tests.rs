//! The tests of the learner and its update, with the autograd implementation the hand-written
//! passes replaced kept as their reference ([`reference`]): every gradient is checked against it.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use tch::{Kind, Tensor};

use super::Sac;
use super::shard::Shard;
use super::update::{LN_2, LOG_SQRT_2PI, actor_phase, critic_gradient, sample, target, td_target};
use crate::nn::Pass;
use crate::{Batch, SacConfig, UpdateStats};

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
        // The difference quotient of f32 actions carries their rounding: up to an ulp at each
        // end (the f32 tanh of the policy head, whose last bit depends on the CPU's libm and
        // kernels), over the grid step, times the density in action space. Where tanh flattens
        // (|eps| > 3), this is what limits the check, not the formula.
        let ulp = f64::from(f32::EPSILON) * a[i + 1].abs().max(a[i - 1].abs());
        let rounding = logp[i].exp() * 4.0 * ulp / (grid[i + 1] - grid[i - 1]) as f64;
        assert!(
            (density - std_normal).abs() < 2e-3 * std_normal.max(1e-3) + rounding,
            "eps {e}: {density} vs {std_normal} (rounding allowance {rounding:e})"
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
    let exact = -0.5 * e * e - s.ln() - LOG_SQRT_2PI - 2.0 * (LN_2 - u - (-2.0 * u).exp().ln_1p());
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
/// each against autograd (`reference`), from the same parameters and noise; returns the noise
/// of the actor step.
fn check_gradients_against_autograd(agent: &Sac, batch: &Batch, eps_scale: f64) -> Tensor {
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
        (batch, 0, b),
        [&eps_next, &eps_now],
        agent.head(),
        alpha,
    );
    let y = target(&mut shard);
    // Everything to 1e-3 of its scale: float rounding is some 1e-6 and a wrong term (the
    // Jacobian's factor, the clamp mask, the tie split, each tried) 7e-2 to 1; one run saw
    // the target off by 1e-4, never again, so the margin is wide.
    assert_close(
        "TD target",
        &y,
        &reference::td_target(agent, batch, &eps_next, alpha),
        1e-3,
    );
    let loss = critic_gradient(&mut shard, &y);
    let (ref_loss, ref_grad) = reference::critic_gradient(agent, batch, &y);
    assert_close("critic loss", &loss, &ref_loss, 1e-3);
    assert_close("critic gradient", &agent.critic_grad, &ref_grad, 1e-3);

    let (loss, logp) = actor_phase(shard);
    let (ref_loss, ref_logp, ref_grad) =
        reference::actor_gradient(agent, &batch.obs, &eps_now, alpha);
    assert_close("actor loss", &loss, &ref_loss, 1e-3);
    assert_close("log-probabilities", &logp, &ref_logp, 1e-3);
    assert_close("actor gradient", &agent.actor_grad, &ref_grad, 1e-3);
    eps_now
}

#[test]
fn hand_written_gradients_match_autograd() {
    // Paper-like depth at a small width, three hidden layers to exercise the chain.
    let cfg = SacConfig {
        hidden: vec![32, 24, 16],
        ..small()
    };
    let agent = Sac::new(5, 3, &cfg, 11).unwrap();
    let _ = check_gradients_against_autograd(&agent, &batch_for(&agent, 16, 4), 1.0);
}

#[test]
fn gradients_through_the_gemm_crate_match_autograd_too() {
    // Every product through the `gemm` crate, on any CPU (the rule sends it only the narrow
    // ones, and only on AMD): the same checks, on a batch tall enough for the rule's class.
    use crate::nn::gemm::{Library, with_library};
    let cfg = SacConfig {
        hidden: vec![32, 24],
        ..small()
    };
    let agent = Sac::new(5, 3, &cfg, 17).unwrap();
    let batch = batch_for(&agent, 40, 6);
    let (_, calls) = with_library(Library::GemmCrate, || {
        check_gradients_against_autograd(&agent, &batch, 1.0)
    });
    assert!(
        calls > 20,
        "only {calls} products went through the gemm crate"
    );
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
        let out = reference::mlp(&agent.actor_net, &agent.actor, None, &batch.obs);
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
    let _ = check_gradients_against_autograd(&agent, &batch, 4.0);
}

#[test]
fn hand_written_gradients_match_autograd_under_a_relu6_first_output() {
    // The published code's duration head: relu6 on the first output, tanh's correction on all.
    // Noise of scale 4 puts the first output's samples below 0 (relu6 gives 0, no gradient),
    // inside (0, 6) and above 6 (6, no gradient), which the check must all meet.
    let cfg = SacConfig {
        hidden: vec![32, 24],
        first_squash: crate::FirstSquash::Relu6,
        ..small()
    };
    let agent = Sac::new(5, 3, &cfg, 17).unwrap();
    let batch = batch_for(&agent, 64, 8);
    for tensor_ops in [false, true] {
        crate::nn::TENSOR_OPS_ONLY.with(|f| f.set(tensor_ops));
        let eps = check_gradients_against_autograd(&agent, &batch, 4.0);
        crate::nn::TENSOR_OPS_ONLY.with(|f| f.set(false));
        let (actions, _) = sample_values(&agent, &batch.obs, &eps);
        let first: Vec<f64> = actions.chunks_exact(3).map(|a| a[0]).collect();
        let (zero, six) = (
            first.iter().filter(|&&d| d == 0.0).count(),
            first.iter().filter(|&&d| d == 6.0).count(),
        );
        assert!(
            zero > 0 && six > 0 && zero + six < first.len(),
            "the case must meet both bounds of relu6 and its inside: {zero} at 0, {six} at 6, \
             of {}",
            first.len()
        );
        assert!(
            actions
                .chunks_exact(3)
                .all(|a| a[1].abs() <= 1.0 && a[2].abs() <= 1.0)
        );
    }
}

#[test]
fn a_relu6_head_acts_with_relu6_on_the_first_output() {
    let cfg = SacConfig {
        first_squash: crate::FirstSquash::Relu6,
        ..small()
    };
    let mut agent = Sac::new(3, 3, &cfg, 8).unwrap();
    let obs = [0.1f32, -0.4, 0.9];
    let x = Tensor::from_slice(&obs).view([1, 3]);
    let mean = values(&tch::no_grad(|| {
        reference::gaussian(&agent, &agent.actor, &x).0
    }));
    let got = agent.act(&obs, true);
    assert!(
        (got[0] as f64 - mean[0].clamp(0.0, 6.0)).abs() < 1e-5,
        "{got:?} {mean:?}"
    );
    for j in 1..3 {
        assert!(
            (got[j] as f64 - mean[j].tanh()).abs() < 1e-6,
            "{got:?} {mean:?}"
        );
    }
    let sampled: Vec<Vec<f32>> = (0..200).map(|_| agent.act(&obs, false)).collect();
    assert!(sampled.iter().all(|a| (0.0..=6.0).contains(&a[0])));
}

#[test]
fn tensor_operation_paths_match_autograd_too() {
    // The fused host loops stand aside (as on a GPU): the same checks through libtorch ops.
    crate::nn::TENSOR_OPS_ONLY.with(|f| f.set(true));
    let cfg = SacConfig {
        hidden: vec![32, 24],
        ..small()
    };
    let agent = Sac::new(4, 2, &cfg, 13).unwrap();
    let _ = check_gradients_against_autograd(&agent, &batch_for(&agent, 12, 5), 1.0);
    crate::nn::TENSOR_OPS_ONLY.with(|f| f.set(false));
}

#[test]
fn two_threads_agree_with_one() {
    // Two shards (of 3 and 4 rows) on two threads: one thread's result up to the grouping of
    // the gradient sums. Whether the second thread ran is read from the executor's own count of
    // the jobs it ran, not from the numbers: on some CPUs the regrouped sums round to the same
    // bits.
    let run = |threads| {
        let cfg = SacConfig { threads, ..small() };
        let mut agent = Sac::new(3, 2, &cfg, 21).unwrap();
        let stats: Vec<UpdateStats> = (0..4)
            .map(|i| {
                let batch = batch_for(&agent, 7, i);
                agent.update(&batch).unwrap()
            })
            .collect();
        let worker_jobs = agent.worker_jobs();
        (
            stats,
            values(&agent.actor),
            values(&agent.critic),
            worker_jobs,
        )
    };
    let (two, one) = (run(2), run(1));
    assert_eq!(
        one.3, 0,
        "one thread must run everything on the caller's thread"
    );
    // Every update joins the threads four times (critic phase, critics' Adam, actor phase,
    // actor's Adam with the Polyak update), and each join runs one job on the worker.
    assert_eq!(
        two.3,
        4 * 4,
        "the worker's jobs over four updates on two threads"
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
    let _ = check_gradients_against_autograd(&agent, &batch, 1.0);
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

#[test]
fn a_learner_rebuilt_from_its_state_continues_bit_for_bit() {
    let mut agent = Sac::new(3, 2, &small(), 6).unwrap();
    for i in 0..3 {
        agent.update(&batch_for(&agent, 4, i)).unwrap();
    }
    let mut copy = Sac::from_state(agent.to_state()).unwrap();
    assert_eq!(copy.updates(), 3);
    for i in 3..6 {
        let batch = batch_for(&agent, 4, i);
        assert_eq!(agent.update(&batch).unwrap(), copy.update(&batch).unwrap());
    }
    assert_eq!(values(&agent.actor), values(&copy.actor));
    assert_eq!(values(&agent.critic_target), values(&copy.critic_target));
    assert_eq!(
        agent.act(&[0.1, 0.2, 0.3], false),
        copy.act(&[0.1, 0.2, 0.3], false)
    );
}

#[test]
fn a_state_of_other_networks_is_refused() {
    let mut state = Sac::new(3, 2, &small(), 6).unwrap().to_state();
    state.tensors[2].pop();
    let want = state.tensors[1].len();
    match Sac::from_state(state) {
        Err(super::StateError::Size { got, want: w }) => assert_eq!((got, w), (want - 1, want)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_thread_count_is_checked_and_kept_in_the_config() {
    let mut agent = Sac::new(3, 2, &small(), 0).unwrap();
    assert_eq!(agent.config().threads, 1);
    let err = agent.set_threads(0).unwrap_err().to_string();
    assert!(err.contains("threads") && err.contains("got 0"), "{err}");
    let err = agent
        .set_threads(SacConfig::MAX_THREADS + 1)
        .unwrap_err()
        .to_string();
    assert!(err.contains("threads"), "{err}");
    agent.set_threads(2).unwrap();
    assert_eq!(agent.config().threads, 2);
    let err = Sac::new(
        3,
        2,
        &SacConfig {
            threads: 0,
            ..small()
        },
        0,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("threads"), "{err}");
}

/// The autograd implementation the hand-written passes replaced, kept as their reference.
mod reference {
    use super::*;
    use crate::nn::FlatMlp;

    /// The forward pass through autograd, from the layer views of `params` (of critic `member`
    /// for the twin critics): `relu(... relu(x W_0 + b_0) ...) W_L + b_L`.
    pub(super) fn mlp(net: &FlatMlp, params: &Tensor, member: Option<i64>, x: &Tensor) -> Tensor {
        let layers = net.net(params, member);
        let last = layers.w.len() - 1;
        let mut h = x.shallow_clone();
        for (i, (w, b)) in layers.w.iter().zip(&layers.b).enumerate() {
            h = b.addmm(&h, w);
            if i < last {
                h = h.relu();
            }
        }
        h
    }

    /// Mean and clamped log standard deviation of the pre-squash Gaussian.
    pub(super) fn gaussian(agent: &Sac, actor: &Tensor, obs: &Tensor) -> (Tensor, Tensor) {
        let out = mlp(&agent.actor_net, actor, None, obs);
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
        let action = if agent.config.first_squash == crate::FirstSquash::Relu6 {
            // relu6 on the first output, as the published code's `F.relu6(u[:, 0])` (autograd's
            // clamp differs from hardtanh only exactly at 0 and 6, which noise never hits).
            let a_dim = agent.action_dim as i64;
            Tensor::cat(
                &[
                    u.narrow(1, 0, 1).clamp(0.0, 6.0),
                    u.narrow(1, 1, a_dim - 1).tanh(),
                ],
                1,
            )
        } else {
            u.tanh()
        };
        (action, gauss - log_det)
    }

    fn critics(agent: &Sac, params: &Tensor, obs: &Tensor, action: &Tensor) -> Tensor {
        let x = Tensor::cat(&[obs, action], 1);
        let q = [0, 1].map(|m| mlp(&agent.critic_net, params, Some(m), &x));
        Tensor::stack(&q, 0).squeeze_dim(-1)
    }

    fn leaf(t: &Tensor) -> Tensor {
        t.detach().copy().set_requires_grad(true)
    }

    pub(super) fn td_target(agent: &Sac, batch: &Batch, eps: &Tensor, alpha: f64) -> Tensor {
        tch::no_grad(|| {
            let (next_a, next_logp) = sample(agent, &agent.actor, &batch.next_obs, eps);
            let q_next = critics(agent, &agent.critic_target, &batch.next_obs, &next_a);
            super::td_target(batch, &q_next, &next_logp, alpha)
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

#[test]
fn the_deterministic_actor_is_what_act_computes() {
    // After some updates, so the weights are no longer their initial draw.
    let cfg = small();
    let mut agent = Sac::new(3, 2, &cfg, 11).unwrap();
    let mut buffer = crate::ReplayBuffer::new(3, 2, 64);
    for i in 0..32 {
        let x = i as f32 / 32.0;
        let a = agent.act(&[x, -x, 0.5], false);
        buffer.push(&vts_core::Transition {
            obs: &[x, -x, 0.5],
            action: &a,
            reward: x,
            next_obs: &[x, x, 0.5],
            terminated: false,
            truncated: false,
            discount: 0.99,
        });
    }
    let mut rng = Pcg64::seed_from_u64(5);
    for _ in 0..10 {
        let batch = buffer.sample(cfg.batch_size, &mut rng, tch::Device::Cpu);
        agent.update(&batch).unwrap();
    }
    let layers = agent.deterministic_actor();
    let widths: Vec<_> = layers.iter().map(|l| (l.inputs, l.outputs)).collect();
    assert_eq!(widths, [(3, 16), (16, 16), (16, 2)]);
    for obs in [[0.1f32, -0.4, 0.9], [-1.0, 0.0, 2.5]] {
        // In f64 from the exported layers: the mean head's tanh, to f32 rounding.
        let mut h: Vec<f64> = obs.iter().map(|&x| x.into()).collect();
        for (i, l) in layers.iter().enumerate() {
            h = (0..l.outputs)
                .map(|j| {
                    let y = f64::from(l.bias[j])
                        + (0..l.inputs)
                            .map(|k| h[k] * f64::from(l.weight[k * l.outputs + j]))
                            .sum::<f64>();
                    if i + 1 < layers.len() {
                        y.max(0.0)
                    } else {
                        y.tanh()
                    }
                })
                .collect();
        }
        let act = agent.act(&obs, true);
        for (a, b) in act.iter().zip(&h) {
            assert!((f64::from(*a) - b).abs() < 1e-5, "{act:?} vs {h:?}");
        }
    }
}
